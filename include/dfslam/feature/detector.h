// Keypoint detector shared by every descriptor: ORB-SLAM's scheme, implemented here.
//
// Per pyramid level l:
//   1. FAST (cv::FAST as the segment test, non-maximum suppression) with
//      initial_fast_threshold over the level, bucketed into a grid of ~cell_size cells; cells
//      that got no corner are searched again with min_fast_threshold.
//   2. A quadtree over the level splits nodes (breadth first; the last round splits the most
//      populated nodes first) until there are as many nodes as the level's share of features,
//      and keeps the strongest corner of each node (then the strongest `share` of those).
//   3. The orientation of each kept corner is the intensity centroid of the disc of radius
//      kOrientationRadius around it (on the unsmoothed level).
// Shares are geometric: n_l proportional to (1 / scale_factor)^l, summing to num_features
// (FeaturesPerLevel). A level with fewer corners than its share keeps all of them.
//
// Keypoints are returned in level-0 pixels (level position times ScaleOfLevel(l)), grouped by
// level (0 first) and by decreasing response within a level, with octave = l,
// size = kOrbPatchSize * ScaleOfLevel(l), angle in degrees [0, 360), response = FAST score.
// The result is deterministic. Detect() is const and may run concurrently on different pyramids.
#ifndef DFSLAM_FEATURE_DETECTOR_H_
#define DFSLAM_FEATURE_DETECTOR_H_

#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/pyramid.h"

namespace dfslam {

constexpr int kOrientationRadius = 15;  // intensity-centroid disc radius, level pixels
constexpr int kOrbPatchSize = 31;       // nominal patch diameter, level pixels (KeyPoint::size)

// Level shares: round(n0 * f^l) with f = 1 / scale_factor and n0 = N (1 - f) / (1 - f^L) for
// l < L - 1; the last level gets the remainder (never negative). Sums to num_features.
std::vector<int> FeaturesPerLevel(int num_features, int num_levels, double scale_factor);

// Intensity-centroid angle in degrees [0, 360) of the disc of radius kOrientationRadius centred
// on pixel `center`, which must lie at least kOrientationRadius pixels inside `image` (CV_8UC1).
// The angle is atan2(m01, m10) with image y pointing down.
float IntensityCentroidAngle(const cv::Mat& image, cv::Point center);

class KeypointDetector {
 public:
  // Throws SettingsError (naming the field) for invalid options.
  explicit KeypointDetector(const DetectorOptions& options);

  // `pyramid` must have options.pyramid.num_levels levels (InvalidArgument otherwise).
  std::vector<cv::KeyPoint> Detect(const ImagePyramid& pyramid) const;
  // The keypoints of levels [first, last) only, in Detect's order and with its values: Detect is
  // DetectLevels(pyramid, 0, num_levels). For extractors that describe one part of the pyramid
  // while detecting the next (docs/features.md, "Detection overlapped with the network").
  std::vector<cv::KeyPoint> DetectLevels(const ImagePyramid& pyramid, int first, int last) const;

  const DetectorOptions& options() const { return options_; }
  const std::vector<int>& features_per_level() const { return features_per_level_; }

 private:
  // Corners of one level in level coordinates (orientation and octave not yet set).
  std::vector<cv::KeyPoint> DetectLevel(const cv::Mat& image, int count) const;

  DetectorOptions options_;
  std::vector<int> features_per_level_;
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_DETECTOR_H_
