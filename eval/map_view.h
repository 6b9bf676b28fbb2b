// Map renders (`mhslam view OUT -o map.png`): a run's map drawn offscreen with OSMesa —
// the map points coloured by wall (map.ply's colours), the markers as squares, the room
// centres as cubes joined to the centres of their walls, the trajectory, and optionally
// a reference cloud (a LiDAR map) in grey beneath: the paper's Figs. 1 and 5, as a top
// view, a perspective view, or both side by side.
//
// Frame: when the run has been evaluated (OUT/trajectory_aligned.txt), everything is
// drawn in the reference frame through the SE(3) alignment that trajectory_aligned.txt
// was made with (recovered from the pair of trajectories), so a reference cloud and the
// ground truth lie under the map; else in the SLAM's frame turned so that "up" is
// opposite the mean image-down direction of the cameras (a robot-mounted camera's rows
// run roughly along gravity).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"

namespace mhslam::eval {

struct MapView {
  struct Point {
    Eigen::Vector3f position;
    std::array<unsigned char, 3> rgb;
    int wall = -1;
  };
  struct Marker {
    int id = 0;
    double size = 0.0;
    Pose3 T_w_m = Pose3::Identity();
  };
  struct Room {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> wall_centres;  // of the room's walls
  };
  std::vector<Point> points;
  std::vector<Marker> markers;
  std::vector<Room> rooms;
  std::vector<Eigen::Vector3d> trajectory, ground_truth;
  std::vector<Eigen::Vector3f> reference_cloud;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // the world's up (the top view looks down it)
  bool aligned = false;                           // in the reference frame (see above)
};

struct MapViewSources {
  std::string run_dir;
  std::string reference_cloud;  // PCD/PLY in the reference frame (needs an evaluated run)
  std::string ground_truth;     // TUM, the reference frame (needs an evaluated run)
  size_t max_reference_points = 400000;  // drawn: a uniform subsample beyond this
};

// Reads map.ply, map.yaml and trajectory.txt of a run (and trajectory_aligned.txt when
// there). Throws InputError naming the file and what was expected.
MapView ReadMapView(const MapViewSources& sources);

enum class MapViewKind { kTop, kPerspective, kBoth };
std::optional<MapViewKind> ParseMapViewKind(const std::string& name);  // top | perspective | both

struct MapViewOptions {
  int width = 1600, height = 800;  // of the whole image (both: two halves)
  MapViewKind kind = MapViewKind::kBoth;
  float point_size = 2.0f;
  bool labels = true;              // view titles and the legend
};

struct MapRender {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;  // row-major, top row first
  // The top view's world -> pixel mapping (column, row; for tests), when drawn.
  std::optional<Eigen::Matrix<double, 2, 4>> top_projection;
};

// Renders with OSMesa (software; no display). Throws InputError when there is nothing
// to draw, LogicError when no OSMesa context can be made.
MapRender RenderMapView(const MapView& view, const MapViewOptions& options);

// Writes the render as PNG (atomically).
void WriteMapRenderPng(const MapRender& render, const std::string& path);

}  // namespace mhslam::eval
