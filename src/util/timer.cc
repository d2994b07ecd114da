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
  return stats;
}

}  // namespace dfslam
