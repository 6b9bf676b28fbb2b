#include "slam/rolling_shutter.h"

#include <algorithm>

#include <Eigen/Cholesky>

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

double RowTime(const PinholeCamera& cam, double line_s, double row) { return (row - 0.5 * (cam.height - 1)) * line_s; }

Eigen::Matrix3d RollingShutterRotation(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                                       double row) {
  return ExpSO3(-RowTime(cam, line_s, row) * w);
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

namespace mhslam::slam {

namespace {

// The field's two rows at normalised (x, y).
Eigen::Matrix<double, 2, 6> MotionFieldRows(double x, double y) {
  Eigen::Matrix<double, 2, 6> A;
  A << x * y, -(1.0 + x * x), y, -1.0, 0.0, x,  //
      1.0 + y * y, -x * y, -x, 0.0, -1.0, y;
  return A;
}

}  // namespace

bool FitMotionField(const PinholeCamera& cam, const std::vector<Eigen::Vector2d>& px,
                    const std::vector<Eigen::Vector2d>& flow_px_s, double huber_px_s, MotionField* field) {
  if (px.size() != flow_px_s.size() || px.size() < 8) return false;
  MotionField a = MotionField::Zero();
  std::vector<double> w(px.size(), 1.0);
  for (int round = 0; round < 3; ++round) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    MotionField g = MotionField::Zero();
    for (size_t i = 0; i < px.size(); ++i) {
      // rows scaled to pixels: the residuals (and the Huber threshold) are in pixels a second
      Eigen::Matrix<double, 2, 6> A = MotionFieldRows((px[i].x() - cam.cx) / cam.fx, (px[i].y() - cam.cy) / cam.fy);
      A.row(0) *= cam.fx;
      A.row(1) *= cam.fy;
      H.noalias() += w[i] * A.transpose() * A;
      g.noalias() += w[i] * A.transpose() * flow_px_s[i];
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-10)) return false;
    a = ldlt.solve(g);
    if (!a.allFinite()) return false;
    for (size_t i = 0; i < px.size(); ++i) {
      const double e = (MotionFieldFlow(cam, a, px[i]) - flow_px_s[i]).norm();
      w[i] = e > huber_px_s ? huber_px_s / e : 1.0;
    }
  }
  *field = a;
  return true;
}

Eigen::Vector2d MotionFieldFlow(const PinholeCamera& cam, const MotionField& field, const Eigen::Vector2d& px) {
  const Eigen::Vector2d n = MotionFieldRows((px.x() - cam.cx) / cam.fx, (px.y() - cam.cy) / cam.fy) * field;
  return {cam.fx * n.x(), cam.fy * n.y()};
}

Eigen::Vector2d CompensateByFlow(const PinholeCamera& cam, double line_s, const Eigen::Vector2d& px,
                                 const Eigen::Vector2d& flow_px_s) {
  return px - RowTime(cam, line_s, px.y()) * flow_px_s;
}

}  // namespace mhslam::slam
