#include "vocabulary/kmeans.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>

#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "vocabulary/descriptor_traits.h"
#include "vocabulary/parallel.h"

namespace dfslam::vocabulary_internal {
namespace {

// Below this many points per thread, splitting the loops costs more than it saves.
constexpr size_t kMinPointsPerThread = 2048;

template <class Traits>
class NodeClusterer {
 public:
  using Element = typename Traits::Element;
  using Distance = typename Traits::Distance;
  static constexpr int kLength = Traits::kLength;

  NodeClusterer(const Element* const* rows, const uint32_t* indices, size_t n,
                const KMeansOptions& options)
      : rows_(rows),
        indices_(indices),
        n_(n),
        options_(options),
        nearest_(Traits::SelectNearest()) {}

  ClusterResult<Traits> Run() {
    ClusterResult<Traits> result;
    assignment_.assign(n_, 0);
    distance_.assign(n_, Distance{});
    if (n_ <= static_cast<size_t>(options_.k)) {
      SeedWithDistinctPoints();
      Assign();
      result.iterations = 1;
      result.converged = true;
    } else {
      SeedPlusPlus();
      for (int iteration = 0;; ++iteration) {
        const bool changed = Assign() || iteration == 0;
        const int reseeded = ReseedEmptyClusters();
        result.reseeded += reseeded;
        result.iterations = iteration + 1;
        if (!changed && reseeded == 0) {
          result.converged = true;
          break;
        }
        // Stop right after an assignment so that the children partition the points exactly
        // as descending the finished tree would.
        if (iteration + 1 >= options_.max_iterations) break;
        UpdateCentres();
      }
    }
    DropEmptyClusters();
    result.num_clusters = NumClusters();
    result.centres = std::move(centres_);
    result.assignment = std::move(assignment_);
    return result;
  }

 private:
  const Element* Point(size_t i) const { return rows_[indices_[i]]; }
  int NumClusters() const { return static_cast<int>(centres_.size() / kLength); }
  Element* Centre(int c) { return centres_.data() + static_cast<size_t>(c) * kLength; }
  void AddCentre(const Element* p) { centres_.insert(centres_.end(), p, p + kLength); }

  void SeedWithDistinctPoints() {
    for (size_t i = 0; i < n_; ++i) {
      bool seen = false;
      for (int c = 0; c < NumClusters() && !seen; ++c) {
        seen = std::memcmp(Centre(c), Point(i), Traits::kBytes) == 0;
      }
      if (!seen) AddCentre(Point(i));
    }
  }

  // Greedy k-means++ (Arthur & Vassilvitskii, with the several-trials refinement that
  // scikit-learn uses): each further centre is the best, by resulting potential, of a few
  // candidates drawn with probability proportional to the seeding weight of their distance to
  // the nearest centre so far. Stops early when every point sits on a centre.
  void SeedPlusPlus() {
    Random random(options_.seed);
    const int trials = 2 + static_cast<int>(std::log(static_cast<double>(options_.k)));
    AddCentre(Point(static_cast<size_t>(random.UniformInt(0, static_cast<int>(n_) - 1))));
    std::vector<double> weight(n_, 0.0);
    SeedWeightsWith(Centre(0), nullptr, &weight);
    std::vector<std::vector<double>> trial_weights(trials, std::vector<double>(n_));
    for (int c = 1; c < options_.k; ++c) {
      const double total = SerialSum(weight);
      if (!(total > 0.0)) break;
      size_t best_candidate = n_;
      int best_trial = 0;
      double best_potential = 0.0;
      for (int t = 0; t < trials; ++t) {
        const size_t candidate = Draw(weight, random.Uniform(0.0, total));
        SeedWeightsWith(Point(candidate), &weight, &trial_weights[t]);
        const double potential = SerialSum(trial_weights[t]);
        if (best_candidate == n_ || potential < best_potential) {
          best_candidate = candidate;
          best_trial = t;
          best_potential = potential;
        }
      }
      AddCentre(Point(best_candidate));
      weight.swap(trial_weights[best_trial]);
    }
  }

  // Summed in index order on one thread: the same value for any thread count.
  static double SerialSum(const std::vector<double>& values) {
    double total = 0.0;
    for (double v : values) total += v;
    return total;
  }

