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
      const bool facing = !o.oriented || reference[r].normal.dot(estimate[e].normal) > 0.0;
      if (facing && angle <= o.max_angle_deg && offset <= o.max_offset_m) {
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
    const WallPlane& ref = reference[c.r];
    const WallPlane& est = estimate[c.e];
    WallError w;
    w.reference_id = ref.id;
    w.estimate_id = est.id;
    w.angle_deg = AngleDeg(ref.normal, est.normal);
    w.offset_m = PlaneDistance(est, ref.centre);
    double sse = 0.0;
    for (const Eigen::Vector3d& p : ref.samples) sse += std::pow(PlaneDistance(est, p), 2);
    w.rms_m = ref.samples.empty() ? w.offset_m : std::sqrt(sse / ref.samples.size());
    m.matched.push_back(w);
  }
  if (m.estimated_walls > 0) m.precision = static_cast<double>(m.matched.size()) / m.estimated_walls;
  if (m.reference_walls > 0) m.recall = static_cast<double>(m.matched.size()) / m.reference_walls;
  if (!m.matched.empty()) {
    std::vector<double> a, off, rms;
    for (const WallError& w : m.matched) {
      a.push_back(w.angle_deg);
      off.push_back(w.offset_m);
      rms.push_back(w.rms_m);
    }
    m.median_angle_deg = Median(a);
    m.max_angle_deg = *std::max_element(a.begin(), a.end());
    m.median_offset_m = Median(off);
    m.max_offset_m = *std::max_element(off.begin(), off.end());
    m.median_rms_m = Median(rms);
    m.max_rms_m = *std::max_element(rms.begin(), rms.end());
  }
  return m;
}

}  // namespace mhslam::eval
