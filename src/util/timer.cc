#include "dfslam/util/timer.h"

#include <algorithm>
#include <numeric>

namespace dfslam {

SampleStats Summarize(std::vector<double> values) {
  SampleStats stats;
  stats.count = values.size();
  if (values.empty()) return stats;
  std::sort(values.begin(), values.end());
  stats.min = values.front();
  stats.max = values.back();
  stats.mean = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  const size_t mid = values.size() / 2;
  stats.median = values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
  const size_t rank = (9 * values.size() + 9) / 10;  // ceil(0.9 n), 1-based
  stats.p90 = values[rank - 1];
  return stats;
}

}  // namespace dfslam
