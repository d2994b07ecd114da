// AVX-512F kernels of the native TFeat executor (see tfeat_kernels_impl.h). Compiled for
// AVX-512 through a target pragma (no build flag), used only when the CPU supports it.
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "feature/tfeat_kernels.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
// GCC 12 reports its own _mm512_undefined_ps() inside the intrinsics as uninitialised when they
// are compiled through a target pragma (a known false positive).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace dfslam::tfeat_internal {
namespace {

#include "feature/tfeat_kernels_avx512_vector.h"

constexpr int kConv1Ncv = 2;    // 32 channels
constexpr int kConv1Quads = 3;  // 3 pooled outputs = 12 conv outputs: 24 accumulators
constexpr int kConv2Ncv = 4;    // 64 channels
constexpr int kConv2Rows = 6;   // 24 accumulators
constexpr int kFcNcv = 2;       // 32 outputs per block
constexpr int kFcRows = 12;     // 24 accumulators
constexpr int kChunk = 32;

#include "feature/tfeat_kernels_impl.h"

}  // namespace

void Conv1PoolTanhAvx512(const float* input, const PackedWeights& w, float* pool1) {
  Conv1PoolTanh(input, w, pool1);
}

// Exposed for the tanh accuracy test.
void TanhAvx512(const float* in, int n, float* out) {
  int i = 0;
  for (; i + 16 <= n; i += 16) V::Store(out + i, V::Tanh(V::Load(in + i)));
  for (; i < n; ++i) out[i] = std::tanh(in[i]);
}

}  // namespace dfslam::tfeat_internal

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC diagnostic pop
#pragma GCC pop_options
#endif

namespace dfslam::tfeat_internal {
const KernelTable* Avx512Kernels() {
  static constexpr KernelTable kTable = {"avx512", TFeatPrecision::kFp32, kFcNcv * V::kWidth,
                                         kChunk,   &ScratchFloats,        &RunChunk};
  return &kTable;
}
}  // namespace dfslam::tfeat_internal

#else  // not x86-64

namespace dfslam::tfeat_internal {
const KernelTable* Avx512Kernels() { return nullptr; }
void TanhAvx512(const float* in, int n, float* out) {
  for (int i = 0; i < n; ++i) out[i] = std::tanh(in[i]);
}
}  // namespace dfslam::tfeat_internal

#endif
