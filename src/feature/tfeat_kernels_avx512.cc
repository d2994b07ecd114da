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

struct V {
  using R = __m512;
  static constexpr int kWidth = 16;
  static R Zero() { return _mm512_setzero_ps(); }
  static R Load(const float* p) { return _mm512_loadu_ps(p); }
  static void Store(float* p, R v) { _mm512_storeu_ps(p, v); }
  static R Set1(float f) { return _mm512_set1_ps(f); }
  static R Fma(R a, R b, R c) { return _mm512_fmadd_ps(a, b, c); }
  static R Max(R a, R b) { return _mm512_max_ps(a, b); }
  static R Add(R a, R b) { return _mm512_add_ps(a, b); }
  // tanh(x) = sign(x) (1 - 2 / (exp(2|x|) + 1)); exp(2|x|) = 2^t, t = n + f, |f| <= 1/2,
  // 2^f by its degree-6 Taylor polynomial (relative error < 1.3e-7); |x| is clamped at 9
  // where tanh is 1 in float. Absolute error < 3e-7 (tested against std::tanh).
  static R Tanh(R x) {
    const __m512i sign_mask = _mm512_set1_epi32(static_cast<int>(0x80000000u));
    const R a = _mm512_min_ps(_mm512_abs_ps(x), _mm512_set1_ps(9.0f));
    const R t = _mm512_mul_ps(a, _mm512_set1_ps(2.8853900817779268f));  // 2 log2(e)
    const R n = _mm512_roundscale_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    const R f = _mm512_sub_ps(t, n);
    R p = _mm512_set1_ps(1.5403530393381608e-4f);
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.3333558146428443e-3f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(9.6181291076284772e-3f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(5.5504108664821580e-2f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(2.4022650695910071e-1f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(6.9314718055994531e-1f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
    const R e = _mm512_scalef_ps(p, n);
    const R r =
        _mm512_sub_ps(_mm512_set1_ps(1.0f),
                      _mm512_div_ps(_mm512_set1_ps(2.0f), _mm512_add_ps(e, _mm512_set1_ps(1.0f))));
    const __m512i s = _mm512_and_si512(_mm512_castps_si512(x), sign_mask);
    return _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(r), s));
  }
};

constexpr int kConv1Ncv = 2;    // 32 channels
constexpr int kConv1Quads = 3;  // 3 pooled outputs = 12 conv outputs: 24 accumulators
constexpr int kConv2Ncv = 4;    // 64 channels
constexpr int kConv2Rows = 6;   // 24 accumulators
constexpr int kFcNcv = 2;       // 32 outputs per block
constexpr int kFcRows = 12;     // 24 accumulators
constexpr int kChunk = 32;

#include "feature/tfeat_kernels_impl.h"

}  // namespace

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
  static constexpr KernelTable kTable = {"avx512", kFcNcv * V::kWidth, kChunk, &ScratchFloats,
                                         &RunChunk};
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
