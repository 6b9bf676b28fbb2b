#include "slam/ba_costs.h"

#include <ceres/autodiff_cost_function.h>

#include "core/room_geometry.h"
#include "slam/map.h"

namespace mhslam::slam {
namespace {

// d(pixel)/d(p_c) for a pinhole camera, 2x3.
Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Eigen::Vector3d& p, double fx, double fy) {
  const double iz = 1.0 / p.z(), iz2 = iz * iz;
  Eigen::Matrix<double, 2, 3> J;
  J << fx * iz, 0, -fx * p.x() * iz2, 0, fy * iz, -fy * p.y() * iz2;
  return J;
}

}  // namespace

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Vector6d d = Eigen::Map<const Vector6d>(delta);
  PoseToParams(ExpSE3(d) * ParamsToPose(x), x_plus_delta);
  return true;
}

bool PoseManifold::PlusJacobian(const double* /*x*/, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topRows<6>().setIdentity();
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<Vector6d> out(y_minus_x);
  out = LogSE3(ParamsToPose(y) * ParamsToPose(x).inverse());
  return true;
}

bool PoseManifold::MinusJacobian(const double* /*x*/, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.leftCols<6>().setIdentity();
  return true;
}

bool PointReprojectionCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Pose3 T_c_w = ParamsToPose(parameters[0]);
  const Eigen::Vector3d X(parameters[1][0], parameters[1][1], parameters[1][2]);
  const Eigen::Vector3d p = T_c_w * X;
  if (p.z() <= 1e-6) {
    // Behind the camera: a constant large residual, no gradient; the outlier test removes it.
    residuals[0] = residuals[1] = 1e3;
    if (jacobians) {
      if (jacobians[0]) std::fill(jacobians[0], jacobians[0] + 14, 0.0);
      if (jacobians[1]) std::fill(jacobians[1], jacobians[1] + 6, 0.0);
    }
    return true;
  }
  const double u = fx_ * p.x() / p.z() + cx_, v = fy_ * p.y() / p.z() + cy_;
  residuals[0] = (obs_.x() - u) * inv_sigma_;
  residuals[1] = (obs_.y() - v) * inv_sigma_;
  if (!jacobians) return true;
  const Eigen::Matrix<double, 2, 3> Jp = -inv_sigma_ * ProjectionJacobian(p, fx_, fy_);
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = Jp;
    J.block<2, 3>(0, 3) = -Jp * Skew(p);
    J.col(6).setZero();
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = Jp * T_c_w.linear();
  }
  return true;
}

MarkerReprojectionCost::MarkerReprojectionCost(const std::array<Eigen::Vector2d, 4>& observed, double size,
                                               double sigma, double fx, double fy, double cx, double cy)
    : obs_(observed), corners_m_(MarkerCorners(size)), inv_sigma_(1.0 / sigma), fx_(fx), fy_(fy), cx_(cx), cy_(cy) {}

MarkerCentreCost::MarkerCentreCost(const Eigen::Vector3d& t_c, double sigma_lateral, double sigma_range) : t_(t_c) {
  const Eigen::Vector3d u = t_c.normalized();
  const Eigen::Matrix3d along = u * u.transpose();
  A_ = (Eigen::Matrix3d::Identity() - along) / sigma_lateral + along / sigma_range;
}

bool MarkerCentreCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Pose3 T_c_w = ParamsToPose(parameters[0]);
  const Eigen::Vector3d X(parameters[1][0], parameters[1][1], parameters[1][2]);
  const Eigen::Vector3d p = T_c_w * X;
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = A_ * (p - t_);
  if (!jacobians) return true;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = A_;
    J.block<3, 3>(0, 3) = -A_ * Skew(p);
    J.col(6).setZero();
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = A_ * T_c_w.linear();
  }
  return true;
}

bool MarkerReprojectionCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Pose3 T_c_w = ParamsToPose(parameters[0]);
  const Pose3 T_w_m = ParamsToPose(parameters[1]);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d pw = T_w_m * corners_m_[static_cast<size_t>(k)];
    const Eigen::Vector3d p = T_c_w * pw;
    if (p.z() <= 1e-6) {
      residuals[2 * k] = residuals[2 * k + 1] = 1e3;
      if (jacobians) {
        for (int b = 0; b < 2; ++b) {
          if (!jacobians[b]) continue;
          for (int c = 0; c < 14; ++c) jacobians[b][2 * k * 7 + c] = 0.0;
        }
      }
      continue;
    }
    const double u = fx_ * p.x() / p.z() + cx_, v = fy_ * p.y() / p.z() + cy_;
    residuals[2 * k] = (obs_[static_cast<size_t>(k)].x() - u) * inv_sigma_;
    residuals[2 * k + 1] = (obs_[static_cast<size_t>(k)].y() - v) * inv_sigma_;
    if (!jacobians) continue;
    const Eigen::Matrix<double, 2, 3> Jp = -inv_sigma_ * ProjectionJacobian(p, fx_, fy_);
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 8, 7, Eigen::RowMajor>> J(jacobians[0]);
      J.block<2, 3>(2 * k, 0) = Jp;
      J.block<2, 3>(2 * k, 3) = -Jp * Skew(p);
      J.block<2, 1>(2 * k, 6).setZero();
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 8, 7, Eigen::RowMajor>> J(jacobians[1]);
      const Eigen::Matrix<double, 2, 3> JR = Jp * T_c_w.linear();
      J.block<2, 3>(2 * k, 0) = JR;
      J.block<2, 3>(2 * k, 3) = -JR * Skew(pw);
      J.block<2, 1>(2 * k, 6).setZero();
    }
  }
  return true;
}

