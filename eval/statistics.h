// Summary statistics of an error series, defined as evo (and numpy) define them:
// rmse = sqrt(mean(e^2)), std is the population standard deviation (ddof = 0),
// the median of an even count is the mean of the two middle values, sse = sum(e^2).
#pragma once

#include <cstddef>
#include <vector>

namespace mhslam::eval {

struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;
};

// Requires a non-empty series.
ErrorStatistics ComputeStatistics(const std::vector<double>& errors);

}  // namespace mhslam::eval
