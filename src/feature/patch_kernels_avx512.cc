// AVX-512 parts of the patch cutter (patch.cc): the rows of CutPatchOfSize, eight samples at a time
// with the scalar loop's double-precision arithmetic, operation for operation, so that the
// patches are bit-identical to the scalar ones (tests/feature/patch_test.cc compares them), and
// the per-patch normalisation of NormalizePatch, also bit-identical. The
// file is compiled with -ffp-contract=off (src/feature/module.cmake): a fused multiply-add
// rounds once where the scalar code rounds twice.
#include <cstddef>
#include <cstdint>

#include "feature/patch_kernels.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx512bw,avx2"))), \
                             apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,avx512bw,avx2")
// GCC 12 warns about its own intrinsics' undefined start values (as in tfeat_kernels_lowp.cc).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace dfslam::internal {

int CutPatchRowAvx512(const uint8_t* image, size_t step, const double* xs, const double* ys,
                      int n, uint8_t* out) {
  const __m512d half = _mm512_set1_pd(0.5);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d top_value = _mm512_set1_pd(255.0);
  const __m256i byte_mask = _mm256_set1_epi32(0xff);
  const __m256i step_v = _mm256_set1_epi32(static_cast<int>(step));
  const __m256i two = _mm256_set1_epi32(2);
  const int* row0 = reinterpret_cast<const int*>(image);
  const int* row1 = reinterpret_cast<const int*>(image + step);
  int j = 0;
  for (; j + 8 <= n; j += 8) {
    const __m512d x = _mm512_loadu_pd(xs + j);
    const __m512d y = _mm512_loadu_pd(ys + j);
    const __m256i x0 = _mm512_cvttpd_epi32(x);  // truncation, as static_cast<int>
    const __m256i y0 = _mm512_cvttpd_epi32(y);
    const __m512d fx = _mm512_sub_pd(x, _mm512_cvtepi32_pd(x0));
    const __m512d fy = _mm512_sub_pd(y, _mm512_cvtepi32_pd(y0));
    // The 32-bit word ending at pixel x0 + 1 holds pixels x0 - 2 .. x0 + 1 (the caller
    // guarantees x0 >= 2); pixel x0 is its byte 2, x0 + 1 its byte 3.
    const __m256i offset = _mm256_add_epi32(_mm256_mullo_epi32(y0, step_v), _mm256_sub_epi32(x0, two));
    const __m256i w0 = _mm256_i32gather_epi32(row0, offset, 1);
    const __m256i w1 = _mm256_i32gather_epi32(row1, offset, 1);
    const __m256i a0 = _mm256_and_si256(_mm256_srli_epi32(w0, 16), byte_mask);
    const __m256i b0 = _mm256_srli_epi32(w0, 24);
    const __m256i a1 = _mm256_and_si256(_mm256_srli_epi32(w1, 16), byte_mask);
    const __m256i b1 = _mm256_srli_epi32(w1, 24);
    // top = r0[0] + fx * (r0[1] - r0[0]); bottom likewise; v = top + fy * (bottom - top).
    const __m512d top = _mm512_add_pd(
        _mm512_cvtepi32_pd(a0), _mm512_mul_pd(fx, _mm512_cvtepi32_pd(_mm256_sub_epi32(b0, a0))));
    const __m512d bottom = _mm512_add_pd(
        _mm512_cvtepi32_pd(a1), _mm512_mul_pd(fx, _mm512_cvtepi32_pd(_mm256_sub_epi32(b1, a1))));
    const __m512d v = _mm512_add_pd(top, _mm512_mul_pd(fy, _mm512_sub_pd(bottom, top)));
    // RoundToByte: clamp(v + 0.5, 0, 255), truncated.
    const __m512d r = _mm512_min_pd(_mm512_max_pd(_mm512_add_pd(v, half), zero), top_value);
    const __m128i bytes = _mm256_cvtepi32_epi8(_mm512_cvttpd_epi32(r));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(out + j), bytes);
  }
  return j;
}

void PatchSumsAvx512(const uint8_t* patch, int n, double* sum, double* sum_sq) {
  // Integer sums are exact (at most n x 255^2 < 2^31 for n <= 32768), so they equal the scalar
  // loop's double sums, which are exact integers too.
  __m512i s = _mm512_setzero_si512(), q = _mm512_setzero_si512();
  const __m512i zero = _mm512_setzero_si512();
  int k = 0;
  for (; k + 64 <= n; k += 64) {
    const __m512i p = _mm512_loadu_si512(patch + k);
    s = _mm512_add_epi64(s, _mm512_sad_epu8(p, zero));
    const __m512i lo = _mm512_cvtepu8_epi16(_mm512_castsi512_si256(p));
    const __m512i hi = _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(p, 1));
    q = _mm512_add_epi32(q, _mm512_add_epi32(_mm512_madd_epi16(lo, lo), _mm512_madd_epi16(hi, hi)));
  }
  int64_t total = _mm512_reduce_add_epi64(s);
  int64_t total_sq = _mm512_reduce_add_epi32(q);
  for (; k < n; ++k) total += patch[k], total_sq += patch[k] * patch[k];
  *sum = static_cast<double>(total);
  *sum_sq = static_cast<double>(total_sq);
}

int NormalizePatchAvx512(const uint8_t* patch, int n, double mean, double inv, float* out) {
  const __m512d m = _mm512_set1_pd(mean);
  const __m512d f = _mm512_set1_pd(inv);
  int k = 0;
  for (; k + 8 <= n; k += 8) {
    const __m128i bytes = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(patch + k));
    const __m512d p = _mm512_cvtepi32_pd(_mm256_cvtepu8_epi32(bytes));
    // static_cast<float>((p - mean) * inv): the conversion rounds to nearest, as cvtpd_ps.
    _mm256_storeu_ps(out + k, _mm512_cvtpd_ps(_mm512_mul_pd(_mm512_sub_pd(p, m), f)));
  }
  return k;
}

}  // namespace dfslam::internal

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC diagnostic pop
#pragma GCC pop_options
#endif

#else  // not x86-64 GCC / clang

namespace dfslam::internal {
int CutPatchRowAvx512(const uint8_t*, size_t, const double*, const double*, int, uint8_t*) {
  return 0;
}
void PatchSumsAvx512(const uint8_t*, int, double*, double*) {}
int NormalizePatchAvx512(const uint8_t*, int, double, double, float*) { return 0; }
}  // namespace dfslam::internal

#endif
