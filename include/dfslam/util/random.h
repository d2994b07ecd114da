// Seeded random numbers. There is no global generator: every component that needs
// randomness owns a Random seeded from its options, so runs are reproducible.
#ifndef DFSLAM_UTIL_RANDOM_H_
#define DFSLAM_UTIL_RANDOM_H_

#include <cstdint>
#include <random>

namespace dfslam {

class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}

  // Uniform in [lo, hi).
  double Uniform(double lo = 0.0, double hi = 1.0) {
    return std::uniform_real_distribution<double>(lo, hi)(engine_);
  }
  // Uniform integer in [lo, hi] (inclusive).
  int UniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(engine_); }
  double Gaussian(double mean = 0.0, double stddev = 1.0) {
    return std::normal_distribution<double>(mean, stddev)(engine_);
  }
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace dfslam

#endif  // DFSLAM_UTIL_RANDOM_H_
