// Small SE(3) helpers for the optimisers: the tangent is (rho, phi) with the
// translation part first, and every update is a *left* perturbation,
//     T <- Exp(delta) * T,
// so a point p' = T p moves by d p' = rho + phi x p' (first order).
#pragma once

#include <Eigen/Core>

#include "core/pose.h"

namespace mhslam::slam {

using Vector6d = Eigen::Matrix<double, 6, 1>;

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& phi);
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);
// Exp of the tangent (rho, phi), using the SO(3) left Jacobian for the translation.
Pose3 ExpSE3(const Vector6d& delta);
Vector6d LogSE3(const Pose3& T);

// Pose stored in 7 doubles (tx ty tz qx qy qz qw), the layout of the optimisers'
// parameter blocks.
void PoseToParams(const Pose3& T, double* p);
Pose3 ParamsToPose(const double* p);

}  // namespace mhslam::slam
