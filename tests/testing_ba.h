// Jacobian checks of Ceres cost functions for the SLAM tests: numeric differentiation
// through the tangent of a pose block (PoseManifold::Plus) or of a Euclidean block,
// and the tangent Jacobian Ceres forms from a cost's own (ambient times PlusJacobian).
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>

#include "slam/ba_costs.h"

namespace mhslam::slam {

// Numeric Jacobian of a cost with respect to the tangent of one pose block (through
// PoseManifold::Plus) or a Euclidean block.
inline Eigen::MatrixXd NumericJacobian(const ceres::CostFunction& cost, std::vector<double*> blocks, size_t which,
                                bool pose) {
  const int nr = cost.num_residuals();
  const int dim = pose ? 6 : cost.parameter_block_sizes()[which];
  Eigen::MatrixXd J(nr, dim);
  PoseManifold manifold;
  const int size = cost.parameter_block_sizes()[which];
  std::vector<double> original(blocks[which], blocks[which] + size), moved(static_cast<size_t>(size));
  for (int d = 0; d < dim; ++d) {
    Eigen::VectorXd rp(nr), rm(nr);
    for (int sign : {1, -1}) {
      const double h = 1e-6 * sign;
      if (pose) {
        double delta[6] = {0, 0, 0, 0, 0, 0};
        delta[d] = h;
        manifold.Plus(original.data(), delta, moved.data());
      } else {
        moved = original;
        moved[static_cast<size_t>(d)] += h;
      }
      std::copy(moved.begin(), moved.end(), blocks[which]);
      cost.Evaluate(blocks.data(), sign > 0 ? rp.data() : rm.data(), nullptr);
    }
    std::copy(original.begin(), original.end(), blocks[which]);
    J.col(d) = (rp - rm) / 2e-6;
  }
  return J;
}

// The tangent Jacobian Ceres forms: ambient Jacobian times PlusJacobian.
inline Eigen::MatrixXd AnalyticTangent(const ceres::CostFunction& cost, std::vector<double*> blocks, size_t which,
                                bool pose) {
  const int nr = cost.num_residuals();
  std::vector<std::vector<double>> storage;
  std::vector<double*> jac;
  for (int size : cost.parameter_block_sizes()) {
    storage.emplace_back(static_cast<size_t>(nr * size));
    jac.push_back(storage.back().data());
  }
  std::vector<double> r(static_cast<size_t>(nr));
  cost.Evaluate(blocks.data(), r.data(), jac.data());
  const int size = cost.parameter_block_sizes()[which];
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(jac[which], nr, size);
  if (!pose) return A;
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  PoseManifold().PlusJacobian(blocks[which], P.data());
  return A * P;
}

}  // namespace mhslam::slam
