// Pre-rectification of raw stereo pairs with the LEFT.* / RIGHT.* block of a settings file
// (ORB-SLAM2's stereo_euroc does the same): cv::initUndistortRectifyMap once, cv::remap per pair.
// After rectification the pair is undistorted, row-aligned, and both images have the
// intrinsics of LEFT.P (which the settings loader checks against Camera.fx fy cx cy).
//
// Immutable after construction; Rectify may be called from several threads at once.
#ifndef DFSLAM_IO_STEREO_RECTIFIER_H_
#define DFSLAM_IO_STEREO_RECTIFIER_H_

#include <opencv2/core.hpp>

#include "dfslam/io/settings.h"

namespace dfslam {

class StereoRectifier {
 public:
  // Throws SettingsError (naming settings.source_path and LEFT.K) when the settings have no
  // rectification block.
  explicit StereoRectifier(const Settings& settings);
  explicit StereoRectifier(const StereoRectification& rectification);

  // Rectifies a raw pair (bilinear). Both images must have the size of LEFT/RIGHT.width/height
  // (InvalidArgument otherwise); any depth and channel count OpenCV can remap.
  void Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rectified,
               cv::Mat* right_rectified) const;

  const cv::Size& left_size() const { return left_size_; }
  const cv::Size& right_size() const { return right_size_; }

 private:
  cv::Size left_size_, right_size_;
  cv::Mat left_map1_, left_map2_, right_map1_, right_map2_;
};

}  // namespace dfslam

#endif  // DFSLAM_IO_STEREO_RECTIFIER_H_
