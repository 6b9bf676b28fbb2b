// A trajectory: a time-ordered sequence of poses T_w_c (camera/body in the world).
// Stored as structure of arrays so that position-only metrics (the usual ATE)
// touch 24 bytes a pose.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/pose.h"

namespace mhslam {

struct Trajectory {
  // Seconds, strictly increasing. Empty when the format has no stamps (KITTI):
  // then poses are matched by index.
  std::vector<double> stamps;
  std::vector<Eigen::Vector3d> positions;       // p_w_c, metres
  std::vector<Eigen::Quaterniond> orientations;  // q_w_c, unit

  size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool has_stamps() const { return !stamps.empty(); }

  Pose3 pose(size_t i) const;
  void Reserve(size_t n, bool with_stamps);
  // Appends a pose; `stamp` is ignored when the trajectory has no stamps.
  void Append(double stamp, const Pose3& T_w_c);
  void Append(const Pose3& T_w_c);
  // Keeps the listed indices, in that order (repeats allowed).
  Trajectory Select(const std::vector<size_t>& indices) const;
  // Total path length (metres): sum of distances between consecutive positions.
  double PathLength() const;
};

}  // namespace mhslam
