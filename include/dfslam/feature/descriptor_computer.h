// The descriptor half of feature extraction: given the pyramid and the detected keypoints,
// compute one descriptor per keypoint (same order). ORB and TFeat implement it.
#ifndef DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_
#define DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_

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
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DESCRIPTOR_COMPUTER_H_
