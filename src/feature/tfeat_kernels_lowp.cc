// Reduced-precision AVX-512 kernels of the native TFeat executor: bf16 (vdpbf16ps, fp32
// accumulation) and int8 (vpdpbusd, uint8 x int8 with int32 accumulation) for conv2 and fc,
// which are 83% of TFeat's arithmetic; conv1 runs in int8 for int8 and in fp32 for bf16
// (Conv1PoolTanhAvx512). Layouts and the quantisation are described in tfeat_kernels.h; the
// blocking follows tfeat_kernels_impl.h.
//
// Both precisions share one code path over 32-bit groups: a lane of a weight register holds
// the G values (2 bf16 or 4 int8) of one output for G consecutive k, and the matching G input
// values are one 32-bit word broadcast to all lanes. Compiled through a target pragma with
// AVX512BW, AVX512_BF16 and AVX512_VNNI: the dispatcher (tfeat_native.cc) takes the int8 table
// only with AVX512BW + VNNI and the bf16 table only with AVX512BW + VNNI + BF16 (every CPU with
// BF16 also has VNNI), so no instruction of the file can reach a CPU without it.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "feature/tfeat_kernels.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#if defined(__clang__)
#pragma clang attribute push(                                                   \
    __attribute__((target("avx512f,avx512bw,avx512bf16,avx512vnni,avx2,fma"))), \
    apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512bf16,avx512vnni,avx2,fma")
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace dfslam::tfeat_internal {
namespace {

#include "feature/tfeat_kernels_avx512_vector.h"
#include "feature/tfeat_kernels_static_count.h"

constexpr int kConv2Ncv = 4;   // 64 channels
constexpr int kConv2Rows = 6;  // 24 accumulators
constexpr int kFcNcv = 2;      // 32 outputs per block
constexpr int kFcRows = 12;    // 24 accumulators
constexpr int kChunk = 32;
constexpr int kFcBlock = kFcNcv * 16;
constexpr int kConv2RowK = 6 * kC1;  // k of one kernel row (contiguous in pool1): 192

// bf16: activations and weights as bf16, accumulators float, the bias is the start value.
struct Bf16 {
  using Acc = __m512;
  static constexpr int kGroup = 2;
  static constexpr size_t kBytes = 2;  // per activation
  static Acc Start(const uint32_t* p) { return _mm512_loadu_ps(p); }
  static void Save(uint32_t* p, Acc a) { _mm512_storeu_ps(p, a); }
  // acc += x . w (pairs). Inline asm, not _mm512_dpbf16_ps: with the intrinsic GCC 12 copies
  // every accumulator twice around each instruction (3x the instructions, measured).
  static Acc Dot(Acc acc, __m512i x, __m512i w) {
    asm("vdpbf16ps %2, %1, %0" : "+v"(acc) : "v"(x), "vm"(w));
    return acc;
  }
  static __m512 Value(Acc a, const float*, const float*) { return a; }
  // 16 floats -> 16 bf16 (round to nearest even).
  static void Put(uint8_t* p, __m512 v) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), (__m256i)_mm512_cvtneps_pbh(v));
  }
};

// int8: activations uint8 = round(127 x) + 128, weights int8, accumulators int32 starting at
// -128 x sum(weights) (the zero point), dequantised by scale and biased at the end.
struct Int8 {
  using Acc = __m512i;
  static constexpr int kGroup = 4;
  static constexpr size_t kBytes = 1;
  static Acc Start(const uint32_t* p) { return _mm512_loadu_si512(p); }
  static void Save(uint32_t* p, Acc a) { _mm512_storeu_si512(p, a); }
  // acc += x (uint8) . w (int8), quads; inline asm for the reason given at Bf16::Dot.
  static Acc Dot(Acc acc, __m512i x, __m512i w) {
    asm("vpdpbusd %2, %1, %0" : "+v"(acc) : "v"(x), "vm"(w));
    return acc;
  }
  static __m512 Value(Acc a, const float* scale, const float* bias) {
    return _mm512_fmadd_ps(_mm512_cvtepi32_ps(a), _mm512_loadu_ps(scale), _mm512_loadu_ps(bias));
  }
  static void Put(uint8_t* p, __m512 v) {
    const __m512i q = _mm512_add_epi32(_mm512_cvtps_epi32(_mm512_mul_ps(v, _mm512_set1_ps(127.0f))),
                                       _mm512_set1_epi32(128));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm512_cvtusepi32_epi8(q));
  }
};

