#include "dfslam/eval/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dfslam::eval {

ErrorStatistics ComputeErrorStatistics(const std::vector<double>& errors) {
  ErrorStatistics stats;
  stats.count = static_cast<int>(errors.size());
  if (errors.empty()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    stats.rmse = stats.mean = stats.median = stats.std = stats.min = stats.max = nan;
    return stats;
  }
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(sorted.size());
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double e : sorted) {
    sum += e;
    sum_sq += e * e;
  }
  stats.mean = sum / n;
  stats.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;
  for (double e : sorted) var += (e - stats.mean) * (e - stats.mean);
  stats.std = std::sqrt(var / n);
  const size_t mid = sorted.size() / 2;
  stats.median = sorted.size() % 2 == 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  stats.min = sorted.front();
  stats.max = sorted.back();
  return stats;
}

}  // namespace dfslam::eval
