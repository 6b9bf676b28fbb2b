#include "eval/pose_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace mhslam::eval {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;
}

std::optional<PoseRelation> ParsePoseRelation(const std::string& name) {
  if (name == "trans_part") return PoseRelation::kTranslationPart;
  if (name == "angle_deg") return PoseRelation::kRotationAngleDeg;
  if (name == "angle_rad") return PoseRelation::kRotationAngleRad;
  if (name == "rot_part") return PoseRelation::kRotationPart;
  if (name == "full") return PoseRelation::kFullTransformation;
  return std::nullopt;
}

const char* PoseRelationName(PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslationPart: return "trans_part";
    case PoseRelation::kRotationAngleDeg: return "angle_deg";
    case PoseRelation::kRotationAngleRad: return "angle_rad";
    case PoseRelation::kRotationPart: return "rot_part";
    case PoseRelation::kFullTransformation: return "full";
  }
  return "?";
}

const char* PoseRelationDescription(PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslationPart: return "translation part";
    case PoseRelation::kRotationAngleDeg: return "rotation angle in degrees";
    case PoseRelation::kRotationAngleRad: return "rotation angle in radians";
    case PoseRelation::kRotationPart: return "rotation part";
    case PoseRelation::kFullTransformation: return "full transformation";
  }
  return "?";
}

const char* PoseRelationUnit(PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslationPart: return "m";
    case PoseRelation::kRotationAngleDeg: return "deg";
    case PoseRelation::kRotationAngleRad: return "rad";
    case PoseRelation::kRotationPart:
    case PoseRelation::kFullTransformation: return "";
  }
  return "";
}

double PoseErrorValue(const Pose3& E, PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslationPart: return E.translation().norm();
    case PoseRelation::kRotationAngleDeg: return RotationAngle(E.linear()) * kRadToDeg;
    case PoseRelation::kRotationAngleRad: return RotationAngle(E.linear());
    case PoseRelation::kRotationPart: return (E.linear() - Eigen::Matrix3d::Identity()).norm();
    case PoseRelation::kFullTransformation: return (E.matrix() - Eigen::Matrix4d::Identity()).norm();
  }
  MHSLAM_CHECK(false, "unknown pose relation");
  return 0.0;
}

AteResult ComputeAte(const Trajectory& ref, const Trajectory& est, const AteOptions& options,
                     const std::string& ref_name, const std::string& est_name) {
  AteResult result;
  result.association = Associate(ref, est, options.association, ref_name, est_name);
  const Association& a = result.association;
  result.alignment = ComputeAlignment(ref, est, a, options.alignment, options.n_to_align);
  const Sim3& S = result.alignment;

  const size_t n = a.size();
  result.errors.resize(n);
  if (options.relation == PoseRelation::kTranslationPart) {
    // positions only, as evo does for the translation part
    for (size_t k = 0; k < n; ++k) {
      result.errors[k] = (S * est.positions[a.est_indices[k]] - ref.positions[a.ref_indices[k]]).norm();
    }
  } else {
    for (size_t k = 0; k < n; ++k) {
      const Pose3 E = S.Apply(est.pose(a.est_indices[k])).inverse() * ref.pose(a.ref_indices[k]);
      result.errors[k] = PoseErrorValue(E, options.relation);
    }
  }
  result.stats = ComputeStatistics(result.errors);
  if (options.keep_trajectories) {
    result.ref = ref.Select(a.ref_indices);
    result.est_aligned = ApplyAlignment(S, est.Select(a.est_indices));
  }
  return result;
}

