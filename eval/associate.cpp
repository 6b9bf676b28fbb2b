#include "eval/associate.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::eval {
namespace {

// Finds, for ascending queries, the index j of ascending `stamps` with the smallest
// |(stamps[j] + offset) - query|, the lowest such index on ties (numpy's argmin), with
// the same floating-point operations as evo. The candidate only moves forward, so a
// sequence of queries costs one linear merge.
class NearestStamp {
 public:
  NearestStamp(const std::vector<double>& stamps, double offset) : stamps_(stamps), offset_(offset) {}

  // Queries must not decrease between calls.
  size_t Find(double query) {
    const size_t n = stamps_.size();
    while (lo_ < n && Shifted(lo_) < query) ++lo_;  // first j with shifted(j) >= query
    size_t best = lo_ < n ? lo_ : n - 1;
    if (lo_ > 0) {
      size_t below = lo_ - 1;
      // equal shifted values (possible after adding the offset): argmin takes the first
      while (below > 0 && Shifted(below - 1) == Shifted(below)) --below;
      if (lo_ == n || std::abs(Shifted(below) - query) <= std::abs(Shifted(best) - query)) best = below;
    }
    return best;
  }
  double Shifted(size_t j) const { return stamps_[j] + offset_; }

 private:
  const std::vector<double>& stamps_;
  double offset_;
  size_t lo_ = 0;
};

// evo's associate_trajectories: (1) each stamp of the shorter trajectory is matched
// to its nearest stamp of the longer within max_diff; (2) each matched stamp of the
// longer is matched back to its nearest stamp of the shorter. Both passes run in one
// loop, since pass 2 visits the matches of pass 1 in the same ascending order.
Association AssociateNearest(const Trajectory& ref, const Trajectory& est, double max_diff,
                             double offset) {
  // As evo: traj_1 = reference, traj_2 = estimate (offset applies to traj_2).
  const bool est_longer = est.size() > ref.size();
  const std::vector<double>& short_stamps = est_longer ? ref.stamps : est.stamps;
  const std::vector<double>& long_stamps = est_longer ? est.stamps : ref.stamps;
  const double offset_long = est_longer ? offset : -offset;
  NearestStamp in_long(long_stamps, offset_long);
  NearestStamp in_short(short_stamps, -offset_long);

  Association out;
  out.ref_indices.reserve(short_stamps.size());
  out.est_indices.reserve(short_stamps.size());
  for (const double query : short_stamps) {
    const size_t long_index = in_long.Find(query);
    if (!(std::abs(in_long.Shifted(long_index) - query) <= max_diff)) continue;
    const double back_query = long_stamps[long_index];
    const size_t short_index = in_short.Find(back_query);
    if (!(std::abs(in_short.Shifted(short_index) - back_query) <= max_diff)) continue;
    out.ref_indices.push_back(est_longer ? short_index : long_index);
    out.est_indices.push_back(est_longer ? long_index : short_index);
  }
  return out;
}

Association AssociateOneToOne(const Trajectory& ref, const Trajectory& est, double max_diff,
                              double offset) {
  // Candidates |a - (b + offset)| < max_diff, found with a sliding window over the
  // (sorted) estimate instead of the TUM script's all-pairs product.
  struct Candidate {
    double diff;
    size_t a, b;
  };
  std::vector<Candidate> candidates;
  candidates.reserve(std::min(ref.size(), est.size()) * 2);
  size_t start = 0;
  for (size_t a = 0; a < ref.size(); ++a) {
    const double ta = ref.stamps[a];
    while (start < est.size() && !(ta - (est.stamps[start] + offset) < max_diff)) ++start;
    for (size_t b = start; b < est.size(); ++b) {
      const double diff = std::abs(ta - (est.stamps[b] + offset));
      if (diff < max_diff) {
        candidates.push_back({diff, a, b});
      } else if (est.stamps[b] + offset > ta) {
        break;
      }
    }
  }
  // Python sorts the tuples (diff, a, b); stamps are strictly increasing, so index order
  // is stamp order.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return std::tie(x.diff, x.a, x.b) < std::tie(y.diff, y.a, y.b);
  });
  std::vector<char> used_a(ref.size(), 0), used_b(est.size(), 0);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Candidate& c : candidates) {
    if (used_a[c.a] || used_b[c.b]) continue;
    used_a[c.a] = used_b[c.b] = 1;
    matches.emplace_back(c.a, c.b);
  }
  std::sort(matches.begin(), matches.end());
  Association out;
  for (const auto& m : matches) {
    out.ref_indices.push_back(m.first);
    out.est_indices.push_back(m.second);
  }
  return out;
}

