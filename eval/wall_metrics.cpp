#include "eval/wall_metrics.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam::eval {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(std::abs(a.dot(b)), 0.0, 1.0)) * kRadToDeg;
}

double PlaneDistance(const WallPlane& plane, const Eigen::Vector3d& p) { return std::abs(plane.normal.dot(p) + plane.d); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

WallError Compare(const WallPlane& ref, const WallPlane& est) {
  WallError w;
  w.reference_id = ref.id;
  w.estimate_id = est.id;
  w.angle_deg = AngleDeg(ref.normal, est.normal);
  w.offset_m = PlaneDistance(est, ref.centre);
  double sse = 0.0;
  for (const Eigen::Vector3d& p : ref.samples) sse += std::pow(PlaneDistance(est, p), 2);
  w.rms_m = ref.samples.empty() ? w.offset_m : std::sqrt(sse / ref.samples.size());
  return w;
}

// Precision and the error statistics of the matched walls.
void Finish(WallMetrics* m) {
  if (m->estimated_walls > 0) m->precision = static_cast<double>(m->matched.size()) / m->estimated_walls;
  if (m->matched.empty()) return;
  std::vector<double> a, off, rms;
  for (const WallError& w : m->matched) {
    a.push_back(w.angle_deg);
    off.push_back(w.offset_m);
    rms.push_back(w.rms_m);
  }
  m->median_angle_deg = Median(a);
  m->max_angle_deg = *std::max_element(a.begin(), a.end());
  m->median_offset_m = Median(off);
  m->max_offset_m = *std::max_element(off.begin(), off.end());
  m->median_rms_m = Median(rms);
  m->max_rms_m = *std::max_element(rms.begin(), rms.end());
}

}  // namespace

void WallMatchOptions::Check() const {
  if (!(max_angle_deg > 0.0 && max_angle_deg <= 90.0) || !(max_offset_m > 0.0)) {
    throw InputError("wall matching: max_angle_deg must be in (0, 90], max_offset_m > 0");
  }
}

WallMetrics MatchWalls(const std::vector<WallPlane>& reference, const std::vector<WallPlane>& estimate,
                       const WallMatchOptions& o) {
  o.Check();
  struct Candidate {
    double cost;
    size_t r, e;
  };
  std::vector<Candidate> candidates;
  for (size_t r = 0; r < reference.size(); ++r) {
    for (size_t e = 0; e < estimate.size(); ++e) {
      const double angle = AngleDeg(reference[r].normal, estimate[e].normal);
      const double offset = PlaneDistance(estimate[e], reference[r].centre);
      if (angle <= o.max_angle_deg && offset <= o.max_offset_m) {
        candidates.push_back({angle / o.max_angle_deg + offset / o.max_offset_m, r, e});
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.cost != b.cost ? a.cost < b.cost : (a.r != b.r ? a.r < b.r : a.e < b.e);
  });
  std::vector<char> used_r(reference.size(), 0), used_e(estimate.size(), 0);
  WallMetrics m;
  m.reference_walls = reference.size();
  m.estimated_walls = estimate.size();
  for (const Candidate& c : candidates) {
    if (used_r[c.r] || used_e[c.e]) continue;
    used_r[c.r] = used_e[c.e] = 1;
    m.matched.push_back(Compare(reference[c.r], estimate[c.e]));
  }
  if (m.reference_walls > 0) m.recall = static_cast<double>(m.matched.size()) / m.reference_walls;
  Finish(&m);
  return m;
}

WallMetrics AssociateWallsByMarkers(const std::vector<WallPlane>& truth_in, const std::vector<WallPlane>& estimate,
                                    const std::vector<int>& mapped) {
  std::vector<const WallPlane*> truth;
  for (const WallPlane& t : truth_in) {
    if (!t.markers.empty()) truth.push_back(&t);
  }
  auto wall_of = [&](int marker) -> int {
    for (size_t t = 0; t < truth.size(); ++t) {
      if (std::find(truth[t]->markers.begin(), truth[t]->markers.end(), marker) != truth[t]->markers.end()) {
        return static_cast<int>(t);
      }
    }
    return -1;
  };
  WallMetrics m;
  m.by_markers = true;
  m.reference_walls = truth.size();
  m.estimated_walls = estimate.size();
  std::vector<char> reached(truth.size(), 0);
  for (int id : mapped) {
    const int t = wall_of(id);
    if (t >= 0) reached[static_cast<size_t>(t)] = 1;
  }
  m.reached_walls = static_cast<size_t>(std::count(reached.begin(), reached.end(), 1));
  // each estimated wall's true wall (-1: none or several) and how many of its markers it holds
  std::vector<int> home(estimate.size(), -1);
  std::vector<size_t> held(estimate.size(), 0);
  for (size_t e = 0; e < estimate.size(); ++e) {
    std::vector<size_t> count(truth.size(), 0);
    for (int id : estimate[e].markers) {
      const int t = wall_of(id);
      if (t >= 0) ++count[static_cast<size_t>(t)];
    }
    const size_t walls_held = static_cast<size_t>(std::count_if(count.begin(), count.end(), [](size_t c) { return c > 0; }));
    if (walls_held == 0) {
      ++m.unlabelled_walls;
    } else if (walls_held > 1) {
      ++m.mixed_walls;
    } else {
      const auto top = std::max_element(count.begin(), count.end());
      home[e] = static_cast<int>(top - count.begin());
      held[e] = *top;
    }
  }
  for (size_t t = 0; t < truth.size(); ++t) {
    int best = -1;
    size_t on_it = 0;
    for (size_t e = 0; e < estimate.size(); ++e) {
      if (home[e] != static_cast<int>(t)) continue;
      ++on_it;
      if (best < 0 || held[e] > held[static_cast<size_t>(best)]) best = static_cast<int>(e);
    }
    if (best < 0) continue;
    m.split_walls += on_it - 1;
    m.matched.push_back(Compare(*truth[t], estimate[static_cast<size_t>(best)]));
  }
  if (m.reached_walls > 0) m.recall = static_cast<double>(m.matched.size()) / m.reached_walls;
  if (m.reference_walls > 0) m.recall_labelled = static_cast<double>(m.matched.size()) / m.reference_walls;
  Finish(&m);
  return m;
}

}  // namespace mhslam::eval