  // The point where the running sum of weights first exceeds `target`.
  size_t Draw(const std::vector<double>& weight, double target) const {
    double cumulative = 0.0;
    size_t last_positive = 0;
    for (size_t i = 0; i < n_; ++i) {
      if (weight[i] <= 0.0) continue;
      last_positive = i;
      cumulative += weight[i];
      if (cumulative > target) return i;
    }
    return last_positive;  // rounding at the very end of the range
  }

  // out[i] = min(previous[i], weight of the distance from point i to `centre`); previous may be
  // null (the first centre).
  void SeedWeightsWith(const Element* centre, const std::vector<double>* previous,
                       std::vector<double>* out) const {
    ParallelForBlocks(n_, options_.num_threads, kMinPointsPerThread, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        Distance d;
        nearest_(Point(i), centre, 1, &d);
        const double w = Traits::SeedWeight(d);
        (*out)[i] = (previous == nullptr || w < (*previous)[i]) ? w : (*previous)[i];
      }
    });
  }

  // Nearest centre of every point; true if any assignment changed.
  bool Assign() {
    const int m = NumClusters();
    std::atomic<bool> changed{false};
    ParallelForBlocks(n_, options_.num_threads, kMinPointsPerThread, [&](size_t b, size_t e) {
      bool local = false;
      for (size_t i = b; i < e; ++i) {
        Distance d;
        const uint32_t c = static_cast<uint32_t>(nearest_(Point(i), centres_.data(), m, &d));
        local |= (c != assignment_[i]);
        assignment_[i] = c;
        distance_[i] = d;
      }
      if (local) changed.store(true, std::memory_order_relaxed);
    });
    return changed.load();
  }

  std::vector<size_t> ClusterSizes() const {
    std::vector<size_t> sizes(NumClusters(), 0);
    for (uint32_t c : assignment_) ++sizes[c];
    return sizes;
  }

  // Moves the point farthest from its centre (in a cluster of two or more; ties: lowest index)
  // into each empty cluster. Returns how many clusters were re-seeded.
  int ReseedEmptyClusters() {
    std::vector<size_t> sizes = ClusterSizes();
    int reseeded = 0;
    for (int c = 0; c < NumClusters(); ++c) {
      if (sizes[c] != 0) continue;
      size_t farthest = n_;
      for (size_t i = 0; i < n_; ++i) {
        if (sizes[assignment_[i]] < 2 || !(distance_[i] > Distance{})) continue;
        if (farthest == n_ || distance_[i] > distance_[farthest]) farthest = i;
      }
      if (farthest == n_) break;  // every point sits on a centre: nothing left to split
      --sizes[assignment_[farthest]];
      assignment_[farthest] = static_cast<uint32_t>(c);
      distance_[farthest] = Distance{};
      sizes[c] = 1;
      std::memcpy(Centre(c), Point(farthest), Traits::kBytes);
      ++reseeded;
    }
    return reseeded;
  }

  void DropEmptyClusters() {
    const std::vector<size_t> sizes = ClusterSizes();
    std::vector<uint32_t> remap(sizes.size(), 0);
    std::vector<Element> kept;
    uint32_t next = 0;
    for (size_t c = 0; c < sizes.size(); ++c) {
      if (sizes[c] == 0) continue;
      remap[c] = next++;
      kept.insert(kept.end(), Centre(static_cast<int>(c)), Centre(static_cast<int>(c)) + kLength);
    }
    if (next == sizes.size()) return;
    for (uint32_t& a : assignment_) a = remap[a];
    centres_ = std::move(kept);
  }

  void UpdateCentres() {
    const int m = NumClusters();
    std::vector<std::vector<uint32_t>> members(m);
    for (size_t i = 0; i < n_; ++i) members[assignment_[i]].push_back(static_cast<uint32_t>(i));
    // Parallel over clusters; each centre is computed from its members in index order.
    const int threads = n_ >= kMinPointsPerThread ? options_.num_threads : 1;
    ParallelForDynamic(static_cast<size_t>(m), threads, [&](size_t c) {
      if (!members[c].empty()) ComputeCentre(members[c], Centre(static_cast<int>(c)));
    });
  }

