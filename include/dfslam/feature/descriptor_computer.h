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
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_