inline __m512i Broadcast(const uint8_t* p) {
  uint32_t word;
  std::memcpy(&word, p, sizeof(word));
  return _mm512_set1_epi32(static_cast<int>(word));
}

// ---- int8 conv1: the input patch as uint8 with a per-patch scale, int8 weights in quads of
// taps (kx 0-3, 4-7 of a kernel row; tap 7 is zero), pooling on the int32 sums.

constexpr int kConv1Quads = 3;          // pooled outputs per micro-kernel: 24 accumulators
constexpr int kInputBytes = 1024 + 64;  // the last quad of the last row reads past the patch

// input (1024 floats) -> out: uint8 round(x / scale) + 128; returns scale = max |x| / 127.
inline float QuantizeInput(const float* input, uint8_t* out) {
  __m512 max_abs = _mm512_setzero_ps();
  for (int i = 0; i < 1024; i += 16)
    max_abs = _mm512_max_ps(max_abs, _mm512_abs_ps(V::Load(input + i)));
  const float m = _mm512_reduce_max_ps(max_abs);
  const float scale = m > 0.0f ? m / 127.0f : 1.0f;
  const __m512 inv = _mm512_set1_ps(1.0f / scale);
  for (int i = 0; i < 1024; i += 16) {
    const __m512i q = _mm512_add_epi32(_mm512_cvtps_epi32(_mm512_mul_ps(V::Load(input + i), inv)),
                                       _mm512_set1_epi32(128));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm512_cvtusepi32_epi8(q));
  }
  return scale;
}

template <int Q>
inline void Conv1QuadsInt8(const uint8_t* in, float in_scale, const PackedWeights& w, int q0,
                           uint8_t* pool1) {
  __m512i acc[Q][4][2];
  int base[Q];
#pragma GCC unroll 16
  for (int q = 0; q < Q; ++q) {
    const int idx = q0 + q;
    base[q] = 2 * (idx / kPool1Side) * kInputSide + 2 * (idx % kPool1Side);
#pragma GCC unroll 16
    for (int p = 0; p < 4; ++p) {
      acc[q][p][0] = _mm512_loadu_si512(w.conv1_acc0.get());
      acc[q][p][1] = _mm512_loadu_si512(w.conv1_acc0.get() + 16);
    }
  }
  constexpr int kOffsets[4] = {0, 1, kInputSide, kInputSide + 1};
  const uint32_t* wp = w.conv1_q.get();
  for (int t = 0; t < 14; ++t, wp += kC1) {  // 7 kernel rows x 2 quads
    const __m512i w0 = _mm512_loadu_si512(wp);
    const __m512i w1 = _mm512_loadu_si512(wp + 16);
    const int off = (t / 2) * kInputSide + (t % 2) * 4;
#pragma GCC unroll 16
    for (int q = 0; q < Q; ++q) {
#pragma GCC unroll 16
      for (int p = 0; p < 4; ++p) {
        const __m512i x = Broadcast(in + base[q] + off + kOffsets[p]);
        acc[q][p][0] = Int8::Dot(acc[q][p][0], x, w0);
        acc[q][p][1] = Int8::Dot(acc[q][p][1], x, w1);
      }
    }
  }
  const __m512 s0 = _mm512_mul_ps(_mm512_set1_ps(in_scale), _mm512_loadu_ps(w.conv1_scale.get()));
  const __m512 s1 =
      _mm512_mul_ps(_mm512_set1_ps(in_scale), _mm512_loadu_ps(w.conv1_scale.get() + 16));
#pragma GCC unroll 16
  for (int q = 0; q < Q; ++q) {
#pragma GCC unroll 2
    for (int v = 0; v < 2; ++v) {
      const __m512i m = _mm512_max_epi32(_mm512_max_epi32(acc[q][0][v], acc[q][1][v]),
                                         _mm512_max_epi32(acc[q][2][v], acc[q][3][v]));
      const __m512 y = _mm512_fmadd_ps(_mm512_cvtepi32_ps(m), v == 0 ? s0 : s1,
                                       V::Load(w.conv1_b.get() + v * 16));
      Int8::Put(pool1 + (q0 + q) * kC1 + v * 16, V::Tanh(y));
    }
  }
}

