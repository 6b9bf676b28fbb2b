#include "core/pose.h"

#include <cmath>

#include "core/error.h"

namespace mhslam {

Sim3 Sim3::operator*(const Sim3& other) const {
  Sim3 out;
  out.rotation = rotation * other.rotation;
  out.scale = scale * other.scale;
  out.translation = scale * (rotation * other.translation) + translation;
  return out;
}

Sim3 Sim3::Inverse() const {
  MHSLAM_CHECK(scale > 0.0, "Sim3 scale must be positive, got " << scale);
  Sim3 out;
  out.rotation = rotation.transpose();
  out.scale = 1.0 / scale;
  out.translation = -(out.scale * (out.rotation * translation));
  return out;
}

Pose3 Sim3::Apply(const Pose3& T_b_x) const {
  Pose3 T_a_x = Pose3::Identity();
  T_a_x.linear() = rotation * T_b_x.linear();
  T_a_x.translation() = (*this) * Eigen::Vector3d(T_b_x.translation());
  return T_a_x;
}

Sim3 Sim3::FromPose(const Pose3& T_a_b) {
  Sim3 out;
  out.rotation = T_a_b.linear();
  out.translation = T_a_b.translation();
  return out;
}

Pose3 Sim3::RigidPart() const {
  Pose3 T = Pose3::Identity();
  T.linear() = rotation;
  T.translation() = translation;
  return T;
}

double RotationAngle(const Eigen::Matrix3d& R) {
  const double c = 0.5 * (R.trace() - 1.0);
  const Eigen::Vector3d axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double s = 0.5 * axis_sin.norm();
  return std::atan2(s, c);
}

Pose3 PoseFromPositionQuatXYZW(const Eigen::Vector3d& p, double qx, double qy, double qz,
                               double qw) {
  Eigen::Quaterniond q(qw, qx, qy, qz);  // Eigen's constructor order is (w, x, y, z)
  const double n = q.norm();
  MHSLAM_CHECK(n > 0.0 && std::isfinite(n), "quaternion must be finite and non-zero");
  q.coeffs() /= n;
  Pose3 T = Pose3::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

}  // namespace mhslam
