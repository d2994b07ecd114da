// Wall-clock timing and small order statistics for benchmarks and per-frame statistics.
#ifndef DFSLAM_UTIL_TIMER_H_
#define DFSLAM_UTIL_TIMER_H_

#include <chrono>
#include <vector>

namespace dfslam {

// Monotonic stopwatch; starts on construction.
class Timer {
 public:
  Timer() : start_(Clock::now()) {}
  void Restart() { start_ = Clock::now(); }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }
  double ElapsedMs() const { return 1e3 * ElapsedSeconds(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Summary of a sample: count, mean, median, 90th percentile, min, max (all 0 for an empty sample).
struct SampleStats {
  size_t count = 0;
  double mean = 0.0;
  double median = 0.0;
  double p90 = 0.0;  // nearest rank: the smallest value with at least 90% of the sample <= it
  double min = 0.0;
  double max = 0.0;
};

SampleStats Summarize(std::vector<double> values);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_TIMER_H_
