// AVX-512 kernels (16 x 32-bit lanes): VPOPCNTD for Hamming, FMA GEMM blocks for L2.
// Only the functions between the target pragmas use AVX-512; they take raw pointers and call
// nothing but intrinsics, so no inline library code gets compiled for AVX-512 by accident.
// GCC 12's AVX-512 headers trip -Wuninitialized on _mm512_undefined_* (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include <cstdint>

#include "feature/match_kernels.h"

namespace dfslam::internal {
namespace {

// clang ignores the GCC target pragma (a clang build: docs/sanitizers.md, fuzzing).
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512bw,avx512vl,avx512vpopcntdq,avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512vl,avx512vpopcntdq,avx2,fma")
#endif

constexpr int kLanes = 16;

// Hamming distances of R queries to one block of 16 train descriptors.
template <int R>
inline void BinaryBlock(const uint32_t* const* q, const uint32_t* block, float* const* out) {
  __m512i acc[R];
  for (int r = 0; r < R; ++r) acc[r] = _mm512_setzero_si512();
  for (int k = 0; k < kBinaryWords; ++k) {
    const __m512i t = _mm512_loadu_si512(block + k * kLanes);
    for (int r = 0; r < R; ++r) {
      const __m512i x = _mm512_xor_si512(t, _mm512_set1_epi32(static_cast<int>(q[r][k])));
      acc[r] = _mm512_add_epi32(acc[r], _mm512_popcnt_epi32(x));
    }
  }
  for (int r = 0; r < R; ++r) _mm512_storeu_ps(out[r], _mm512_cvtepi32_ps(acc[r]));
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

// Squared L2 of R queries to B consecutive blocks (16 B train vectors) via dot products.
template <int R, int B>
inline void FloatBlocks(const float* const* q, const float* qn, const float* blocks,
                        const float* tn, float* const* out) {
  __m512 acc[R][B];
  for (int r = 0; r < R; ++r) {
    for (int b = 0; b < B; ++b) acc[r][b] = _mm512_setzero_ps();
  }
  constexpr int kBlockFloats = kTFeatDescriptorDims * kLanes;
  for (int k = 0; k < kTFeatDescriptorDims; ++k) {
    __m512 t[B];
    for (int b = 0; b < B; ++b) t[b] = _mm512_loadu_ps(blocks + b * kBlockFloats + k * kLanes);
    for (int r = 0; r < R; ++r) {
      const __m512 qk = _mm512_set1_ps(q[r][k]);
      for (int b = 0; b < B; ++b) acc[r][b] = _mm512_fmadd_ps(qk, t[b], acc[r][b]);
    }
  }
  const __m512 minus_two = _mm512_set1_ps(-2.f);
  const __m512 zero = _mm512_setzero_ps();
  for (int b = 0; b < B; ++b) {
    const __m512 norms = _mm512_loadu_ps(tn + b * kLanes);
    for (int r = 0; r < R; ++r) {
      const __m512 base = _mm512_add_ps(norms, _mm512_set1_ps(qn[r]));
      const __m512 d2 = _mm512_fmadd_ps(minus_two, acc[r][b], base);
      _mm512_storeu_ps(out[r] + b * kLanes, _mm512_max_ps(d2, zero));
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

void ScanRow(const float* dist, int count, int first_train, int query, float* d1p, float* d2p,
             int32_t* i1p, int32_t* i2p, float* col_d, int32_t* col_q) {
  __m512 d1 = _mm512_loadu_ps(d1p), d2 = _mm512_loadu_ps(d2p);
  __m512i i1 = _mm512_loadu_si512(i1p), i2 = _mm512_loadu_si512(i2p);
  __m512i j =
      _mm512_add_epi32(_mm512_set1_epi32(first_train),
                       _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
  const __m512i step = _mm512_set1_epi32(kLanes);
  const __m512i qv = _mm512_set1_epi32(query);
  for (int k = 0; k < count; k += kLanes) {
    const __m512 d = _mm512_loadu_ps(dist + k);
    const __mmask16 m1 = _mm512_cmp_ps_mask(d, d1, _CMP_LT_OQ);
    const __mmask16 m2 = _mm512_cmp_ps_mask(d, d2, _CMP_LT_OQ);
    d2 = _mm512_mask_mov_ps(d2, m2, d);
    i2 = _mm512_mask_mov_epi32(i2, m2, j);
    d2 = _mm512_mask_mov_ps(d2, m1, d1);
    i2 = _mm512_mask_mov_epi32(i2, m1, i1);
    d1 = _mm512_mask_mov_ps(d1, m1, d);
    i1 = _mm512_mask_mov_epi32(i1, m1, j);
    if (col_d != nullptr) {
      float* cd = col_d + first_train + k;
      int32_t* cq = col_q + first_train + k;
      const __m512 c = _mm512_loadu_ps(cd);
      const __mmask16 mc = _mm512_cmp_ps_mask(d, c, _CMP_LT_OQ);
      _mm512_mask_storeu_ps(cd, mc, d);
      _mm512_mask_storeu_epi32(cq, mc, qv);
    }
    j = _mm512_add_epi32(j, step);
  }
  _mm512_storeu_ps(d1p, d1);
  _mm512_storeu_ps(d2p, d2);
  _mm512_storeu_si512(i1p, i1);
  _mm512_storeu_si512(i2p, i2);
}

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#pragma GCC diagnostic pop

void BinaryStrip(const StripQueries& queries, const PackedTrain& train, int block_begin,
                 int block_end, float* dist, int stride) {
  const uint32_t* q[kStripRows];
  float* out[kStripRows];
  for (int r = 0; r < queries.rows; ++r) {
    q[r] = queries.binary[r];
    out[r] = dist + r * stride;
  }
  const uint32_t* words = train.words.data();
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
  // Padding of the last block: never a neighbour.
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
  switch (queries.rows) {
    case 1:
      FloatRows<1>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 2:
      FloatRows<2>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 3:
      FloatRows<3>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 4:
      FloatRows<4>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 5:
      FloatRows<5>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 6:
      FloatRows<6>(q, qn, values, norms, block_begin, block_end, out);
      break;
    case 7:
      FloatRows<7>(q, qn, values, norms, block_begin, block_end, out);
      break;
    default:
      FloatRows<8>(q, qn, values, norms, block_begin, block_end, out);
      break;
  }
}

void Scan(const float* dist, int count, int first_train, int query, LaneTop2* top, float* col_d,
          int32_t* col_q) {
  ScanRow(dist, count, first_train, query, top->d1, top->d2, top->i1, top->i2, col_d, col_q);
}

}  // namespace

KernelSet Avx512Kernels() {
  KernelSet set;
  set.level = SimdLevel::kAvx512;
  set.lanes = kLanes;
  set.binary_strip = BinaryStrip;
  set.float_strip = FloatStrip;
  set.scan = Scan;
  return set;
}

}  // namespace dfslam::internal
