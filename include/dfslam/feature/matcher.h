// Brute-force matching of two descriptor sets (query x train), exact, with the filters that
// SLAM initialisation and relocalisation use: Lowe's ratio test, a distance cap and the
// mutual (cross) check.
//
//   MatcherOptions options;  options.ratio = 0.8f;  options.mutual = true;
//   std::vector<cv::DMatch> matches = MatchDescriptors(query, train, options);
//
// Distances are Hamming bits (ORB, as float) or Euclidean L2 (TFeat). The descriptor type is
// dispatched once per call. The kernels (runtime CPU dispatch, see SupportedSimdLevel):
//   binary: XOR + popcount on 32-bit words of 16 (AVX-512 VPOPCNTDQ) or 8 (AVX2, nibble
//           lookup with VPSHUFB) train descriptors at once, or scalar 64-bit popcount;
//   float:  squared L2 as |q|^2 + |t|^2 - 2 q.t, the dot products computed as a register-blocked
//           GEMM (8 queries x 32 or 16 train vectors, FMA) — exact up to float rounding.
// The two nearest neighbours of each query and the nearest query of each train descriptor are
// tracked in the same pass. Ties go to the lower index, so results do not depend on the
// kernel or the number of threads. All functions are thread-safe (no shared state).
#ifndef DFSLAM_FEATURE_MATCHER_H_
#define DFSLAM_FEATURE_MATCHER_H_

#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/descriptors.h"

namespace dfslam {

enum class SimdLevel {
  kAuto,    // the best the CPU supports
  kScalar,  // portable C++ (POPCNT when available)
  kAvx2,    // AVX2 + FMA
  kAvx512,  // AVX-512 F/BW/VL + VPOPCNTDQ
};
const char* SimdLevelName(SimdLevel level);
// The best level this CPU supports (never kAuto). A request above it falls back to it.
SimdLevel SupportedSimdLevel();
// The level a request actually runs with on this CPU.
SimdLevel ResolveSimdLevel(SimdLevel requested);

struct MatcherOptions {
  // Lowe's ratio test: keep the best neighbour only if best < ratio * second (a query with a
  // single train candidate passes). Values >= 1 disable the test.
  float ratio = 0.8f;
  // Keep (q, t) only if q is t's nearest query as well (cross check).
  bool mutual = true;
  // Keep only matches with distance <= max_distance (bits for ORB, L2 for TFeat).
  float max_distance = std::numeric_limits<float>::infinity();
  // Threads splitting the query rows; 0 = all cores. Small problems run on one thread.
  int num_threads = 1;
  // Kernel choice (for benchmarks and tests); kAuto picks the best the CPU supports.
  SimdLevel simd = SimdLevel::kAuto;
  bool Check(std::string* why) const;
};

// The two nearest train descriptors of one query (train indices; -1 when absent).
struct KnnMatch2 {
  int best = -1;
  int second = -1;
  float best_distance = std::numeric_limits<float>::infinity();
  float second_distance = std::numeric_limits<float>::infinity();
};

// For each query row, its two nearest train rows (ordered by distance, then index). Only
// options.num_threads and options.simd are used. Throws InvalidArgument if the two sets differ
// in type or a set's cv::Mat does not have the layout of its type; SettingsError for bad
// options.
std::vector<KnnMatch2> KnnMatch(const Descriptors& query, const Descriptors& train,
                                const MatcherOptions& options = {});

// kNN-2, then the ratio test, the distance cap and (if options.mutual) the cross check.
// Returns one cv::DMatch (queryIdx, trainIdx, distance) per accepted query, by query index.
// Empty inputs give no matches.
std::vector<cv::DMatch> MatchDescriptors(const Descriptors& query, const Descriptors& train,
                                         const MatcherOptions& options = {});

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_MATCHER_H_