inline void Conv1PoolTanhInt8(const float* input, const PackedWeights& w, uint8_t* in_q,
                              uint8_t* pool1) {
  const float in_scale = QuantizeInput(input, in_q);
  constexpr int Q = kConv1Quads;
  int q = 0;
  for (; q + Q <= kPool1Pixels; q += Q) Conv1QuadsInt8<Q>(in_q, in_scale, w, q, pool1);
  ForStaticCount<Q - 1>(kPool1Pixels - q, [&](auto count) {
    Conv1QuadsInt8<decltype(count)::value>(in_q, in_scale, w, q, pool1);
  });
}

// Converts `count` floats (a multiple of 16) to T's activations.
template <class T>
inline void PutAll(const float* in, int count, uint8_t* out) {
  for (int i = 0; i < count; i += 16) T::Put(out + i * T::kBytes, V::Load(in + i));
}

// The micro-kernel of conv2 and fc: acc[r][v] += sum over `groups` 32-bit groups g of
// src[r][g] . weights[g][v], where weights advance NCV vectors (NCV x 16 words) per group.
template <class T, int Rows, int NCV>
inline void Accumulate(const uint8_t* const (&src)[Rows], const uint32_t* wp, int groups,
                       typename T::Acc (&acc)[Rows][NCV]) {
  for (int g = 0; g < groups; ++g, wp += NCV * 16) {
    __m512i wv[NCV];
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) wv[v] = _mm512_loadu_si512(wp + v * 16);
#pragma GCC unroll 16
    for (int r = 0; r < Rows; ++r) {
      const __m512i x = Broadcast(src[r] + g * 4);
#pragma GCC unroll 16
      for (int v = 0; v < NCV; ++v) acc[r][v] = T::Dot(acc[r][v], x, wv[v]);
    }
  }
}

// conv2, output pixels [p0, p0 + Rows) x all 64 channels, over kernel row `ky` (one k-block of
// 192: its weights, 24 KB in bf16 or 12 KB in int8, stay in L1 for all 64 pixels).
template <class T, int Rows>
inline void Conv2RowBlock(const uint8_t* pool1, const PackedWeights& w, int ky, int p0,
                          uint32_t* partial, uint8_t* act) {
  constexpr int NCV = kConv2Ncv;
  constexpr int kGroups = kConv2RowK / T::kGroup;
  const bool first = ky == 0;
  const bool last = ky == 5;
  const uint8_t* src[Rows];
  typename T::Acc acc[Rows][NCV];
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
    const int pix = p0 + r;
    src[r] = pool1 + (((pix / kConv2Side) + ky) * kPool1Side + pix % kConv2Side) * kC1 * T::kBytes;
    const uint32_t* init = first ? w.conv2_acc0.get() : partial + pix * kC2;
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) acc[r][v] = T::Start(init + v * 16);
  }
  Accumulate<T>(src, w.conv2_q.get() + static_cast<size_t>(ky) * kGroups * kC2, kGroups, acc);
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) {
      const int c = v * 16;
      if (last) {
        const __m512 y = T::Value(acc[r][v], w.conv2_scale.get() + c, w.conv2_b.get() + c);
        T::Put(act + ((p0 + r) * kC2 + c) * T::kBytes, V::Tanh(y));
      } else {
        T::Save(partial + (p0 + r) * kC2 + c, acc[r][v]);
      }
    }
  }
}

template <class T>
inline void Conv2Tanh(const uint8_t* pool1, const PackedWeights& w, uint32_t* partial,
                      uint8_t* act) {
  constexpr int Rows = kConv2Rows;
  for (int ky = 0; ky < 6; ++ky) {
    int p = 0;
    for (; p + Rows <= kConv2Pixels; p += Rows)
      Conv2RowBlock<T, Rows>(pool1, w, ky, p, partial, act);
    ForStaticCount<Rows - 1>(kConv2Pixels - p, [&](auto count) {
      Conv2RowBlock<T, decltype(count)::value>(pool1, w, ky, p, partial, act);
    });
  }
}