  void ComputeCentre(const std::vector<uint32_t>& members, Element* centre) const;

  const Element* const* rows_;
  const uint32_t* indices_;
  size_t n_;
  KMeansOptions options_;
  typename Traits::NearestFn nearest_;
  std::vector<Element> centres_;      // NumClusters() * kLength
  std::vector<uint32_t> assignment_;  // per point
  std::vector<Distance> distance_;    // per point, to its assigned centre
};

// kSpreadBits[b] holds bit i of b in byte i: adding it to a word of eight byte-wide counters
// counts the bits of one descriptor byte at once.
constexpr std::array<uint64_t, 256> MakeSpreadBits() {
  std::array<uint64_t, 256> table{};
  for (unsigned b = 0; b < 256; ++b) {
    for (unsigned i = 0; i < 8; ++i) table[b] |= static_cast<uint64_t>((b >> i) & 1u) << (8 * i);
  }
  return table;
}
constexpr std::array<uint64_t, 256> kSpreadBits = MakeSpreadBits();

// Bitwise majority (k-medians under Hamming): a bit is set when more than half the members
// have it set (ties: 0). Counts in byte-wide lanes, flushed before they can overflow.
template <>
void NodeClusterer<BinaryDescriptor256>::ComputeCentre(const std::vector<uint32_t>& members,
                                                       uint8_t* centre) const {
  uint64_t counts[256] = {};
  uint64_t lanes[32] = {};
  int in_lanes = 0;
  auto flush = [&]() {
    for (int byte = 0; byte < 32; ++byte) {
      for (int bit = 0; bit < 8; ++bit) counts[byte * 8 + bit] += (lanes[byte] >> (8 * bit)) & 0xFF;
      lanes[byte] = 0;
    }
    in_lanes = 0;
  };
  for (uint32_t i : members) {
    const uint8_t* p = Point(i);
    for (int byte = 0; byte < 32; ++byte) lanes[byte] += kSpreadBits[p[byte]];
    if (++in_lanes == 255) flush();
  }
  flush();
  const size_t size = members.size();
  for (int byte = 0; byte < 32; ++byte) {
    unsigned v = 0;
    for (int bit = 0; bit < 8; ++bit) {
      if (2u * counts[byte * 8 + bit] > size) v |= 1u << bit;
    }
    centre[byte] = static_cast<uint8_t>(v);
  }
}

// Mean in double, re-normalised to unit length; a zero mean (opposite members) falls back to
// the first member.
template <>
void NodeClusterer<FloatDescriptor128>::ComputeCentre(const std::vector<uint32_t>& members,
                                                      float* centre) const {
  double sum[128] = {};
  for (uint32_t i : members) {
    const float* p = Point(i);
    for (int j = 0; j < 128; ++j) sum[j] += p[j];
  }
  double norm2 = 0.0;
  for (double s : sum) norm2 += s * s;
  if (!(norm2 > 1e-24)) {
    std::memcpy(centre, Point(members.front()), FloatDescriptor128::kBytes);
    return;
  }
  const double inv = 1.0 / std::sqrt(norm2);
  for (int j = 0; j < 128; ++j) centre[j] = static_cast<float>(sum[j] * inv);
}

}  // namespace

uint64_t DeriveSeed(uint64_t seed, uint64_t salt) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (salt + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

template <class Traits>
ClusterResult<Traits> ClusterPoints(const typename Traits::Element* const* rows,
                                    const uint32_t* indices, size_t n,
                                    const KMeansOptions& options) {
  CHECK_GE(n, 1u);
  CHECK_GE(options.k, 1);
  CHECK_GE(options.max_iterations, 1);
  return NodeClusterer<Traits>(rows, indices, n, options).Run();
}

template ClusterResult<BinaryDescriptor256> ClusterPoints<BinaryDescriptor256>(
    const uint8_t* const*, const uint32_t*, size_t, const KMeansOptions&);
template ClusterResult<FloatDescriptor128> ClusterPoints<FloatDescriptor128>(const float* const*,
                                                                             const uint32_t*,
                                                                             size_t,
                                                                             const KMeansOptions&);

}  // namespace dfslam::vocabulary_internal
