// Image pyramid shared by the keypoint detector and every descriptor.
//
// Level 0 is the input image; level l is the input resized by 1 / scale_factor^l (area
// interpolation). Keypoints are always expressed in level-0 pixel coordinates; a keypoint of
// octave l lies at (x, y) / ScaleOfLevel(l) in level l.
#ifndef DFSLAM_FEATURE_PYRAMID_H_
#define DFSLAM_FEATURE_PYRAMID_H_

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace dfslam {

struct PyramidOptions {
  int num_levels = 8;         // ORBextractor.nLevels
  double scale_factor = 1.2;  // ORBextractor.scaleFactor, > 1
  bool Check(std::string* why) const;
};

class ImagePyramid {
 public:
  ImagePyramid() = default;
  // `gray` must be a non-empty CV_8UC1 image; throws InvalidArgument otherwise.
  ImagePyramid(const cv::Mat& gray, const PyramidOptions& options);

  int num_levels() const { return static_cast<int>(levels_.size()); }
  const cv::Mat& level(int l) const { return levels_[l]; }
  double scale_factor() const { return options_.scale_factor; }
  // scale_factor^l: level-0 pixels per level-l pixel.
  double ScaleOfLevel(int l) const { return scales_[l]; }
  const std::vector<double>& scales() const { return scales_; }

 private:
  PyramidOptions options_;
  std::vector<cv::Mat> levels_;
  std::vector<double> scales_;
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_PYRAMID_H_
