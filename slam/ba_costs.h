// Ceres pieces of the bundle adjustments, with analytic Jacobians (tested against
// numeric differentiation in tests/slam_ba_test.cpp). Include only in .cpp files:
// Ceres headers are heavy.
//
// Poses are 7-double blocks (tx ty tz qx qy qz qw) on PoseManifold, whose tangent is
// the left perturbation of se3.h. The cost functions report their Jacobian with
// respect to that tangent in the first six columns of the 7-wide block (the last is
// zero) and PoseManifold::PlusJacobian is [I6; 0], so the product Ceres forms is the
// true tangent Jacobian (the device VINS-Mono and others use).
#pragma once

#include <ceres/ceres.h>

#include "slam/se3.h"

namespace mhslam::slam {

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

// Reprojection of a world point into a camera: residual (obs - proj) / sigma, pixels.
// Blocks: T_c_w (7), X_w (3).
class PointReprojectionCost : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  PointReprojectionCost(const Eigen::Vector2d& observed, double sigma, double fx, double fy, double cx, double cy)
      : obs_(observed), inv_sigma_(1.0 / sigma), fx_(fx), fy_(fy), cx_(cx), cy_(cy) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector2d obs_;
  double inv_sigma_, fx_, fy_, cx_, cy_;
};

// The four corners of a square marker of known size: residual 8 = 4 x (obs - proj) / sigma.
// Blocks: T_c_w (7), T_w_m (7).
class MarkerReprojectionCost : public ceres::SizedCostFunction<8, 7, 7> {
 public:
  MarkerReprojectionCost(const std::array<Eigen::Vector2d, 4>& observed, double size, double sigma, double fx,
                         double fy, double cx, double cy);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::array<Eigen::Vector2d, 4> obs_;
  std::array<Eigen::Vector3d, 4> corners_m_;
  double inv_sigma_, fx_, fy_, cx_, cy_;
};

// A marker's centre seen from a camera at a measured position t (camera frame, metres):
// IPPE's two solutions for an ambiguous view disagree in orientation, hardly in where
// the centre is, and its distance comes from the marker's known size. Residual 3 =
// A (T_c_w X - t), A = (I - u u^T) / sigma_lateral + u u^T / sigma_range, u = t / |t|:
// the error across the line of sight in units of the lateral sigma, along it in those
// of the range's. Blocks: T_c_w (7), X_w (3, the centre).
class MarkerCentreCost : public ceres::SizedCostFunction<3, 7, 3> {
 public:
  MarkerCentreCost(const Eigen::Vector3d& t_c, double sigma_lateral, double sigma_range);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d t_;
  Eigen::Matrix3d A_;
};

// Marker-to-wall factor (paper eq. 2): a marker lies on its wall. The wall's normal
// expressed in the marker frame must be the marker's z axis, and the marker's centre
// must be on the plane: residual 3 = [(R_w_m^T n).x / sa, (R_w_m^T n).y / sa,
// (n . t_w_m + d) / sd]. The first two are the sines of the paper's azimuth and
// elevation differences in the marker frame (without their singularity at the poles);
// the third is its perpendicular distance.
// Blocks: T_w_m (7), wall normal n (3, unit: ceres::SphereManifold<3>), wall d (1).
class MarkerOnWallCost : public ceres::SizedCostFunction<3, 7, 3, 1> {
 public:
  MarkerOnWallCost(double sigma_angle_rad, double sigma_offset_m)
      : inv_sa_(1.0 / sigma_angle_rad), inv_sd_(1.0 / sigma_offset_m) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double inv_sa_, inv_sd_;
};

// Point-on-wall factor (optional, LocalBaOptions::point_on_wall): a map point assigned
// to a wall lies on its plane: residual 1 = (n . X + d) / sigma.
// Blocks: X (3), wall normal n (3, unit), wall d (1).
class PointOnWallCost : public ceres::SizedCostFunction<1, 3, 3, 1> {
 public:
  explicit PointOnWallCost(double sigma_m) : inv_s_(1.0 / sigma_m) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double inv_s_;
};

// Wall-to-room factors (paper eqs. 4 and 6): the room node's centre eta is the centre
// its walls give for the anchor c (core/room_geometry.h): residual 3 =
// (eta - f(walls, c)) / sigma. Blocks: eta (3), then per wall its normal (3, unit) and
// d (1): walls a, b for a two-wall room; a, b, e, f (two opposite pairs) for a
// four-wall room. Automatic derivatives (the functors live in ba_costs.cpp).
ceres::CostFunction* NewTwoWallRoomCost(const Eigen::Vector3d& anchor, double sigma_m);
ceres::CostFunction* NewFourWallRoomCost(const Eigen::Vector3d& anchor, double sigma_m);

// Room structure: opposite walls (inward normals) are parallel, residual 3 =
// (n_a + n_b) / sigma, about the angle between them off anti-parallel (rank 2 on the
// spheres). Blocks: n_a (3), n_b (3).
class OppositeWallsCost : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  explicit OppositeWallsCost(double sigma_rad) : inv_s_(1.0 / sigma_rad) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double inv_s_;
};

// The two pairs of a four-wall room are perpendicular: residual 1 = (n_a . n_e) / sigma.
// Blocks: n_a (3), n_e (3).
class PerpendicularWallsCost : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  explicit PerpendicularWallsCost(double sigma_rad) : inv_s_(1.0 / sigma_rad) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double inv_s_;
};

}  // namespace mhslam::slam