bool MarkerOnWallCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Pose3 T = ParamsToPose(parameters[0]);
  const Eigen::Vector3d n(parameters[1][0], parameters[1][1], parameters[1][2]);
  const double d = parameters[2][0];
  const Eigen::Matrix3d& R = T.linear();
  const Eigen::Vector3d& t = T.translation();
  const Eigen::Vector3d a = R.transpose() * n;
  residuals[0] = a.x() * inv_sa_;
  residuals[1] = a.y() * inv_sa_;
  residuals[2] = (n.dot(t) + d) * inv_sd_;
  if (!jacobians) return true;
  if (jacobians[0]) {  // left perturbation [rho, phi] of T_w_m
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    const Eigen::Matrix3d da_dphi = R.transpose() * Skew(n);
    J.block<2, 3>(0, 3) = da_dphi.topRows<2>() * inv_sa_;
    J.block<1, 3>(2, 0) = n.transpose() * inv_sd_;
    J.block<1, 3>(2, 3) = t.cross(n).transpose() * inv_sd_;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J.topRows<2>() = R.transpose().topRows<2>() * inv_sa_;
    J.row(2) = t.transpose() * inv_sd_;
  }
  if (jacobians[2]) {
    jacobians[2][0] = 0.0;
    jacobians[2][1] = 0.0;
    jacobians[2][2] = inv_sd_;
  }
  return true;
}

bool PointOnWallCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* X = parameters[0];
  const double* n = parameters[1];
  residuals[0] = (n[0] * X[0] + n[1] * X[1] + n[2] * X[2] + parameters[2][0]) * inv_s_;
  if (!jacobians) return true;
  for (int i = 0; i < 3; ++i) {
    if (jacobians[0]) jacobians[0][i] = n[i] * inv_s_;
    if (jacobians[1]) jacobians[1][i] = X[i] * inv_s_;
  }
  if (jacobians[2]) jacobians[2][0] = inv_s_;
  return true;
}

namespace {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

struct TwoWallRoomResidual {
  Eigen::Vector3d anchor;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* eta, const T* n_a, const T* d_a, const T* n_b, const T* d_b, T* r) const {
    const Vec3<T> f = TwoWallRoomCentre(Vec3<T>(Eigen::Map<const Vec3<T>>(n_a)), d_a[0],
                                        Vec3<T>(Eigen::Map<const Vec3<T>>(n_b)), d_b[0], Vec3<T>(anchor.cast<T>()));
    Eigen::Map<Vec3<T>> out(r);
    out = (Eigen::Map<const Vec3<T>>(eta) - f) * T(inv_sigma);
    return true;
  }
};

struct FourWallRoomResidual {
  Eigen::Vector3d anchor;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* eta, const T* n_a, const T* d_a, const T* n_b, const T* d_b, const T* n_e, const T* d_e,
                  const T* n_f, const T* d_f, T* r) const {
    auto v = [](const T* p) { return Vec3<T>(Eigen::Map<const Vec3<T>>(p)); };
    const Vec3<T> f = FourWallRoomCentre(v(n_a), d_a[0], v(n_b), d_b[0], v(n_e), d_e[0], v(n_f), d_f[0],
                                         Vec3<T>(anchor.cast<T>()));
    Eigen::Map<Vec3<T>> out(r);
    out = (Eigen::Map<const Vec3<T>>(eta) - f) * T(inv_sigma);
    return true;
  }
};

}  // namespace

ceres::CostFunction* NewTwoWallRoomCost(const Eigen::Vector3d& anchor, double sigma_m) {
  return new ceres::AutoDiffCostFunction<TwoWallRoomResidual, 3, 3, 3, 1, 3, 1>(
      new TwoWallRoomResidual{anchor, 1.0 / sigma_m});
}

ceres::CostFunction* NewFourWallRoomCost(const Eigen::Vector3d& anchor, double sigma_m) {
  return new ceres::AutoDiffCostFunction<FourWallRoomResidual, 3, 3, 3, 1, 3, 1, 3, 1, 3, 1>(
      new FourWallRoomResidual{anchor, 1.0 / sigma_m});
}

bool OppositeWallsCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  for (int i = 0; i < 3; ++i) residuals[i] = (parameters[0][i] + parameters[1][i]) * inv_s_;
  for (int b = 0; b < 2; ++b) {
    if (!jacobians || !jacobians[b]) continue;
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[b]);
    J = Eigen::Matrix3d::Identity() * inv_s_;
  }
  return true;
}

bool PerpendicularWallsCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> a(parameters[0]), e(parameters[1]);
  residuals[0] = a.dot(e) * inv_s_;
  for (int b = 0; b < 2; ++b) {
    if (!jacobians || !jacobians[b]) continue;
    Eigen::Map<Eigen::Vector3d> J(jacobians[b]);
    J = (b == 0 ? e : a) * inv_s_;
  }
  return true;
}

}  // namespace mhslam::slam
