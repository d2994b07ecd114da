// Distances between single descriptors, for the SLAM searches (projection, BoW, epipolar...).
// Bulk matching of two whole sets goes through dfslam/feature/matcher.h instead.
//
//   ORB   (CV_8UC1, 32 bytes):   Hamming distance in bits, 0..256.
//   TFeat (CV_32FC1, 128 floats): Euclidean (L2) distance, 0..2 for unit vectors.
// The typed functions are the fast path; code that handles both types should dispatch once
// (e.g. with a template over OrbDistance / TFeatDistance) rather than per descriptor.
#ifndef DFSLAM_FEATURE_DISTANCE_H_
#define DFSLAM_FEATURE_DISTANCE_H_

#include <cstdint>

#include <opencv2/core.hpp>

#include "dfslam/feature/descriptors.h"

namespace dfslam {

// Hamming distance of two 256-bit descriptors (32 bytes each, any alignment). Uses the POPCNT
// instruction when the CPU has it (resolved once at load time).
int HammingDistance256(const uint8_t* a, const uint8_t* b);

// Euclidean distance of two 128-D float vectors.
float L2Distance128(const float* a, const float* b);
// Squared Euclidean distance (no square root; same order as L2Distance128).
float SquaredL2Distance128(const float* a, const float* b);

// Distance of two single-row descriptors of the same type: Hamming (as a float) for CV_8UC1
// rows of 32 bytes, L2 for CV_32FC1 rows of 128 floats. CHECK-fails on any other input.
float DescriptorDistance(const cv::Mat& a, const cv::Mat& b);

// Distance between row i of `a` and row j of `b` (same type; CHECKed).
float DescriptorDistance(const Descriptors& a, int i, const Descriptors& b, int j);

// Compile-time descriptor traits, for templates that must not branch per descriptor.
struct OrbDistance {
  using Element = uint8_t;
  using Value = int;
  static constexpr DescriptorType kType = DescriptorType::kOrb;
  static bool Accepts(DescriptorType type) { return IsBinaryDescriptor(type); }
  static Value Distance(const uint8_t* a, const uint8_t* b) { return HammingDistance256(a, b); }
};
struct TFeatDistance {
  using Element = float;
  using Value = float;
  static constexpr DescriptorType kType = DescriptorType::kTFeat;
  // Every float type (TFeat, onnx) has the same 128-wide unit rows.
  static bool Accepts(DescriptorType type) { return !IsBinaryDescriptor(type); }
  static Value Distance(const float* a, const float* b) { return L2Distance128(a, b); }
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DISTANCE_H_
