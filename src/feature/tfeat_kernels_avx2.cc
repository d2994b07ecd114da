// AVX2 + FMA kernels of the native TFeat executor (see tfeat_kernels_impl.h). Compiled for
// AVX2 through a target pragma (no build flag), used only when the CPU supports it.
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "feature/tfeat_kernels.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif

namespace dfslam::tfeat_internal {
namespace {

struct V {
  using R = __m256;
  static constexpr int kWidth = 8;
  static R Zero() { return _mm256_setzero_ps(); }
  static R Load(const float* p) { return _mm256_loadu_ps(p); }
  static void Store(float* p, R v) { _mm256_storeu_ps(p, v); }
  static R Set1(float f) { return _mm256_set1_ps(f); }
  static R Fma(R a, R b, R c) { return _mm256_fmadd_ps(a, b, c); }
  static R Max(R a, R b) { return _mm256_max_ps(a, b); }
  static R Add(R a, R b) { return _mm256_add_ps(a, b); }
  // As the AVX-512 version; 2^n is built in the exponent bits (n <= 26).
  static R Tanh(R x) {
    const R sign_mask = _mm256_set1_ps(-0.0f);
    const R a = _mm256_min_ps(_mm256_andnot_ps(sign_mask, x), _mm256_set1_ps(9.0f));
    const R t = _mm256_mul_ps(a, _mm256_set1_ps(2.8853900817779268f));  // 2 log2(e)
    const R n = _mm256_round_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    const R f = _mm256_sub_ps(t, n);
    R p = _mm256_set1_ps(1.5403530393381608e-4f);
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.3333558146428443e-3f));
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(9.6181291076284772e-3f));
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(5.5504108664821580e-2f));
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(2.4022650695910071e-1f));
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(6.9314718055994531e-1f));
    p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.0f));
    const __m256i bits =
        _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
    const R e = _mm256_mul_ps(p, _mm256_castsi256_ps(bits));
    const R r =
        _mm256_sub_ps(_mm256_set1_ps(1.0f),
                      _mm256_div_ps(_mm256_set1_ps(2.0f), _mm256_add_ps(e, _mm256_set1_ps(1.0f))));
    return _mm256_or_ps(r, _mm256_and_ps(sign_mask, x));
  }
};

constexpr int kConv1Ncv = 2;    // 16 channels per pass (two passes)
constexpr int kConv1Quads = 1;  // 4 conv outputs: 8 accumulators
constexpr int kConv2Ncv = 2;    // 16 channels per pass (four passes)
constexpr int kConv2Rows = 5;   // 10 accumulators
constexpr int kFcNcv = 2;       // 16 outputs per block
constexpr int kFcRows = 5;      // 10 accumulators
constexpr int kChunk = 32;

#include "feature/tfeat_kernels_impl.h"

}  // namespace

void TanhAvx2(const float* in, int n, float* out) {
  int i = 0;
  for (; i + 8 <= n; i += 8) V::Store(out + i, V::Tanh(V::Load(in + i)));
  for (; i < n; ++i) out[i] = std::tanh(in[i]);
}

}  // namespace dfslam::tfeat_internal

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

namespace dfslam::tfeat_internal {
const KernelTable* Avx2Kernels() {
  static constexpr KernelTable kTable = {"avx2", TFeatPrecision::kFp32, kFcNcv * V::kWidth,
                                         kChunk, &ScratchFloats,        &RunChunk};
  return &kTable;
}
}  // namespace dfslam::tfeat_internal

#else  // not x86-64

namespace dfslam::tfeat_internal {
const KernelTable* Avx2Kernels() { return nullptr; }
void TanhAvx2(const float* in, int n, float* out) {
  for (int i = 0; i < n; ++i) out[i] = std::tanh(in[i]);
}
}  // namespace dfslam::tfeat_internal

#endif
