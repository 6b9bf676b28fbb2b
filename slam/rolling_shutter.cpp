#include "slam/rolling_shutter.h"

#include <algorithm>

#include "slam/se3.h"

namespace mhslam::slam {

Eigen::Vector3d CameraAngularRate(const Eigen::Matrix3d& R_vel, double dt) {
  if (!(dt > 0.0)) return Eigen::Vector3d::Zero();
  return LogSO3(R_vel) / dt;
}

Eigen::Vector3d TurnRate(const Eigen::Vector3d& previous, const Eigen::Vector3d& last) {
  Eigen::Vector3d w;
  for (int a = 0; a < 3; ++a) {
    w[a] = previous[a] * last[a] <= 0.0 ? 0.0 : (last[a] > 0.0 ? std::min(previous[a], last[a]) : std::max(previous[a], last[a]));
  }
  return w;
}

Eigen::Matrix3d RollingShutterRotation(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                                       double row) {
  const double dt = (row - 0.5 * (cam.height - 1)) * line_s;
  return ExpSO3(-dt * w);
}

Eigen::Vector2d CompensateRollingShutter(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                                         const Eigen::Vector2d& px) {
  const Eigen::Vector3d b = RollingShutterRotation(cam, line_s, w, px.y()) * cam.Bearing(px);
  // A bearing turned behind the camera cannot happen at frame rates a camera tracks at
  // (the rotation within one readout is a few degrees); keep the pixel if it does.
  if (b.z() <= 1e-6) return px;
  return cam.Project(b);
}

void CompensateRollingShutter(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                              FrameFeatures* f) {
  if (line_s <= 0.0 || w.isZero(0.0)) return;
  for (Eigen::Vector2d& p : f->points) p = CompensateRollingShutter(cam, line_s, w, p);
  for (MarkerObservation& m : f->markers) {
    double row = 0.0;
    for (const Eigen::Vector2d& c : m.corners_undistorted) row += 0.25 * c.y();
    Pose3 R = Pose3::Identity();
    R.linear() = RollingShutterRotation(cam, line_s, w, row);
    for (Pose3& T : m.T_c_m) T = R * T;
    for (Eigen::Vector2d& c : m.corners_undistorted) c = CompensateRollingShutter(cam, line_s, w, c);
  }
}

}  // namespace mhslam::slam
