#include "dfslam/feature/distance.h"

#include <cmath>
#include <cstring>

#include "dfslam/util/logging.h"

namespace dfslam {

// Cloned for POPCNT and plain x86-64; the loader picks one (GNU ifunc) once per process.
__attribute__((target_clones("popcnt", "default"))) int HammingDistance256(const uint8_t* a,
                                                                           const uint8_t* b) {
  int distance = 0;
  for (int k = 0; k < 4; ++k) {
    uint64_t x, y;
    std::memcpy(&x, a + 8 * k, 8);
    std::memcpy(&y, b + 8 * k, 8);
    distance += __builtin_popcountll(x ^ y);
  }
  return distance;
}

float SquaredL2Distance128(const float* a, const float* b) {
  // Eight partial sums so the compiler can vectorise without reassociating.
  float partial[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (int k = 0; k < kTFeatDescriptorDims; k += 8) {
    for (int j = 0; j < 8; ++j) {
      const float d = a[k + j] - b[k + j];
      partial[j] += d * d;
    }
  }
  return ((partial[0] + partial[4]) + (partial[1] + partial[5])) +
         ((partial[2] + partial[6]) + (partial[3] + partial[7]));
}

float L2Distance128(const float* a, const float* b) {
  return std::sqrt(SquaredL2Distance128(a, b));
}

float DescriptorDistance(const cv::Mat& a, const cv::Mat& b) {
  CHECK_EQ(a.type(), b.type());
  CHECK(a.rows == 1 && b.rows == 1);
  if (a.type() == CV_8UC1) {
    CHECK(a.cols == kOrbDescriptorBytes && b.cols == kOrbDescriptorBytes);
    return static_cast<float>(HammingDistance256(a.ptr<uint8_t>(), b.ptr<uint8_t>()));
  }
  CHECK_EQ(a.type(), CV_32FC1);
  CHECK(a.cols == kTFeatDescriptorDims && b.cols == kTFeatDescriptorDims);
  return L2Distance128(a.ptr<float>(), b.ptr<float>());
}

float DescriptorDistance(const Descriptors& a, int i, const Descriptors& b, int j) {
  CHECK(a.type == b.type);
  DCHECK(i >= 0 && i < a.size() && j >= 0 && j < b.size());
  if (a.type == DescriptorType::kOrb) {
    return static_cast<float>(HammingDistance256(a.data.ptr<uint8_t>(i), b.data.ptr<uint8_t>(j)));
  }
  return L2Distance128(a.data.ptr<float>(i), b.data.ptr<float>(j));
}

}  // namespace dfslam