// fc, patches [r0, r0 + Rows) x output block `ob` (32 outputs).
template <class T, int Rows>
inline void FcBlock(const uint8_t* act, const PackedWeights& w, int r0, int ob, float* out) {
  constexpr int NCV = kFcNcv;
  constexpr int kGroups = kFcIn / T::kGroup;
  const uint8_t* src[Rows];
  typename T::Acc acc[Rows][NCV];
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
    src[r] = act + static_cast<size_t>(r0 + r) * kFcIn * T::kBytes;
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) acc[r][v] = T::Start(w.fc_acc0.get() + ob * kFcBlock + v * 16);
  }
  Accumulate<T>(src, w.fc_q.get() + static_cast<size_t>(ob) * kGroups * kFcBlock, kGroups, acc);
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) {
      const int o = ob * kFcBlock + v * 16;
      V::Store(out + (r0 + r) * kOut + o,
               T::Value(acc[r][v], w.fc_scale.get() + o, w.fc_b.get() + o));
    }
  }
}

template <class T>
inline void FullyConnected(const uint8_t* act, int n, const PackedWeights& w, float* out) {
  constexpr int Rows = kFcRows;
  for (int ob = 0; ob < kOut / kFcBlock; ++ob) {
    int r = 0;
    for (; r + Rows <= n; r += Rows) FcBlock<T, Rows>(act, w, r, ob, out);
    ForStaticCount<Rows - 1>(
        n - r, [&](auto count) { FcBlock<T, decltype(count)::value>(act, w, r, ob, out); });
  }
}

// Scratch, in floats, each part 64-byte aligned: pool1 as float and as T, conv2's partial sums,
// and the conv2 outputs of the chunk as T.
constexpr size_t Round16(size_t floats) { return (floats + 15) / 16 * 16; }
constexpr size_t kPool1Floats = Round16(static_cast<size_t>(kPool1Pixels) * kC1);
constexpr size_t kPartialFloats = static_cast<size_t>(kConv2Pixels) * kC2;

size_t ScratchFloats(int chunk) {
  // Sized for the wider (bf16) activations; int8 uses half of the T parts.
  return 2 * kPool1Floats + kPartialFloats + kInputBytes / 4 +
         static_cast<size_t>(chunk) * kFcIn / 2;
}

template <class T>
void RunChunk(const PackedWeights& w, const float* input, int n, float* output, float* scratch) {
  float* pool1 = scratch;
  uint8_t* pool1_t = reinterpret_cast<uint8_t*>(pool1 + kPool1Floats);
  uint32_t* partial = reinterpret_cast<uint32_t*>(pool1 + 2 * kPool1Floats);
  uint8_t* in_q = reinterpret_cast<uint8_t*>(partial + kPartialFloats);
  uint8_t* act = in_q + kInputBytes;
  for (int i = 0; i < n; ++i) {
    const float* patch = input + static_cast<size_t>(i) * kInputSide * kInputSide;
    if constexpr (std::is_same_v<T, Int8>) {
      Conv1PoolTanhInt8(patch, w, in_q, pool1_t);
    } else {
      Conv1PoolTanhAvx512(patch, w, pool1);
      PutAll<T>(pool1, kPool1Pixels * kC1, pool1_t);
    }
    Conv2Tanh<T>(pool1_t, w, partial, act + static_cast<size_t>(i) * kFcIn * T::kBytes);
  }
  FullyConnected<T>(act, n, w, output);
}

static_assert(kPool1Pixels * kC1 % 16 == 0, "pool1 converts in whole vectors");
static_assert(kConv2RowK % Int8::kGroup == 0 && kFcIn % Int8::kGroup == 0, "whole groups");
static_assert(kOut % kFcBlock == 0, "fc output blocking");

}  // namespace
}  // namespace dfslam::tfeat_internal

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC diagnostic pop
#pragma GCC pop_options
#endif

namespace dfslam::tfeat_internal {
const KernelTable* Avx512Bf16Kernels() {
  static constexpr KernelTable kTable = {"avx512", TFeatPrecision::kBf16, kFcBlock,
                                         kChunk,   &ScratchFloats,        &RunChunk<Bf16>};
  return &kTable;
}
const KernelTable* Avx512Int8Kernels() {
  static constexpr KernelTable kTable = {"avx512", TFeatPrecision::kInt8, kFcBlock,
                                         kChunk,   &ScratchFloats,        &RunChunk<Int8>};
  return &kTable;
}
}  // namespace dfslam::tfeat_internal

#else  // not x86-64

namespace dfslam::tfeat_internal {
const KernelTable* Avx512Bf16Kernels() { return nullptr; }
const KernelTable* Avx512Int8Kernels() { return nullptr; }
}  // namespace dfslam::tfeat_internal

#endif
