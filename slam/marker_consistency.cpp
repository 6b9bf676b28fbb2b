#include "slam/marker_consistency.h"

#include <algorithm>
#include <cmath>

namespace mhslam::slam {

MarkerConsistency CheckMarkers(const Map& map, const PinholeCamera& cam, const std::vector<MarkerObservation>& detected,
                               const Pose3& T_c_w, const MarkerConsistencyOptions& o) {
  MarkerConsistency out;
  const Pose3 T_w_c = T_c_w.inverse();
  const auto is_detected = [&](int id) {
    return std::any_of(detected.begin(), detected.end(), [&](const MarkerObservation& d) { return d.id == id; });
  };
  // A detection's centre in the world; both IPPE solutions share it (they differ in the
  // tilt), the normal is taken from the one nearer the mapped marker's.
  for (const MarkerObservation& d : detected) {
    const Eigen::Vector3d c_cam = d.T_c_m[0].translation();
    if (c_cam.z() <= 0.0) continue;
    const Eigen::Vector3d c_w = T_w_c * c_cam;
    for (const auto& [id, m] : map.markers()) {
      if (id == d.id || !m.valid) continue;
      const double tol = o.overlap_sides * m.size + o.depth_fraction * c_cam.z();
      if ((m.T_w_m.translation() - c_w).norm() > tol) continue;
      const Eigen::Vector3d n_map = m.T_w_m.linear().col(2);
      double best = -1.0;
      for (const Pose3& T : d.T_c_m) best = std::max(best, (T_w_c.linear() * T.linear().col(2)).dot(n_map));
      if (best >= std::cos(M_PI / 4.0)) out.foreign.emplace_back(d.id, id);
    }
  }
  for (const auto& [id, m] : map.markers()) {
    if (!m.valid || is_detected(id)) continue;
    const Eigen::Vector3d c_cam = T_c_w * m.T_w_m.translation();
    if (c_cam.z() <= 0.1) continue;
    const Eigen::Vector3d n_cam = T_c_w.linear() * m.T_w_m.linear().col(2);
    if (-n_cam.dot(c_cam.normalized()) < o.min_facing) continue;  // seen edge-on or from behind
    const auto corners = m.CornersWorld();
    bool inside = true;
    double side = 0.0;
    Eigen::Vector2d prev;
    for (size_t i = 0; i <= corners.size() && inside; ++i) {
      const Eigen::Vector3d p = T_c_w * corners[i % corners.size()];
      if (p.z() <= 0.1) {
        inside = false;
        break;
      }
      const Eigen::Vector2d px = cam.Project(p);
      inside = px.x() >= o.margin_px && px.y() >= o.margin_px && px.x() <= cam.width - 1 - o.margin_px &&
               px.y() <= cam.height - 1 - o.margin_px;
      if (i > 0) side += (px - prev).norm();
      prev = px;
    }
    if (inside && side / 4.0 >= o.min_side_px) out.missing.push_back(id);
  }
  return out;
}

double MarkerTurnAgainstMap(const MarkerObservation& view, const Pose3& T_c_w, const Pose3& T_w_m) {
  const Eigen::Matrix3d R_pred = (T_c_w * T_w_m).linear();
  double turn = M_PI;
  for (const Pose3& T : view.T_c_m) turn = std::min(turn, RotationAngle(T.linear() * R_pred.transpose()));
  return turn;
}

}  // namespace mhslam::slam
