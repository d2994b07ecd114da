// Compile-time descriptor descriptions for the vocabulary tree template, and the distance
// kernels it runs (runtime CPU dispatch: one binary runs everywhere, the fast path is chosen
// once per tree). Private to src/vocabulary/.
#ifndef DFSLAM_SRC_VOCABULARY_DESCRIPTOR_TRAITS_H_
#define DFSLAM_SRC_VOCABULARY_DESCRIPTOR_TRAITS_H_

#include <cstddef>
#include <cstdint>

#include "dfslam/feature/descriptors.h"
#include "dfslam/util/types.h"

namespace dfslam::vocabulary_internal {

// Element codes written to the file header.
constexpr uint32_t kElementUint8 = 0;
constexpr uint32_t kElementFloat32 = 1;

// 256-bit binary descriptor (ORB): Hamming distance, bitwise-majority centres (k-medians).
struct BinaryDescriptor256 {
  using Element = uint8_t;
  using Distance = uint32_t;  // Hamming distance, 0..256
  static constexpr DescriptorType kType = DescriptorType::kOrb;
  static constexpr int kLength = kOrbDescriptorBytes;  // elements per descriptor
  static constexpr size_t kBytes = kLength * sizeof(Element);
  static constexpr int kMatType = CV_8UC1;
  static constexpr uint32_t kElementCode = kElementUint8;
  // Index of the nearest of `count` contiguous centres (ties: lowest index) and its distance.
  using NearestFn = int (*)(const Element* query, const Element* centres, int count,
                            Distance* distance);
  static NearestFn SelectNearest();
  // The k-means++ seeding weight of a distance (DBoW2 uses the squared Hamming distance).
  static double SeedWeight(Distance d) { return static_cast<double>(d) * d; }
};

// 128-D float descriptor of unit length (TFeat): squared L2 distance, mean centres
// re-normalised to unit length (spherical k-means).
struct FloatDescriptor128 {
  using Element = float;
  using Distance = float;  // squared L2 distance
  static constexpr DescriptorType kType = DescriptorType::kTFeat;
  static constexpr int kLength = kTFeatDescriptorDims;
  static constexpr size_t kBytes = kLength * sizeof(Element);
  static constexpr int kMatType = CV_32FC1;
  static constexpr uint32_t kElementCode = kElementFloat32;
  using NearestFn = int (*)(const Element* query, const Element* centres, int count,
                            Distance* distance);
  static NearestFn SelectNearest();
  static double SeedWeight(Distance d) { return static_cast<double>(d); }
};

// Which kernel SelectNearest picked ("popcnt", "generic", "avx2+fma"), for logs and benchmarks.
const char* NearestKernelName(DescriptorType type);

}  // namespace dfslam::vocabulary_internal

#endif  // DFSLAM_SRC_VOCABULARY_DESCRIPTOR_TRAITS_H_
