#include "eval/align.h"

#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "core/error.h"

namespace mhslam::eval {

std::optional<AlignmentMode> ParseAlignmentMode(const std::string& name) {
  if (name == "none") return AlignmentMode::kNone;
  if (name == "se3") return AlignmentMode::kSE3;
  if (name == "sim3") return AlignmentMode::kSim3;
  if (name == "scale") return AlignmentMode::kScale;
  if (name == "origin") return AlignmentMode::kOrigin;
  return std::nullopt;
}

const char* AlignmentModeName(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kNone: return "none";
    case AlignmentMode::kSE3: return "se3";
    case AlignmentMode::kSim3: return "sim3";
    case AlignmentMode::kScale: return "scale";
    case AlignmentMode::kOrigin: return "origin";
  }
  return "?";
}

std::string AlignmentDescription(AlignmentMode mode) {
  switch (mode) {
    case AlignmentMode::kNone: return "no alignment";
    case AlignmentMode::kSE3: return "SE(3) Umeyama alignment";
    case AlignmentMode::kSim3: return "Sim(3) Umeyama alignment";
    case AlignmentMode::kScale: return "scale correction only (Umeyama scale)";
    case AlignmentMode::kOrigin: return "origin alignment (first poses)";
  }
  return "?";
}

namespace {

// Umeyama over `count` pairs given by accessors est(k), ref(k) (no copies).
template <typename EstAt, typename RefAt>
// `extra` is added to the positions' cross-covariance before its SVD (PoseAlignment's
// orientation term, already divided by count).
std::optional<Sim3> UmeyamaImpl(size_t count, const EstAt& est, const RefAt& ref, bool with_scale,
                                const Eigen::Matrix3d& extra = Eigen::Matrix3d::Zero()) {
  if (count == 0) return std::nullopt;
  const double inv_n = 1.0 / static_cast<double>(count);
  Eigen::Vector3d mean_est = Eigen::Vector3d::Zero(), mean_ref = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < count; ++i) {
    mean_est += est(i);
    mean_ref += ref(i);
  }
  mean_est *= inv_n;
  mean_ref *= inv_n;
  double sigma_est = 0.0;  // mean squared distance of the estimate's points to their centroid
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // (1/n) sum (ref - mean_ref)(est - mean_est)^T
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d de = est(i) - mean_est;
    const Eigen::Vector3d dr = ref(i) - mean_ref;
    sigma_est += de.squaredNorm();
    cov.noalias() += dr * de.transpose();
  }
  sigma_est *= inv_n;
  cov *= inv_n;
  cov += extra;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  const double eps = std::numeric_limits<double>::epsilon();
  const int rank = (d.array() > eps).count();
  if (rank < 2) return std::nullopt;
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;

  Sim3 out;
  out.rotation = svd.matrixU() * S * svd.matrixV().transpose();
  if (with_scale) {
    if (!(sigma_est > 0.0)) return std::nullopt;
    out.scale = (d.asDiagonal() * S).trace() / sigma_est;
  }
  out.translation = mean_ref - out.scale * (out.rotation * mean_est);
  return out;
}

}  // namespace

std::optional<Sim3> Umeyama(const std::vector<Eigen::Vector3d>& p_est,
                            const std::vector<Eigen::Vector3d>& p_ref, bool with_scale,
                            size_t count) {
  MHSLAM_CHECK(p_est.size() >= count && p_ref.size() >= count, "Umeyama: too few points");
  return UmeyamaImpl(
      count, [&](size_t k) -> const Eigen::Vector3d& { return p_est[k]; },
      [&](size_t k) -> const Eigen::Vector3d& { return p_ref[k]; }, with_scale);
}

Sim3 ComputeAlignment(const Trajectory& ref, const Trajectory& est, AlignmentMode mode, long n_to_align) {
  MHSLAM_CHECK(ref.size() == est.size(), "alignment needs associated trajectories");
  return ComputeAlignment(ref, est, AssociateByIndex(ref, est), mode, n_to_align);
}

Sim3 ComputeAlignment(const Trajectory& ref, const Trajectory& est, const Association& association,
                      AlignmentMode mode, long n_to_align) {
  const size_t pairs = association.size();
  const size_t n = (n_to_align <= 0 || static_cast<size_t>(n_to_align) > pairs) ? pairs
                                                                               : static_cast<size_t>(n_to_align);
  switch (mode) {
    case AlignmentMode::kNone: return Sim3();
    case AlignmentMode::kOrigin: {
      if (n < 1) throw InputError("origin alignment needs at least 1 associated pose pair, found 0");
      return Sim3::FromPose(ref.pose(association.ref_indices[0]) * est.pose(association.est_indices[0]).inverse());
    }
    case AlignmentMode::kSE3:
    case AlignmentMode::kSim3:
    case AlignmentMode::kScale: {
      if (n < 3) {
        throw InputError(std::string(AlignmentDescription(mode)) + " needs at least 3 associated pose pairs, found " +
                         std::to_string(n));
      }
      const auto S = UmeyamaImpl(
          n, [&](size_t k) -> const Eigen::Vector3d& { return est.positions[association.est_indices[k]]; },
          [&](size_t k) -> const Eigen::Vector3d& { return ref.positions[association.ref_indices[k]]; },
          mode != AlignmentMode::kSE3);
      if (!S) {
        throw InputError(std::string(AlignmentDescription(mode)) + " is degenerate for these " + std::to_string(n) +
                         " pose pairs: the positions are (nearly) collinear or coincide");
      }
      if (mode == AlignmentMode::kScale) {
        Sim3 scale_only;
        scale_only.scale = S->scale;
        return scale_only;
      }
      return *S;
    }
  }
  MHSLAM_CHECK(false, "unknown alignment mode");
  return Sim3();
}

Sim3 PoseAlignment(const Trajectory& ref, const Trajectory& est, const Association& association,
                   double orientation_weight_m2) {
  const size_t n = association.size();
  if (n < 1) throw InputError("pose alignment needs at least 1 associated pose pair, found 0");
  Eigen::Matrix3d orientations = Eigen::Matrix3d::Zero();  // (w / n) sum R_ref R_est^T
  for (size_t k = 0; k < n; ++k) {
    orientations.noalias() += ref.orientations[association.ref_indices[k]].toRotationMatrix() *
                              est.orientations[association.est_indices[k]].toRotationMatrix().transpose();
  }
  orientations *= orientation_weight_m2 / static_cast<double>(n);
  const auto S = UmeyamaImpl(
      n, [&](size_t k) -> const Eigen::Vector3d& { return est.positions[association.est_indices[k]]; },
      [&](size_t k) -> const Eigen::Vector3d& { return ref.positions[association.ref_indices[k]]; }, false,
      orientations);
  if (!S) throw InputError("pose alignment is degenerate for these " + std::to_string(n) + " pose pairs");
  return *S;
}

Trajectory ApplyAlignment(const Sim3& S_ref_est, const Trajectory& est) {
  Trajectory out = est;
  const Eigen::Quaterniond q(S_ref_est.rotation);
  for (size_t i = 0; i < out.size(); ++i) {
    out.positions[i] = S_ref_est * est.positions[i];
    out.orientations[i] = (q * est.orientations[i]).normalized();
  }
  return out;
}

}  // namespace mhslam::eval
