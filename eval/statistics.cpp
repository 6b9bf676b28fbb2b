#include "eval/statistics.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam::eval {

ErrorStatistics ComputeStatistics(const std::vector<double>& errors) {
  MHSLAM_CHECK(!errors.empty(), "statistics of an empty error series");
  ErrorStatistics s;
  s.count = errors.size();
  const double n = static_cast<double>(errors.size());
  double sum = 0.0, sse = 0.0;
  s.min = errors.front();
  s.max = errors.front();
  for (double e : errors) {
    sum += e;
    sse += e * e;
    s.min = std::min(s.min, e);
    s.max = std::max(s.max, e);
  }
  s.mean = sum / n;
  s.sse = sse;
  s.rmse = std::sqrt(sse / n);
  double var = 0.0;  // two-pass for accuracy
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);

  std::vector<double> sorted = errors;
  const size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + mid, sorted.end());
  s.median = sorted[mid];
  if (sorted.size() % 2 == 0) {
    const double below = *std::max_element(sorted.begin(), sorted.begin() + mid);
    s.median = 0.5 * (below + s.median);
  }
  return s;
}

}  // namespace mhslam::eval
