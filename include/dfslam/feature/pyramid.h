// Image pyramid shared by the keypoint detector and every descriptor.
//
// Level 0 is the input image (shared, not copied); level l has the size of the input divided by
// scale_factor^l (rounded) and is resized from level l-1 with bilinear interpolation (each step
// shrinks by only scale_factor, ~1.2, so bilinear does not alias; ORB-SLAM does the same).
// Keypoints are always expressed in level-0 pixel coordinates; a keypoint of octave l lies at
// (x, y) / ScaleOfLevel(l) in level l.
//
// Immutable after construction: any thread may read it.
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
  // `gray` must be a non-empty CV_8UC1 image; throws InvalidArgument otherwise, and
  // SettingsError for invalid options. Levels never shrink below 1x1 pixel.
  ImagePyramid(const cv::Mat& gray, const PyramidOptions& options);

  // Scales scale_factor^l for l = 0..num_levels-1 (what ScaleOfLevel returns).
  static std::vector<double> LevelScales(const PyramidOptions& options);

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
