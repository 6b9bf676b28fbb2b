#include "slam/pose_graph.h"

#include <ceres/ceres.h>
#include <ceres/product_manifold.h>

#include <chrono>
#include <map>

#include "slam/se3.h"

namespace mhslam::slam {
namespace {

// r = sqrt(w) (t_E, 2 vec(q_E)) of E = T_meas^-1 * T_a * T_b^-1; blocks (t, q xyzw).
struct RelativePoseError {
  Eigen::Quaterniond q_meas;
  Eigen::Vector3d t_meas;
  double sqrt_w;

  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const V3> ta(a), tb(b);
    const Eigen::Map<const Eigen::Quaternion<T>> qa(a + 3), qb(b + 3);
    const Eigen::Quaternion<T> q_ab = qa * qb.conjugate();
    const V3 t_ab = ta - q_ab * tb;
    const Eigen::Quaternion<T> qm_inv = q_meas.conjugate().cast<T>();
    Eigen::Quaternion<T> q_e = qm_inv * q_ab;
    if (q_e.w() < T(0)) q_e.coeffs() = -q_e.coeffs();
    const V3 t_e = qm_inv * (t_ab - t_meas.cast<T>());
    for (int k = 0; k < 3; ++k) {
      r[k] = T(sqrt_w) * t_e[k];
      r[3 + k] = T(2.0 * sqrt_w) * q_e.vec()[k];
    }
    return true;
  }
};

// The same against a fixed absolute pose (T_b = identity, T_meas = the prior).
struct AbsolutePoseError {
  RelativePoseError rel;
  template <typename T>
  bool operator()(const T* a, T* r) const {
    const T identity[7] = {T(0), T(0), T(0), T(0), T(0), T(0), T(1)};
    return rel(a, identity, r);
  }
};

RelativePoseError MakeError(const Pose3& T_meas, double weight) {
  return {Eigen::Quaterniond(T_meas.linear()).normalized(), T_meas.translation(), std::sqrt(weight)};
}

}  // namespace

std::vector<PoseGraphEdge> EssentialGraph(const Map& map, const PoseGraphOptions& options) {
  std::vector<PoseGraphEdge> edges;
  const auto add = [&](int i, int j, double weight) {
    edges.push_back({i, j, map.keyframe(i).T_c_w * map.keyframe(j).T_c_w.inverse(), weight});
  };
  int previous = -1;
  for (int k = 0; k < map.num_keyframes(); ++k) {
    const KeyFrame& kf = map.keyframe(k);
    if (kf.bad) continue;
    if (previous >= 0) add(previous, k, kf.segment_start || kf.weak_link ? options.segment_weight : 1.0);
    for (const auto& [n, w] : kf.covisible) {
      // Each pair once (from the older keyframe), and not again the chain's edge.
      if (n <= k || w < options.min_covisibility || map.keyframe(n).bad) continue;
      bool chain = true;  // is n the next good keyframe after k?
      for (int m = k + 1; m < n && chain; ++m) chain = map.keyframe(m).bad;
      if (!chain) add(k, n, 1.0);
    }
    previous = k;
  }
  return edges;
}

PoseGraphStats OptimisePoseGraph(Map* map, const std::vector<PoseGraphEdge>& edges,
                                 const std::vector<PoseGraphPrior>& priors, const std::set<int>& fixed,
                                 const PoseGraphOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  PoseGraphStats stats;
  ceres::Problem::Options popts;
  popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(popts);
  ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold> manifold;
  std::map<int, std::array<double, 7>> params;  // by keyframe id: a fixed order
  const auto block = [&](int k) -> double* {
    auto [it, inserted] = params.try_emplace(k);
    if (inserted) {
      PoseToParams(map->keyframe(k).T_c_w, it->second.data());
      problem.AddParameterBlock(it->second.data(), 7, &manifold);
      if (fixed.count(k)) {
        problem.SetParameterBlockConstant(it->second.data());
        ++stats.fixed;
      }
    }
    return it->second.data();
  };
  for (const PoseGraphEdge& e : edges) {
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 7, 7>(
        new RelativePoseError(MakeError(e.T_from_to, e.weight)));
    problem.AddResidualBlock(cost, nullptr, block(e.from), block(e.to));
    ++stats.edges;
  }
  for (const PoseGraphPrior& p : priors) {
    auto* cost = new ceres::AutoDiffCostFunction<AbsolutePoseError, 6, 7>(
        new AbsolutePoseError{MakeError(p.T_c_w, p.weight)});
    problem.AddResidualBlock(cost, nullptr, block(p.keyframe));
    ++stats.edges;
  }
  stats.keyframes = static_cast<int>(params.size());
  if (stats.keyframes > stats.fixed) {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.max_num_iterations = options.iterations;
    so.num_threads = 1;  // deterministic
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    stats.initial_cost = summary.initial_cost;
    stats.final_cost = summary.final_cost;
    for (auto& [k, p] : params) {
      if (!fixed.count(k)) map->keyframe(k).T_c_w = ParamsToPose(p.data());
    }
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

void MoveWithKeyFrames(Map* map, const std::vector<Pose3>& before) {
  const auto correction = [&](int k) {  // world -> world: X' = T'^-1 T X
    return map->keyframe(k).T_c_w.inverse() * before[static_cast<size_t>(k)];
  };
  const auto known = [&](int k) { return k >= 0 && static_cast<size_t>(k) < before.size(); };
  for (int p = 0; p < map->num_points(); ++p) {
    MapPoint& mp = map->point(p);
    if (mp.bad) continue;
    int ref = mp.first_keyframe;
    if (!known(ref) || !mp.observations.count(ref)) ref = mp.observations.empty() ? -1 : mp.observations.begin()->first;
    if (!known(ref)) continue;
    mp.position = correction(ref) * mp.position;
    const Eigen::Vector3d n = correction(ref).linear() * mp.normal;
    mp.normal = n.normalized();
  }
  for (auto& [id, mm] : map->markers()) {
    if (!mm.valid || mm.observations.empty() || !known(mm.observations.front().keyframe)) continue;
    mm.T_w_m = correction(mm.observations.front().keyframe) * mm.T_w_m;
  }
}

}  // namespace mhslam::slam