CommonAte ComputeAteOverCommonPoses(const Trajectory& ref, const Trajectory& a, const Trajectory& b,
                                    const AteOptions& options, const std::string& ref_name, const std::string& a_name,
                                    const std::string& b_name) {
  AssociationOptions pairing = options.association;
  pairing.t_offset = 0.0;  // the offset is the estimates' against the reference, not each other's
  const Association ab = Associate(a, b, pairing, a_name, b_name);
  CommonAte c;
  c.common = ab.size();
  c.a = ComputeAte(ref, a.Select(ab.ref_indices), options, ref_name, a_name + " (poses " + b_name + " has too)");
  c.b = ComputeAte(ref, b.Select(ab.est_indices), options, ref_name, b_name + " (poses " + a_name + " has too)");
  return c;
}

std::optional<DeltaUnit> ParseDeltaUnit(const std::string& name) {
  if (name == "f" || name == "frames") return DeltaUnit::kFrames;
  if (name == "m" || name == "meters" || name == "metres") return DeltaUnit::kMeters;
  if (name == "s" || name == "seconds") return DeltaUnit::kSeconds;
  if (name == "d" || name == "degrees") return DeltaUnit::kDegrees;
  if (name == "r" || name == "radians") return DeltaUnit::kRadians;
  return std::nullopt;
}

const char* DeltaUnitName(DeltaUnit unit) {
  switch (unit) {
    case DeltaUnit::kFrames: return "frames";
    case DeltaUnit::kMeters: return "m";
    case DeltaUnit::kSeconds: return "s";
    case DeltaUnit::kDegrees: return "deg";
    case DeltaUnit::kRadians: return "rad";
  }
  return "?";
}

void RpeOptions::Check() const {
  association.Check();
  if (!(delta > 0.0) || !std::isfinite(delta)) throw InputError("--delta must be a positive number");
  if (delta_unit == DeltaUnit::kFrames && delta != std::floor(delta)) {
    throw InputError("--delta must be a whole number of frames for --delta-unit f");
  }
  if (delta_unit == DeltaUnit::kDegrees && delta > 180.0) throw InputError("--delta must be within (0, 180] degrees");
  if (delta_unit == DeltaUnit::kRadians && delta > M_PI) throw InputError("--delta must be within (0, pi] radians");
  if (!(rel_delta_tol >= 0.0)) throw InputError("the relative delta tolerance must be non-negative");
}

