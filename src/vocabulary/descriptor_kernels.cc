// Nearest-centre kernels. Children of a tree node are stored contiguously, so one call scans
// all k candidates of a level. Each kernel exists in a portable form and in a form compiled for
// a newer instruction set, chosen at runtime with __builtin_cpu_supports (never -march=native).
#include <immintrin.h>

#include <cstring>

#include "vocabulary/descriptor_traits.h"

namespace dfslam::vocabulary_internal {
namespace {

inline uint64_t Load64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

// Generic Hamming: __builtin_popcountll becomes a bit-trick sequence without -mpopcnt.
int HammingNearestGeneric(const uint8_t* query, const uint8_t* centres, int count,
                          uint32_t* distance) {
  const uint64_t q0 = Load64(query), q1 = Load64(query + 8);
  const uint64_t q2 = Load64(query + 16), q3 = Load64(query + 24);
  int best = 0;
  uint32_t best_distance = ~0u;
  for (int i = 0; i < count; ++i) {
    const uint8_t* c = centres + static_cast<size_t>(i) * 32;
    const uint32_t d = static_cast<uint32_t>(
        __builtin_popcountll(q0 ^ Load64(c)) + __builtin_popcountll(q1 ^ Load64(c + 8)) +
        __builtin_popcountll(q2 ^ Load64(c + 16)) + __builtin_popcountll(q3 ^ Load64(c + 24)));
    if (d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  *distance = best_distance;
  return best;
}

__attribute__((target("popcnt"))) int HammingNearestPopcnt(const uint8_t* query,
                                                           const uint8_t* centres, int count,
                                                           uint32_t* distance) {
  const uint64_t q0 = Load64(query), q1 = Load64(query + 8);
  const uint64_t q2 = Load64(query + 16), q3 = Load64(query + 24);
  int best = 0;
  uint32_t best_distance = ~0u;
  for (int i = 0; i < count; ++i) {
    const uint8_t* c = centres + static_cast<size_t>(i) * 32;
    const uint32_t d = static_cast<uint32_t>(
        __builtin_popcountll(q0 ^ Load64(c)) + __builtin_popcountll(q1 ^ Load64(c + 8)) +
        __builtin_popcountll(q2 ^ Load64(c + 16)) + __builtin_popcountll(q3 ^ Load64(c + 24)));
    if (d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  *distance = best_distance;
  return best;
}

// Portable squared L2 over 128 floats with eight partial sums (the compiler maps them to SSE2).
int L2NearestGeneric(const float* query, const float* centres, int count, float* distance) {
  int best = 0;
  float best_distance = 0.0f;
  for (int i = 0; i < count; ++i) {
    const float* c = centres + static_cast<size_t>(i) * 128;
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int j = 0; j < 128; j += 8) {
      for (int l = 0; l < 8; ++l) {
        const float diff = query[j + l] - c[j + l];
        acc[l] += diff * diff;
      }
    }
    const float d =
        ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    if (i == 0 || d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  *distance = best_distance;
  return best;
}

__attribute__((target("avx2,fma"))) int L2NearestAvx2(const float* query, const float* centres,
                                                      int count, float* distance) {
  __m256 q[16];
  for (int j = 0; j < 16; ++j) q[j] = _mm256_loadu_ps(query + 8 * j);
  int best = 0;
  float best_distance = 0.0f;
  for (int i = 0; i < count; ++i) {
    const float* c = centres + static_cast<size_t>(i) * 128;
    __m256 acc0 = _mm256_setzero_ps(), acc1 = _mm256_setzero_ps();
    __m256 acc2 = _mm256_setzero_ps(), acc3 = _mm256_setzero_ps();
    for (int j = 0; j < 16; j += 4) {
      const __m256 d0 = _mm256_sub_ps(q[j], _mm256_loadu_ps(c + 8 * j));
      const __m256 d1 = _mm256_sub_ps(q[j + 1], _mm256_loadu_ps(c + 8 * j + 8));
      const __m256 d2 = _mm256_sub_ps(q[j + 2], _mm256_loadu_ps(c + 8 * j + 16));
      const __m256 d3 = _mm256_sub_ps(q[j + 3], _mm256_loadu_ps(c + 8 * j + 24));
      acc0 = _mm256_fmadd_ps(d0, d0, acc0);
      acc1 = _mm256_fmadd_ps(d1, d1, acc1);
      acc2 = _mm256_fmadd_ps(d2, d2, acc2);
      acc3 = _mm256_fmadd_ps(d3, d3, acc3);
    }
    const __m256 sum = _mm256_add_ps(_mm256_add_ps(acc0, acc1), _mm256_add_ps(acc2, acc3));
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(sum), _mm256_extractf128_ps(sum, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
    const float d = _mm_cvtss_f32(s);
    if (i == 0 || d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  *distance = best_distance;
  return best;
}

bool HasPopcnt() { return __builtin_cpu_supports("popcnt"); }
bool HasAvx2Fma() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

}  // namespace

BinaryDescriptor256::NearestFn BinaryDescriptor256::SelectNearest() {
  return HasPopcnt() ? &HammingNearestPopcnt : &HammingNearestGeneric;
}

FloatDescriptor128::NearestFn FloatDescriptor128::SelectNearest() {
  return HasAvx2Fma() ? &L2NearestAvx2 : &L2NearestGeneric;
}

const char* NearestKernelName(DescriptorType type) {
  if (type == DescriptorType::kOrb) return HasPopcnt() ? "popcnt" : "generic";
  return HasAvx2Fma() ? "avx2+fma" : "generic";
}

}  // namespace dfslam::vocabulary_internal
