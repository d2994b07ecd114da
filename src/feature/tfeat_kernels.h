// Private interface between the native TFeat executor (tfeat_native.cc) and its per-ISA
// kernels (tfeat_kernels_{scalar,avx2,avx512}.cc, all built from tfeat_kernels_impl.h).
//
// Layouts (all float, 64-byte aligned):
//   conv1_w [49][32]        tap (ky*7+kx) major, output channel contiguous
//   conv2_w [1152][64]      k = (ky*6 + kx)*32 + ci major, output channel contiguous
//   fc_w    [128/B][4096][B] blocks of B = fc_block outputs; input index q = (y*8+x)*64 + c
//                           (the HWC order the conv2 kernel writes, not ONNX's NCHW order)
// Activations: pool1 [13*13][32] (HWC), act2 [n][4096] (HWC), out [n][128].
//
// The reduced-precision kernels (tfeat_kernels_lowp.cc: bf16, int8) run conv2 and fc (and for
// int8 conv1, on the input patch quantised with a per-patch scale max |x| / 127) on groups of
// kGroup consecutive k (bf16: 2 x uint16 bf16, int8: 4 x int8), one 32-bit lane per output, so that
// one vdpbf16ps / vpdpbusd lane takes one group:
//   conv2_q [1152/G][64][G]        same k order as conv2_w
//   fc_q    [128/B][4096/G][B][G]  same q order and output blocks as fc_w
// Activations are tanh outputs in [-1, 1]: bf16, or uint8 = round(127 x) + 128 (the fixed scale
// 1/127 and zero point 128 need no calibration). int8 weights are round(w / s) with one scale
// s = max |w| / 127 per output (re-derived from the model at load: the same model gives the
// same network everywhere); the zero point is folded into the accumulator's start value.
#ifndef DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_
#define DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "dfslam/feature/extractor.h"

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
  void operator()(void* p) const { std::free(p); }
};
using AlignedFloats = std::unique_ptr<float[], AlignedFree>;
// `count` floats, 64-byte aligned, zero-initialised.
AlignedFloats AllocateAligned(size_t count);

struct PackedWeights {
  int fc_block = 0;
  AlignedFloats conv1_w, conv1_b, conv2_w, conv2_b, fc_w, fc_b;
  // Reduced precision only (layouts above; 32-bit words holding G values). acc0: each output's
  // accumulator start (bf16: its float bias; int8: -128 x the sum of its quantised weights, as
  // int32). scale: int8 dequantisation (activation scale x weight scale) per output.
  TFeatPrecision precision = TFeatPrecision::kFp32;
  std::unique_ptr<uint32_t[], AlignedFree> conv2_q, fc_q, conv2_acc0, fc_acc0;
  AlignedFloats conv2_scale, fc_scale;
  // int8 only: conv1 [7 x 2][32] quads of taps (kx 0-3, 4-7 of a kernel row, tap 7 zero) on
  // the uint8 input patch; its scale is the weight scale alone (the input scale is per patch).
  std::unique_ptr<uint32_t[], AlignedFree> conv1_q, conv1_acc0;
  AlignedFloats conv1_scale;
};

// `count` 32-bit words, 64-byte aligned, zero-initialised.
std::unique_ptr<uint32_t[], AlignedFree> AllocateAlignedWords(size_t count);
// The float's nearest bf16 (round to nearest even), as its 16 bits (finite inputs).
uint16_t FloatToBf16(float f);
// Fills the reduced-precision members of `p` (precision != kFp32) from its fp32 conv2_w /
// conv2_b / fc_w / fc_b (tfeat_quantize.cc).
void PackReducedPrecision(TFeatPrecision precision, PackedWeights* p);

// One ISA's kernels.
struct KernelTable {
  const char* name;
  TFeatPrecision precision;  // of conv2 and fc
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
const KernelTable* Avx512Bf16Kernels();  // needs AVX512F, BW, VNNI, BF16
const KernelTable* Avx512Int8Kernels();  // needs AVX512F, BW, VNNI

// The AVX-512 fp32 conv1 + pool + tanh of one patch (1024 floats -> pool1 [169][32]), shared by
// the reduced-precision kernels; call only when the CPU supports AVX-512F.
void Conv1PoolTanhAvx512(const float* input, const PackedWeights& w, float* pool1);

// Scales each of n rows of `dims` floats to unit L2 norm (an all-zero row stays zero).
void NormalizeRows(float* rows, int n, int dims);

// The kernels' vectorised tanh on n floats (for the accuracy test); call only when the CPU
// supports the ISA.
void TanhAvx2(const float* in, int n, float* out);
void TanhAvx512(const float* in, int n, float* out);

}  // namespace dfslam::tfeat_internal

#endif  // DFSLAM_SRC_FEATURE_TFEAT_KERNELS_H_
