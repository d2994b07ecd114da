// Private: the brute-force matching kernels behind dfslam/feature/matcher.h.
//
// The train set is packed once per call into blocks of `lanes` descriptors, transposed so that
// word / dimension k of the `lanes` descriptors of a block is contiguous:
//   binary: uint32 words[block][8][lanes]      float: values[block][128][lanes], norms[j]
// (lanes = 1 is plain row-major). Padding descriptors of the last block get distance +inf.
// A strip kernel computes the distances of up to kStripRows queries to a range of train blocks;
// a scan kernel folds one row of distances into the query's per-lane top-2 and into the
// per-train nearest query. Both come in scalar, AVX2 and AVX-512 versions.
#ifndef DFSLAM_SRC_FEATURE_MATCH_KERNELS_H_
#define DFSLAM_SRC_FEATURE_MATCH_KERNELS_H_

#include <cstdint>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/matcher.h"

namespace dfslam::internal {

constexpr int kStripRows = 8;                          // queries per strip
constexpr int kMaxLanes = 16;                          // widest kernel (AVX-512, 32-bit lanes)
constexpr int kBinaryWords = kOrbDescriptorBytes / 4;  // 8 x uint32

struct PackedTrain {
  DescriptorType type = DescriptorType::kOrb;
  int lanes = 1;
  int size = 0;                 // real descriptors
  int num_blocks = 0;           // ceil(size / lanes)
  std::vector<uint32_t> words;  // binary
  std::vector<float> values;    // float
  std::vector<float> norms;     // float: squared norms, num_blocks * lanes (+inf padding)
  int padded() const { return num_blocks * lanes; }
};

PackedTrain PackTrain(const Descriptors& train, int lanes);

// Queries of one strip: row pointers (binary: 8 words, e.g. rows of PackTrain(query, 1);
// float: rows of 128) and, for float, the squared norms.
struct StripQueries {
  int rows = 0;
  const uint32_t* binary[kStripRows] = {};
  const float* values[kStripRows] = {};
  float norms[kStripRows] = {};
};

// Per-lane state of one query's top-2 (lanes entries each), lexicographic on (distance, index).
struct LaneTop2 {
  float d1[kMaxLanes], d2[kMaxLanes];
  int32_t i1[kMaxLanes], i2[kMaxLanes];
  void Reset();
  KnnMatch2 Reduce(int lanes) const;  // across lanes; distances still squared for float
};

// dist[r * stride + (j - block_begin * lanes)] for the strip's rows r and train descriptors j
// of blocks [block_begin, block_end): Hamming bits or squared L2, as float; +inf for padding.
using StripKernel = void (*)(const StripQueries& queries, const PackedTrain& train, int block_begin,
                             int block_end, float* dist, int stride);
// Folds dist[0, count) (train indices first_train ...) into `top` and, if col_d is not null,
// into the per-train nearest query (col_d[j], col_q[j]) with query index `query`.
using ScanKernel = void (*)(const float* dist, int count, int first_train, int query, LaneTop2* top,
                            float* col_d, int32_t* col_q);

struct KernelSet {
  SimdLevel level = SimdLevel::kScalar;
  int lanes = 1;
  StripKernel binary_strip = nullptr;
  StripKernel float_strip = nullptr;
  ScanKernel scan = nullptr;
};

KernelSet ScalarKernels();
KernelSet Avx2Kernels();    // only valid if the CPU has AVX2 + FMA
KernelSet Avx512Kernels();  // only valid if the CPU has AVX-512 F/BW/VL/VPOPCNTDQ
KernelSet KernelsFor(SimdLevel resolved_level);

}  // namespace dfslam::internal

#endif  // DFSLAM_SRC_FEATURE_MATCH_KERNELS_H_
