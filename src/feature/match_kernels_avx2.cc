// AVX2 + FMA kernels (8 x 32-bit lanes): nibble-lookup popcount (VPSHUFB) for Hamming, FMA GEMM
// blocks for L2. As in the AVX-512 file, only raw-pointer code sits inside the target pragmas.
#include <immintrin.h>

#include <cstdint>

#include "feature/match_kernels.h"

namespace dfslam::internal {
namespace {

// clang ignores the GCC target pragma (a clang build: docs/sanitizers.md, fuzzing).
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif

constexpr int kLanes = 8;

// Hamming distances of R queries to one block of 8 train descriptors.
template <int R>
inline void BinaryBlock(const uint32_t* const* q, const uint32_t* block, float* const* out) {
  const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2,
                                       1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
  const __m256i low_nibble = _mm256_set1_epi8(0x0f);
  __m256i acc[R];  // per-byte counts; at most 8 words x 8 bits = 64 per byte
  for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_si256();
  for (int k = 0; k < kBinaryWords; ++k) {
    const __m256i t = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(block + k * kLanes));
    for (int r = 0; r < R; ++r) {
      const __m256i x = _mm256_xor_si256(t, _mm256_set1_epi32(static_cast<int>(q[r][k])));
      const __m256i lo = _mm256_and_si256(x, low_nibble);
      const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(x, 4), low_nibble);
      acc[r] = _mm256_add_epi8(acc[r], _mm256_shuffle_epi8(lut, lo));
      acc[r] = _mm256_add_epi8(acc[r], _mm256_shuffle_epi8(lut, hi));
    }
  }
  const __m256i ones8 = _mm256_set1_epi8(1);
  const __m256i ones16 = _mm256_set1_epi16(1);
  for (int r = 0; r < R; ++r) {
    const __m256i sum = _mm256_madd_epi16(_mm256_maddubs_epi16(acc[r], ones8), ones16);
    _mm256_storeu_ps(out[r], _mm256_cvtepi32_ps(sum));
  }
}

template <int R>
void BinaryRows(const uint32_t* const* q, const uint32_t* words, int block_begin, int block_end,
                float* const* out) {
  float* o[R];
  for (int r = 0; r < R; ++r) o[r] = out[r];
  for (int b = block_begin; b < block_end; ++b) {
    BinaryBlock<R>(q, words + static_cast<int64_t>(b) * kBinaryWords * kLanes, o);
    for (int r = 0; r < R; ++r) o[r] += kLanes;
  }
}

// Squared L2 of R queries to B consecutive blocks (8 B train vectors) via dot products.
template <int R, int B>
inline void FloatBlocks(const float* const* q, const float* qn, const float* blocks,
                        const float* tn, float* const* out) {
  __m256 acc[R][B];
  for (int r = 0; r < R; ++r) {
    for (int b = 0; b < B; ++b) acc[r][b] = _mm256_setzero_ps();
  }
  constexpr int kBlockFloats = kTFeatDescriptorDims * kLanes;
  for (int k = 0; k < kTFeatDescriptorDims; ++k) {
    __m256 t[B];
    for (int b = 0; b < B; ++b) t[b] = _mm256_loadu_ps(blocks + b * kBlockFloats + k * kLanes);
    for (int r = 0; r < R; ++r) {
      const __m256 qk = _mm256_broadcast_ss(q[r] + k);
      for (int b = 0; b < B; ++b) acc[r][b] = _mm256_fmadd_ps(qk, t[b], acc[r][b]);
    }
  }
  const __m256 minus_two = _mm256_set1_ps(-2.f);
  const __m256 zero = _mm256_setzero_ps();
  for (int b = 0; b < B; ++b) {
    const __m256 norms = _mm256_loadu_ps(tn + b * kLanes);
    for (int r = 0; r < R; ++r) {
      const __m256 base = _mm256_add_ps(norms, _mm256_set1_ps(qn[r]));
      const __m256 d2 = _mm256_fmadd_ps(minus_two, acc[r][b], base);
      _mm256_storeu_ps(out[r] + b * kLanes, _mm256_max_ps(d2, zero));
    }
  }
}

template <int R>
void FloatRows(const float* const* q, const float* qn, const float* values, const float* norms,
               int block_begin, int block_end, float* const* out) {
  constexpr int kBlockFloats = kTFeatDescriptorDims * kLanes;
  float* o[R];
  for (int r = 0; r < R; ++r) o[r] = out[r];
  int b = block_begin;
  for (; b + 2 <= block_end; b += 2) {
    FloatBlocks<R, 2>(q, qn, values + static_cast<int64_t>(b) * kBlockFloats, norms + b * kLanes,
                      o);
    for (int r = 0; r < R; ++r) o[r] += 2 * kLanes;
  }
  if (b < block_end) {
    FloatBlocks<R, 1>(q, qn, values + static_cast<int64_t>(b) * kBlockFloats, norms + b * kLanes,
                      o);
  }
}

