#include <cmath>
#include <set>
#include <tuple>

#include "dfslam/feature/orb.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

// Standard normal deviates by Box-Muller over the raw 64-bit engine output, so the sequence is
// the same with every standard library (std::normal_distribution is implementation-defined).
class PortableGaussian {
 public:
  explicit PortableGaussian(uint64_t seed) : random_(seed) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = Unit(true);
    const double u2 = Unit(false);
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double phi = 2.0 * M_PI * u2;
    spare_ = r * std::sin(phi);
    has_spare_ = true;
    return r * std::cos(phi);
  }

 private:
  // Uniform in (0, 1] if `open_at_zero`, else [0, 1), with 53 random bits.
  double Unit(bool open_at_zero) {
    const double u = static_cast<double>(random_.engine()() >> 11) * 0x1.0p-53;
    return open_at_zero ? 1.0 - u : u;
  }

  Random random_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace

std::vector<BriefPair> GenerateBriefPattern(uint64_t seed, int num_pairs, int radius) {
  CHECK_GT(num_pairs, 0);
  CHECK(radius >= 1 && radius <= 127);
  const double sigma = (2.0 * radius + 1.0) / 5.0;  // sigma^2 = S^2 / 25
  PortableGaussian gaussian(seed);
  auto draw_point = [&](int* x, int* y) {
    do {
      *x = static_cast<int>(std::lround(sigma * gaussian.Next()));
      *y = static_cast<int>(std::lround(sigma * gaussian.Next()));
    } while (*x * *x + *y * *y > radius * radius);
  };
  std::vector<BriefPair> pattern;
  std::set<std::tuple<int, int, int, int>> seen;
  while (static_cast<int>(pattern.size()) < num_pairs) {
    int x1, y1, x2, y2;
    draw_point(&x1, &y1);
    draw_point(&x2, &y2);
    if (x1 == x2 && y1 == y2) continue;
    if (seen.count({x1, y1, x2, y2}) || seen.count({x2, y2, x1, y1})) continue;
    seen.insert({x1, y1, x2, y2});
    pattern.push_back({static_cast<int8_t>(x1), static_cast<int8_t>(y1), static_cast<int8_t>(x2),
                       static_cast<int8_t>(y2)});
  }
  return pattern;
}

}  // namespace dfslam