std::string Range(const std::vector<double>& stamps) {
  std::string s = "[";
  AppendDouble(&s, stamps.front());
  s += ", ";
  AppendDouble(&s, stamps.back());
  return s + "] s";
}

}  // namespace

double AssociationOptions::MaxDiff() const {
  if (t_max_diff) return *t_max_diff;
  return method == AssociationMethod::kNearest ? 0.01 : 0.02;
}

void AssociationOptions::Check() const {
  const double d = MaxDiff();
  if (!(d >= 0.0) || !std::isfinite(d)) {
    throw InputError("--t-max-diff must be a non-negative number of seconds");
  }
  if (!std::isfinite(t_offset)) throw InputError("--t-offset must be a finite number of seconds");
}

Association AssociateByTime(const Trajectory& ref, const Trajectory& est,
                            const AssociationOptions& options, const std::string& ref_name,
                            const std::string& est_name) {
  options.Check();
  MHSLAM_CHECK(ref.has_stamps() && est.has_stamps(), "time association needs stamps");
  MHSLAM_CHECK(!ref.empty() && !est.empty(), "time association of an empty trajectory");
  const double max_diff = options.MaxDiff();
  Association out = options.method == AssociationMethod::kNearest
                        ? AssociateNearest(ref, est, max_diff, options.t_offset)
                        : AssociateOneToOne(ref, est, max_diff, options.t_offset);
  if (out.size() == 0) {
    std::string offset;
    AppendDouble(&offset, options.t_offset);
    std::string diff;
    AppendDouble(&diff, max_diff);
    const double ratio = std::abs(ref.stamps.front()) / std::max(1e-300, std::abs(est.stamps.front()));
    std::string hint =
        "check that both use the same clock and unit (seconds), or shift the estimate with "
        "--t-offset";
    if (ratio > 1e6 || ratio < 1e-6) {
      hint = "the stamps differ by a factor near " + std::to_string(ratio) +
             ": one file may be in nanoseconds and the other in seconds (EuRoC CSV stamps are "
             "ns, TUM stamps are s); " + hint;
    }
    throw InputError("no matching timestamps between " + ref_name + " " + Range(ref.stamps) +
                     " and " + est_name + " " + Range(est.stamps) + " with t_max_diff " + diff +
                     " s and t_offset " + offset + " s: " + hint);
  }
  return out;
}

Association AssociateByIndex(const Trajectory& ref, const Trajectory& est, const std::string& ref_name,
                             const std::string& est_name) {
  if (ref.size() != est.size()) {
    throw InputError("trajectories without timestamps are paired by index and must have equally many "
                     "poses: " + ref_name + " has " + std::to_string(ref.size()) + ", " + est_name +
                     " has " + std::to_string(est.size()));
  }
  Association out;
  out.ref_indices.resize(ref.size());
  for (size_t i = 0; i < ref.size(); ++i) out.ref_indices[i] = i;
  out.est_indices = out.ref_indices;
  return out;
}

Association Associate(const Trajectory& ref, const Trajectory& est, const AssociationOptions& options,
                      const std::string& ref_name, const std::string& est_name) {
  if (ref.has_stamps() && est.has_stamps()) return AssociateByTime(ref, est, options, ref_name, est_name);
  return AssociateByIndex(ref, est, ref_name, est_name);
}

}  // namespace mhslam::eval
