// The descriptor half of feature extraction: given the pyramid and the detected keypoints,
// compute one descriptor per keypoint (same order). ORB and TFeat implement it.
#ifndef DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_
#define DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/pyramid.h"

namespace dfslam {

class DescriptorComputer {
 public:
  virtual ~DescriptorComputer() = default;
  virtual DescriptorType type() const = 0;
  // Must return exactly keypoints.size() rows.
  virtual Descriptors Compute(const ImagePyramid& pyramid,
                              const std::vector<cv::KeyPoint>& keypoints) = 0;
  // What computes the descriptors, for start-up logs and run summaries (e.g. "orb" or
  // "tfeat, native avx512 int8, 2 threads").
  virtual std::string Describe() const { return DescriptorTypeName(type()); }
  // A warning about how the options were honoured (e.g. a precision that fell back), "" if none.
  virtual std::string Warning() const { return ""; }
  // True when a keypoint's descriptor does not depend on which other keypoints are in the same
  // Compute call (so the keypoints may be described in parts, with byte-identical results) and a
  // call costs enough that describing the first pyramid level while the others are detected pays
  // (the native TFeat executors). Compute is still never called from two threads at once.
  virtual bool DescribeWhileDetecting() const { return false; }
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_
