#include "slam/se3.h"

#include <cmath>

#include <Eigen/SVD>

namespace mhslam::slam {
namespace {

// Left Jacobian of SO(3) and its inverse.
Eigen::Matrix3d LeftJacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = Skew(phi);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() + 0.5 * W;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * W + (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

Eigen::Matrix3d LeftJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = Skew(phi);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() - 0.5 * W;
  const double half = 0.5 * theta;
  const double cot = half / std::tan(half);
  return Eigen::Matrix3d::Identity() - 0.5 * W + (1.0 - cot) / (theta * theta) * W * W;
}

}  // namespace

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < 1e-10) return Eigen::Matrix3d::Identity() + Skew(phi);
  return Eigen::AngleAxisd(theta, phi / theta).toRotationMatrix();
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Pose3 ExpSE3(const Vector6d& delta) {
  const Eigen::Vector3d phi = delta.tail<3>();
  Pose3 T = Pose3::Identity();
  T.linear() = ExpSO3(phi);
  T.translation() = LeftJacobian(phi) * delta.head<3>();
  return T;
}

Pose3 Orthonormalised(const Pose3& T) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  Pose3 out = T;
  out.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  return out;
}

Vector6d LogSE3(const Pose3& T) {
  Vector6d v;
  const Eigen::Vector3d phi = LogSO3(T.linear());
  v.tail<3>() = phi;
  v.head<3>() = LeftJacobianInverse(phi) * T.translation();
  return v;
}

void PoseToParams(const Pose3& T, double* p) {
  const Eigen::Quaterniond q(T.linear());
  p[0] = T.translation().x();
  p[1] = T.translation().y();
  p[2] = T.translation().z();
  p[3] = q.x();
  p[4] = q.y();
  p[5] = q.z();
  p[6] = q.w();
}

Pose3 ParamsToPose(const double* p) {
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::Quaterniond(p[6], p[3], p[4], p[5]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return T;
}

}  // namespace mhslam::slam
