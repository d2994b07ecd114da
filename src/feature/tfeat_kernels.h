// Private interface between the native TFeat executor (tfeat_native.cc) and its per-ISA
// kernels (tfeat_kernels_{scalar,avx2,avx512}.cc, all built from tfeat_kernels_impl.h).
//
// Layouts (all float, 64-byte aligned):
//   conv1_w [49][32]        tap (ky*7+kx) major, output channel contiguous
//   conv2_w [1152][64]      k = (ky*6 + kx)*32 + ci major, output channel contiguous
//   fc_w    [128/B][4096][B] blocks of B = fc_block outputs; input index q = (y*8+x)*64 + c
//                           (the HWC order the conv2 kernel writes, not ONNX's NCHW order)
// Activations: pool1 [13*13][32] (HWC), act2 [n][4096] (HWC), out [n][128].
#ifndef DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_
#define DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_

#include <cstddef>
#include <cstdlib>
#include <memory>

namespace dfslam::tfeat_internal {

constexpr int kInputSide = 32;
constexpr int kConv1Taps = 49;
constexpr int kC1 = 32;  // conv1 channels
constexpr int kPool1Side = 13;
constexpr int kPool1Pixels = kPool1Side * kPool1Side;  // 169
constexpr int kC2 = 64;                                // conv2 channels
constexpr int kConv2K = 6 * 6 * kC1;                   // 1152
constexpr int kConv2Side = 8;
constexpr int kConv2Pixels = 64;
constexpr int kFcIn = 4096;
constexpr int kOut = 128;

struct AlignedFree {
  void operator()(float* p) const { std::free(p); }
};
using AlignedFloats = std::unique_ptr<float[], AlignedFree>;
// `count` floats, 64-byte aligned, zero-initialised.
AlignedFloats AllocateAligned(size_t count);

struct PackedWeights {
  int fc_block = 0;
  AlignedFloats conv1_w, conv1_b, conv2_w, conv2_b, fc_w, fc_b;
};

// One ISA's kernels.
struct KernelTable {
  const char* name;
  int fc_block;   // B of the fc_w layout these kernels expect
  int max_chunk;  // most patches per RunChunk call
  // Floats of scratch RunChunk needs for `chunk` patches.
  size_t (*scratch_floats)(int chunk);
  // The network without the final L2 normalisation: n <= max_chunk normalised patches
  // (n x 1024) -> n x 128 raw outputs.
  void (*run_chunk)(const PackedWeights& w, const float* input, int n, float* output,
                    float* scratch);
};

// nullptr when this build has no such kernels (e.g. AVX on a non-x86 target).
const KernelTable* ScalarKernels();
const KernelTable* Avx2Kernels();
const KernelTable* Avx512Kernels();

// Scales each of n rows of `dims` floats to unit L2 norm (an all-zero row stays zero).
void NormalizeRows(float* rows, int n, int dims);

// The kernels' vectorised tanh on n floats (for the accuracy test); call only when the CPU
// supports the ISA.
void TanhAvx2(const float* in, int n, float* out);
void TanhAvx512(const float* in, int n, float* out);

}  // namespace dfslam::tfeat_internal

#endif  // DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_
