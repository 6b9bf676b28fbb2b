// Wall-plane errors of an estimated map against reference walls (the LiDAR reference's
// extracted planes, or the exact truth of gt_map.yaml), once the estimate has been
// brought into the reference frame (by the ATE alignment).
//
// Matching: a pair qualifies when the normals agree within `max_angle_deg` (unsigned)
// and the estimated plane passes within `max_offset_m` of the reference wall's centre;
// pairs are taken greedily by angle-normalised cost, one-to-one. Per matched wall:
//   angle_deg  — angle between the planes' normals (unsigned);
//   offset_m   — distance of the reference wall's centre to the estimated plane;
//   rms_m      — RMS distance of the reference wall's sample points to the estimated
//                plane (independent of the origin, unlike a difference of d).
// Precision = matched / estimated walls, recall = matched / reference walls.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mhslam::eval {

struct WallPlane {
  std::string id;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  // unit, n.x + d = 0
  double d = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();   // a point on the wall, its middle
  std::vector<Eigen::Vector3d> samples;               // points on the wall (reference only)
};

struct WallMatchOptions {
  double max_angle_deg = 10.0;
  double max_offset_m = 0.3;
  // References whose normals face into their room (gt_map.yaml) pair only with walls
  // facing the same way: the two faces of one partition are different walls. LiDAR
  // planes have no side (false).
  bool oriented = false;
  void Check() const;  // throws InputError
};

struct WallError {
  std::string reference_id, estimate_id;
  double angle_deg = 0.0, offset_m = 0.0, rms_m = 0.0;
};

struct WallMetrics {
  std::vector<WallError> matched;
  size_t reference_walls = 0, estimated_walls = 0;
  std::optional<double> precision, recall;  // absent when there is nothing to divide by
  std::optional<double> median_angle_deg, max_angle_deg, median_offset_m, max_offset_m, median_rms_m, max_rms_m;
};

WallMetrics MatchWalls(const std::vector<WallPlane>& reference, const std::vector<WallPlane>& estimate,
                       const WallMatchOptions& options = {});

}  // namespace mhslam::eval
