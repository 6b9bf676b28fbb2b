// Reading the exact ground truth of a rendered sequence (gt_map.yaml, written by
// `mhslam render`): walls (plane, polygon, marker ids), markers (size, T_w_m, corners)
// and rooms (kind, centre, walls). Only the evaluation reads it, never the SLAM.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"
#include "eval/wall_metrics.h"

namespace mhslam::eval {

struct GtWall {
  std::string id;
  Eigen::Vector4d plane;                  // n x, n y, n z, d (n.x + d = 0, n into the room)
  std::vector<Eigen::Vector3d> polygon;   // corners, world frame
  std::vector<int> markers;
};

struct GtMarker {
  int id = 0;
  double size = 0.0;
  std::string wall;
  Pose3 T_w_m = Pose3::Identity();
};

struct GtRoom {
  int id = 0;
  std::string name, kind;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<std::string> walls;
};

struct GtMap {
  std::vector<GtWall> walls;
  std::vector<GtMarker> markers;
  std::vector<GtRoom> rooms;
};

// Throws InputError naming the file, line and key.
GtMap ReadGtMap(const std::string& path);

// The walls as reference planes: centre = polygon centroid, samples on a `step` grid.
std::vector<WallPlane> GtWallPlanes(const GtMap& map, double step = 0.25);

}  // namespace mhslam::eval