inline __m256 Select(__m256 mask, __m256 if_true, __m256 if_false) {
  return _mm256_blendv_ps(if_false, if_true, mask);
}
inline __m256i Select(__m256 mask, __m256i if_true, __m256i if_false) {
  return _mm256_castps_si256(
      _mm256_blendv_ps(_mm256_castsi256_ps(if_false), _mm256_castsi256_ps(if_true), mask));
}

void ScanRow(const float* dist, int count, int first_train, int query, float* d1p, float* d2p,
             int32_t* i1p, int32_t* i2p, float* col_d, int32_t* col_q) {
  __m256 d1 = _mm256_loadu_ps(d1p), d2 = _mm256_loadu_ps(d2p);
  __m256i i1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(i1p));
  __m256i i2 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(i2p));
  __m256i j =
      _mm256_add_epi32(_mm256_set1_epi32(first_train), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const __m256i step = _mm256_set1_epi32(kLanes);
  const __m256i qv = _mm256_set1_epi32(query);
  for (int k = 0; k < count; k += kLanes) {
    const __m256 d = _mm256_loadu_ps(dist + k);
    const __m256 m1 = _mm256_cmp_ps(d, d1, _CMP_LT_OQ);
    const __m256 m2 = _mm256_cmp_ps(d, d2, _CMP_LT_OQ);
    d2 = Select(m1, d1, Select(m2, d, d2));
    i2 = Select(m1, i1, Select(m2, j, i2));
    d1 = Select(m1, d, d1);
    i1 = Select(m1, j, i1);
    if (col_d != nullptr) {
      float* cd = col_d + first_train + k;
      __m256i* cq = reinterpret_cast<__m256i*>(col_q + first_train + k);
      const __m256 c = _mm256_loadu_ps(cd);
      const __m256 mc = _mm256_cmp_ps(d, c, _CMP_LT_OQ);
      _mm256_storeu_ps(cd, Select(mc, d, c));
      _mm256_storeu_si256(cq, Select(mc, qv, _mm256_loadu_si256(cq)));
    }
    j = _mm256_add_epi32(j, step);
  }
  _mm256_storeu_ps(d1p, d1);
  _mm256_storeu_ps(d2p, d2);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(i1p), i1);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(i2p), i2);
}

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

void BinaryStrip(const StripQueries& queries, const PackedTrain& train, int block_begin,
                 int block_end, float* dist, int stride) {
  float* out[kStripRows];
  for (int r = 0; r < queries.rows; ++r) out[r] = dist + r * stride;
  const uint32_t* words = train.words.data();
  const uint32_t* const* q = queries.binary;
  for (int r = 0; r < queries.rows; r += 4) {
    switch (queries.rows - r < 4 ? queries.rows - r : 4) {
      case 1:
        BinaryRows<1>(q + r, words, block_begin, block_end, out + r);
        break;
      case 2:
        BinaryRows<2>(q + r, words, block_begin, block_end, out + r);
        break;
      case 3:
        BinaryRows<3>(q + r, words, block_begin, block_end, out + r);
        break;
      default:
        BinaryRows<4>(q + r, words, block_begin, block_end, out + r);
        break;
    }
  }
  const int valid = train.size - block_begin * kLanes;
  const int count = (block_end - block_begin) * kLanes;
  for (int r = 0; r < queries.rows; ++r) {
    for (int k = valid < 0 ? 0 : valid; k < count; ++k) out[r][k] = __builtin_inff();
  }
}

void FloatStrip(const StripQueries& queries, const PackedTrain& train, int block_begin,
                int block_end, float* dist, int stride) {
  float* out[kStripRows];
  for (int r = 0; r < queries.rows; ++r) out[r] = dist + r * stride;
  const float* values = train.values.data();
  const float* norms = train.norms.data();
  const float* const* q = queries.values;
  const float* qn = queries.norms;
  for (int r = 0; r < queries.rows; r += 4) {
    switch (queries.rows - r < 4 ? queries.rows - r : 4) {
      case 1:
        FloatRows<1>(q + r, qn + r, values, norms, block_begin, block_end, out + r);
        break;
      case 2:
        FloatRows<2>(q + r, qn + r, values, norms, block_begin, block_end, out + r);
        break;
      case 3:
        FloatRows<3>(q + r, qn + r, values, norms, block_begin, block_end, out + r);
        break;
      default:
        FloatRows<4>(q + r, qn + r, values, norms, block_begin, block_end, out + r);
        break;
    }
  }
}

void Scan(const float* dist, int count, int first_train, int query, LaneTop2* top, float* col_d,
          int32_t* col_q) {
  ScanRow(dist, count, first_train, query, top->d1, top->d2, top->i1, top->i2, col_d, col_q);
}

}  // namespace

KernelSet Avx2Kernels() {
  KernelSet set;
  set.level = SimdLevel::kAvx2;
  set.lanes = kLanes;
  set.binary_strip = BinaryStrip;
  set.float_strip = FloatStrip;
  set.scan = Scan;
  return set;
}

}  // namespace dfslam::internal