namespace {

using IdPairs = std::vector<std::pair<size_t, size_t>>;

IdPairs ConsecutiveFromIds(const std::vector<size_t>& ids) {
  IdPairs pairs;
  for (size_t k = 1; k < ids.size(); ++k) pairs.emplace_back(ids[k - 1], ids[k]);
  return pairs;
}

IdPairs PairsByIndex(size_t n, size_t delta, bool all_pairs) {
  IdPairs pairs;
  if (all_pairs) {
    for (size_t i = 0; i + delta < n; ++i) pairs.emplace_back(i, i + delta);
    return pairs;
  }
  std::vector<size_t> ids;
  for (size_t i = 0; i < n; i += delta) ids.push_back(i);
  return ConsecutiveFromIds(ids);
}

// For each start i, the j > i whose accumulated quantity (path length, time) is
// nearest to acc[i] + delta (first on ties, as argmin), kept within tol.
IdPairs AllPairsByAccumulated(const std::vector<double>& acc, double delta, double tol) {
  IdPairs pairs;
  for (size_t i = 0; i + 1 < acc.size(); ++i) {
    const double target = acc[i] + delta;
    // acc is non-decreasing: the nearest lies next to the first element >= target
    const auto it = std::lower_bound(acc.begin() + i + 1, acc.end(), target);
    size_t best = it == acc.end() ? acc.size() - 1 : static_cast<size_t>(it - acc.begin());
    auto err = [&](size_t j) { return std::abs((acc[j] - acc[i]) - delta); };
    if (best > i + 1) {
      size_t below = best - 1;
      while (below > i + 1 && acc[below - 1] == acc[below]) --below;
      if (err(below) <= err(best)) best = below;
    }
    if (err(best) <= tol) pairs.emplace_back(i, best);
  }
  return pairs;
}

IdPairs PairsByPath(const Trajectory& est, double delta, double tol, bool all_pairs) {
  if (all_pairs) {
    std::vector<double> acc(est.size(), 0.0);
    for (size_t i = 1; i < est.size(); ++i) acc[i] = acc[i - 1] + (est.positions[i] - est.positions[i - 1]).norm();
    return AllPairsByAccumulated(acc, delta, tol);
  }
  // evo: the path restarts from zero at each id; the first id is where it first reaches delta
  std::vector<size_t> ids;
  double path = 0.0;
  for (size_t i = 0; i < est.size(); ++i) {
    if (i > 0) path += (est.positions[i] - est.positions[i - 1]).norm();
    if (path >= delta) {
      ids.push_back(i);
      path = 0.0;
    }
  }
  return ConsecutiveFromIds(ids);
}

IdPairs PairsByTime(const Trajectory& est, double delta, double tol, bool all_pairs) {
  if (all_pairs) return AllPairsByAccumulated(est.stamps, delta, tol);
  IdPairs pairs;
  size_t start = 0;
  for (size_t i = 1; i < est.size(); ++i) {
    if (est.stamps[i] - est.stamps[start] >= delta) {
      pairs.emplace_back(start, i);
      start = i;
    }
  }
  return pairs;
}

IdPairs PairsByAngle(const Trajectory& est, double delta_rad, double tol_rad, bool all_pairs) {
  IdPairs pairs;
  if (all_pairs) {  // direct angle between the two poses, O(n^2) as in evo
    for (size_t i = 0; i + 1 < est.size(); ++i) {
      for (size_t j = i + 1; j < est.size(); ++j) {
        const double angle = est.orientations[i].angularDistance(est.orientations[j]);
        if (std::abs(angle - delta_rad) <= tol_rad) pairs.emplace_back(i, j);
      }
    }
    return pairs;
  }
  double accumulated = 0.0;
  size_t start = 0;
  for (size_t i = 0; i + 1 < est.size(); ++i) {
    accumulated += est.orientations[i].angularDistance(est.orientations[i + 1]);
    if (accumulated >= delta_rad) {
      pairs.emplace_back(start, i + 1);
      accumulated = 0.0;
      start = i + 1;
    }
  }
  return pairs;
}

}  // namespace

std::vector<std::pair<size_t, size_t>> RpePairs(const Trajectory& est, const RpeOptions& options) {
  options.Check();
  const double tol = options.delta * options.rel_delta_tol;
  IdPairs pairs;
  switch (options.delta_unit) {
    case DeltaUnit::kFrames: pairs = PairsByIndex(est.size(), static_cast<size_t>(options.delta), options.all_pairs); break;
    case DeltaUnit::kMeters: pairs = PairsByPath(est, options.delta, tol, options.all_pairs); break;
    case DeltaUnit::kSeconds:
      if (!est.has_stamps()) throw InputError("--delta-unit s needs trajectories with timestamps");
      pairs = PairsByTime(est, options.delta, tol, options.all_pairs);
      break;
    case DeltaUnit::kDegrees: pairs = PairsByAngle(est, options.delta / kRadToDeg, tol / kRadToDeg, options.all_pairs); break;
    case DeltaUnit::kRadians: pairs = PairsByAngle(est, options.delta, tol, options.all_pairs); break;
  }
  if (pairs.empty()) {
    const std::string d = std::to_string(options.delta);
    throw InputError("RPE delta = " + d + " (" + DeltaUnitName(options.delta_unit) +
                     ") produced no pose pairs among " + std::to_string(est.size()) +
                     " poses: try a smaller delta" + (options.all_pairs ? "" : " or --all-pairs"));
  }
  return pairs;
}

