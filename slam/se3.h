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

// T with its rotation replaced by the nearest rotation matrix (polar decomposition).
// A product of poses drifts off SO(3) by rounding, and the motion model feeds its own
// output back (velocity = T_k T_{k-1}^-1, prediction = velocity T_k, each inverse a
// transpose that assumes an exact rotation): the error grows by 1 + sqrt(2) a frame,
// from 1e-16 to 8 % within 40 frames, unless the poses are projected back.
Pose3 Orthonormalised(const Pose3& T);

// Pose stored in 7 doubles (tx ty tz qx qy qz qw), the layout of the optimisers'
// parameter blocks.
void PoseToParams(const Pose3& T, double* p);
Pose3 ParamsToPose(const double* p);

}  // namespace mhslam::slam
