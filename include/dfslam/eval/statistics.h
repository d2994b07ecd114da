// Summary statistics of a list of non-negative errors (ATE position errors, RPE errors).
#ifndef DFSLAM_EVAL_STATISTICS_H_
#define DFSLAM_EVAL_STATISTICS_H_

#include <vector>

namespace dfslam::eval {

struct ErrorStatistics {
  int count = 0;
  // All NaN when count == 0.
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;  // population standard deviation (divides by count), as TUM's tools
  double min = 0.0;
  double max = 0.0;
};

// Statistics of `errors` (any order; the median of an even count is the mean of the middle two).
ErrorStatistics ComputeErrorStatistics(const std::vector<double>& errors);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_STATISTICS_H_
