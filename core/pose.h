// Pose conventions shared by every mhslam module (DESIGN.md, "Conventions").
//
//  - A pose is written T_a_b and maps a point from frame b into frame a:
//        p_a = T_a_b * p_b,   T_a_c = T_a_b * T_b_c,   T_b_a = T_a_b.inverse().
//    T_w_c is the camera pose in the world.
//  - Camera frame: OpenCV (x right, y down, z forward). Scene world frame: z up.
//  - Units: metres, radians, seconds (timestamps are double seconds).
//  - Quaternions: Eigen stores (x, y, z, w) but its constructor takes (w, x, y, z);
//    TUM lines are "t tx ty tz qx qy qz qw"; EuRoC CSV columns are "qw qx qy qz";
//    Ceres' rotation.h takes w x y z. Every reader and writer states its order.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mhslam {

using Pose3 = Eigen::Isometry3d;

// A similarity transform S_a_b: p_a = scale * R_a_b * p_b + t_a_b.
struct Sim3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;  // dimensionless, > 0

  Eigen::Vector3d operator*(const Eigen::Vector3d& p_b) const {
    return scale * (rotation * p_b) + translation;
  }
  // Composition S_a_c = S_a_b * S_b_c.
  Sim3 operator*(const Sim3& other) const;
  Sim3 Inverse() const;
  // Applies the similarity to a pose: rotation R*R_b, position s*R*p + t.
  Pose3 Apply(const Pose3& T_b_x) const;
  static Sim3 FromPose(const Pose3& T_a_b);
  Pose3 RigidPart() const;
};

// Rotation angle of R in [0, pi] (radians), accurate near 0 and pi (atan2 form).
double RotationAngle(const Eigen::Matrix3d& R);

// Builds a pose from a position and a quaternion given in (x, y, z, w) order,
// as TUM files store it. The quaternion is normalised; it must not be zero.
Pose3 PoseFromPositionQuatXYZW(const Eigen::Vector3d& p, double qx, double qy, double qz,
                               double qw);

}  // namespace mhslam