RpeResult ComputeRpe(const Trajectory& ref, const Trajectory& est, const RpeOptions& options,
                     const std::string& ref_name, const std::string& est_name) {
  options.Check();
  RpeResult result;
  result.association = Associate(ref, est, options.association, ref_name, est_name);
  result.alignment = ComputeAlignment(ref, est, result.association, options.alignment, options.n_to_align);
  const Trajectory ref_assoc = ref.Select(result.association.ref_indices);
  const Trajectory est_assoc = est.Select(result.association.est_indices);
  const Trajectory est_aligned = ApplyAlignment(result.alignment, est_assoc);
  result.pairs = RpePairs(est_aligned, options);
  result.translation_errors.reserve(result.pairs.size());
  result.rotation_errors_deg.reserve(result.pairs.size());
  for (const auto& [i, j] : result.pairs) {
    const Pose3 Q_rel = ref_assoc.pose(i).inverse() * ref_assoc.pose(j);
    const Pose3 P_rel = est_aligned.pose(i).inverse() * est_aligned.pose(j);
    const Pose3 E = Q_rel.inverse() * P_rel;
    result.translation_errors.push_back(PoseErrorValue(E, PoseRelation::kTranslationPart));
    result.rotation_errors_deg.push_back(PoseErrorValue(E, PoseRelation::kRotationAngleDeg));
  }
  result.translation = ComputeStatistics(result.translation_errors);
  result.rotation_deg = ComputeStatistics(result.rotation_errors_deg);
  return result;
}

ScaleDriftResult ComputeScaleDrift(const Trajectory& ref, const Trajectory& est, double delta_m,
                                   const AssociationOptions& association, const std::string& ref_name,
                                   const std::string& est_name) {
  if (!(delta_m > 0.0)) throw InputError("scale drift: the distance must be > 0 metres, not " + std::to_string(delta_m));
  ScaleDriftResult r;
  r.association = Associate(ref, est, association, ref_name, est_name);
  const size_t n = r.association.size();
  // the reference's path length at each of its poses, over all of them (lost stretches too)
  std::vector<double> along(ref.size(), 0.0);
  for (size_t i = 1; i < ref.size(); ++i) along[i] = along[i - 1] + (ref.positions[i] - ref.positions[i - 1]).norm();
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    const size_t ri = r.association.ref_indices[i];
    j = std::max(j, i + 1);
    while (j < n && along[r.association.ref_indices[j]] - along[ri] < delta_m) ++j;
    if (j >= n) break;
    const size_t rj = r.association.ref_indices[j];
    const double d_ref = (ref.positions[rj] - ref.positions[ri]).norm();
    if (d_ref < 0.5 * delta_m) continue;
    const double d_est =
        (est.positions[r.association.est_indices[j]] - est.positions[r.association.est_indices[i]]).norm();
    r.pairs.emplace_back(i, j);
    r.ratios.push_back(d_est / d_ref);
    r.stamps.push_back(ref.has_stamps() ? ref.stamps[ri] : static_cast<double>(ri));
  }
  if (r.ratios.empty()) {
    throw InputError(est_name + ": no pair of poses " + std::to_string(delta_m) + " m apart along " + ref_name +
                     " to measure the scale over");
  }
  r.stats = ComputeStatistics(r.ratios);
  std::vector<double> sorted = r.ratios;
  std::sort(sorted.begin(), sorted.end());
  const auto percentile = [&](double q) {  // linear between closest ranks, as numpy's default
    const double x = q * static_cast<double>(sorted.size() - 1);
    const size_t lo = static_cast<size_t>(x);
    const size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (x - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
  };
  r.p5 = percentile(0.05);
  r.p95 = percentile(0.95);
  // a ratio of 0 (the estimate stood still) is the worst there is
  const auto badness = [](double x) { return x > 0.0 ? std::abs(std::log(x)) : std::numeric_limits<double>::infinity(); };
  for (size_t k = 1; k < r.ratios.size(); ++k) {
    if (badness(r.ratios[k]) > badness(r.ratios[r.worst])) r.worst = k;
  }
  return r;
}

}  // namespace mhslam::eval
