#include "core/trajectory.h"

#include "core/error.h"

namespace mhslam {

Pose3 Trajectory::pose(size_t i) const {
  Pose3 T = Pose3::Identity();
  T.linear() = orientations[i].toRotationMatrix();
  T.translation() = positions[i];
  return T;
}

void Trajectory::Reserve(size_t n, bool with_stamps) {
  if (with_stamps) stamps.reserve(n);
  positions.reserve(n);
  orientations.reserve(n);
}

void Trajectory::Append(double stamp, const Pose3& T_w_c) {
  stamps.push_back(stamp);
  Append(T_w_c);
}

void Trajectory::Append(const Pose3& T_w_c) {
  positions.push_back(T_w_c.translation());
  orientations.emplace_back(T_w_c.linear());
  orientations.back().normalize();
}

Trajectory Trajectory::Select(const std::vector<size_t>& indices) const {
  Trajectory out;
  out.Reserve(indices.size(), has_stamps());
  for (size_t i : indices) {
    MHSLAM_CHECK(i < size(), "index " << i << " out of range " << size());
    if (has_stamps()) out.stamps.push_back(stamps[i]);
    out.positions.push_back(positions[i]);
    out.orientations.push_back(orientations[i]);
  }
  return out;
}

double Trajectory::PathLength() const {
  double length = 0.0;
  for (size_t i = 1; i < positions.size(); ++i) length += (positions[i] - positions[i - 1]).norm();
  return length;
}

}  // namespace mhslam
