// Portable kernels (lanes = 1), the train packing and the lane reduction.
#include <cstring>
#include <limits>

#include "dfslam/util/logging.h"
#include "feature/match_kernels.h"

namespace dfslam::internal {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// (d, i) < (e, j) lexicographically; index -1 (absent) sorts last.
bool Before(float d, int i, float e, int j) {
  if (i < 0) return false;
  if (j < 0) return true;
  return d < e || (d == e && i < j);
}

__attribute__((target_clones("popcnt", "default"))) void BinaryStripScalar(
    const StripQueries& queries, const PackedTrain& train, int block_begin, int block_end,
    float* dist, int stride) {
  for (int r = 0; r < queries.rows; ++r) {
    uint64_t q[4];
    std::memcpy(q, queries.binary[r], sizeof(q));  // 8 uint32 words as 4 uint64
    float* out = dist + r * stride;
    for (int j = block_begin; j < block_end; ++j) {
      uint64_t t[4];
      std::memcpy(t, &train.words[static_cast<size_t>(j) * kBinaryWords], sizeof(t));
      const int d = __builtin_popcountll(q[0] ^ t[0]) + __builtin_popcountll(q[1] ^ t[1]) +
                    __builtin_popcountll(q[2] ^ t[2]) + __builtin_popcountll(q[3] ^ t[3]);
      *out++ = static_cast<float>(d);
    }
  }
}

void FloatStripScalar(const StripQueries& queries, const PackedTrain& train, int block_begin,
                      int block_end, float* dist, int stride) {
  for (int r = 0; r < queries.rows; ++r) {
    const float* q = queries.values[r];
    float* out = dist + r * stride;
    for (int j = block_begin; j < block_end; ++j) {
      const float* t = &train.values[static_cast<size_t>(j) * kTFeatDescriptorDims];
      float partial[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      for (int k = 0; k < kTFeatDescriptorDims; k += 8) {
        for (int l = 0; l < 8; ++l) partial[l] += q[k + l] * t[k + l];
      }
      float dot = 0.f;
      for (float p : partial) dot += p;
      const float d2 = queries.norms[r] + train.norms[j] - 2.f * dot;
      *out++ = d2 > 0.f ? d2 : 0.f;
    }
  }
}

void ScanScalar(const float* dist, int count, int first_train, int query, LaneTop2* top,
                float* col_d, int32_t* col_q) {
  float d1 = top->d1[0], d2 = top->d2[0];
  int i1 = top->i1[0], i2 = top->i2[0];
  for (int k = 0; k < count; ++k) {
    const float d = dist[k];
    const int j = first_train + k;
    if (d < d1) {
      d2 = d1;
      i2 = i1;
      d1 = d;
      i1 = j;
    } else if (d < d2) {
      d2 = d;
      i2 = j;
    }
  }
  top->d1[0] = d1;
  top->d2[0] = d2;
  top->i1[0] = i1;
  top->i2[0] = i2;
  if (col_d == nullptr) return;
  for (int k = 0; k < count; ++k) {
    const int j = first_train + k;
    if (dist[k] < col_d[j]) {
      col_d[j] = dist[k];
      col_q[j] = query;
    }
  }
}

}  // namespace

void LaneTop2::Reset() {
  for (int l = 0; l < kMaxLanes; ++l) {
    d1[l] = d2[l] = kInf;
    i1[l] = i2[l] = -1;
  }
}

KnnMatch2 LaneTop2::Reduce(int lanes) const {
  int best_lane = 0;
  for (int l = 1; l < lanes; ++l) {
    if (Before(d1[l], i1[l], d1[best_lane], i1[best_lane])) best_lane = l;
  }
  KnnMatch2 m;
  if (i1[best_lane] < 0) return m;
  m.best = i1[best_lane];
  m.best_distance = d1[best_lane];
  m.second = i2[best_lane];
  m.second_distance = i2[best_lane] < 0 ? kInf : d2[best_lane];
  for (int l = 0; l < lanes; ++l) {
    if (l == best_lane) continue;
    if (Before(d1[l], i1[l], m.second_distance, m.second)) {
      m.second = i1[l];
      m.second_distance = d1[l];
    }
  }
  return m;
}

PackedTrain PackTrain(const Descriptors& train, int lanes) {
  CHECK(lanes >= 1 && lanes <= kMaxLanes);
  PackedTrain packed;
  packed.type = train.type;
  packed.lanes = lanes;
  packed.size = train.size();
  packed.num_blocks = (packed.size + lanes - 1) / lanes;
  const size_t padded = static_cast<size_t>(packed.padded());
  if (train.type == DescriptorType::kOrb) {
    packed.words.assign(padded * kBinaryWords, 0u);
    for (int j = 0; j < packed.size; ++j) {
      uint32_t w[kBinaryWords];
      std::memcpy(w, train.data.ptr<uint8_t>(j), sizeof(w));
      const size_t base = static_cast<size_t>(j / lanes) * kBinaryWords * lanes + j % lanes;
      for (int k = 0; k < kBinaryWords; ++k) packed.words[base + k * lanes] = w[k];
    }
    return packed;
  }
  packed.values.assign(padded * kTFeatDescriptorDims, 0.f);
  packed.norms.assign(padded, kInf);
  for (int j = 0; j < packed.size; ++j) {
    const float* v = train.data.ptr<float>(j);
    const size_t base = static_cast<size_t>(j / lanes) * kTFeatDescriptorDims * lanes + j % lanes;
    double norm = 0.0;
    for (int k = 0; k < kTFeatDescriptorDims; ++k) {
      packed.values[base + k * lanes] = v[k];
      norm += static_cast<double>(v[k]) * v[k];
    }
    packed.norms[j] = static_cast<float>(norm);
  }
  return packed;
}

KernelSet ScalarKernels() {
  KernelSet set;
  set.level = SimdLevel::kScalar;
  set.lanes = 1;
  set.binary_strip = BinaryStripScalar;
  set.float_strip = FloatStripScalar;
  set.scan = ScanScalar;
  return set;
}

}  // namespace dfslam::internal
