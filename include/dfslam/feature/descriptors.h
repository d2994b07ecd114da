// Descriptor storage shared by the feature, vocabulary and matching code.
//
// A frame's descriptors are one cv::Mat with a row per keypoint:
//   DescriptorType::kOrb   -> CV_8UC1,  32 columns (256 bits), compared by Hamming distance;
//   DescriptorType::kTFeat -> CV_32FC1, 128 columns (unit L2 norm), compared by L2 distance;
//   DescriptorType::kOnnx  -> CV_32FC1, 128 columns (unit L2 norm), compared by L2 distance: a
//     model of D < 128 outputs fills columns [0, D) and leaves the rest 0 (onnx_descriptor.h).
// Every float descriptor has kFloatDescriptorDims columns, so the compile-time sizes of the
// matching, vocabulary and map code serve any float model up to that dimension.
// The type travels with the data, and code dispatches on it once per frame (never per
// descriptor, never through a global flag).
#ifndef DFSLAM_FEATURE_DESCRIPTORS_H_
#define DFSLAM_FEATURE_DESCRIPTORS_H_

#include <opencv2/core.hpp>

#include "dfslam/util/types.h"

namespace dfslam {

constexpr int kOrbDescriptorBytes = 32;
constexpr int kTFeatDescriptorDims = 128;
constexpr int kFloatDescriptorDims = kTFeatDescriptorDims;  // row width of every float type

struct Descriptors {
  DescriptorType type = DescriptorType::kOrb;
  cv::Mat data;  // rows = keypoints; layout as documented above

  int size() const { return data.rows; }
  bool empty() const { return data.rows == 0; }
};

// The cv::Mat type and column count that `type` requires.
inline int DescriptorMatType(DescriptorType type) {
  return IsBinaryDescriptor(type) ? CV_8UC1 : CV_32FC1;
}
inline int DescriptorCols(DescriptorType type) {
  return IsBinaryDescriptor(type) ? kOrbDescriptorBytes : kFloatDescriptorDims;
}

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DESCRIPTORS_H_
