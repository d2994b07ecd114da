// The immutable per-image data of a Frame, shared (not copied) by the KeyFrame made from it:
// keypoints (distorted, as detected, and undistorted), stereo/depth measurements, descriptors,
// pyramid scales, undistorted image bounds and a grid of cells for fast area queries.
//
// One representation for every sensor: monocular keypoints have right_x = depth = -1; RGB-D and
// stereo keypoints with a valid measurement have depth > 0 and right_x = u - bf / depth (RGB-D:
// a virtual right camera). Test HasDepth(i), not the sign of right_x: the virtual right
// coordinate of a near RGB-D point can be negative (ORB-SLAM2 then wrongly treats the keypoint
// as monocular in places). Only the Frame factories (frame.h) differ by sensor.
//
// Thread safety: immutable after construction; any thread may call any method.
#ifndef DFSLAM_MAP_FRAME_FEATURES_H_
#define DFSLAM_MAP_FRAME_FEATURES_H_

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/geometry/camera.h"

namespace dfslam {

struct FrameOptions {
  int grid_cols = 64;  // grid cells across the undistorted image bounds (ORB-SLAM2 FRAME_GRID_COLS)
  int grid_rows = 48;  // grid cells down the undistorted image bounds (ORB-SLAM2 FRAME_GRID_ROWS)
  bool Check(std::string* why) const;
};

// Axis-aligned bounds of the undistorted image (undistorted pixels; max exclusive).
struct ImageBounds {
  double min_x = 0.0, max_x = 0.0, min_y = 0.0, max_y = 0.0;
  bool Contains(double x, double y) const {
    return x >= min_x && x < max_x && y >= min_y && y < max_y;
  }
};

class FrameFeatures {
 public:
  // `right_x` and `depth` must be empty (monocular: all -1) or have one entry per keypoint;
  // a depth <= 0 (or non-finite) means "no measurement" and sets both entries to -1.
  // `level_scales[l]` = scale_factor^l, as the extractor reports it; every keypoint octave must be
  // < level_scales.size(). Throws InvalidArgument for inconsistent sizes, an invalid camera or
  // invalid options.
  FrameFeatures(const Features& features, const Camera& camera, std::vector<double> level_scales,
                std::vector<double> right_x, std::vector<double> depth,
                const FrameOptions& options);

  int size() const { return static_cast<int>(keypoints_.size()); }
  const Camera& camera() const { return camera_; }
  // As detected (distorted sensor pixels, level-0 coordinates).
  const std::vector<cv::KeyPoint>& keypoints() const { return keypoints_; }
  // Same keypoints with undistorted pixel coordinates (octave, angle, size unchanged).
  const std::vector<cv::KeyPoint>& undistorted_keypoints() const { return undistorted_; }
  const cv::KeyPoint& undistorted(int i) const { return undistorted_[i]; }
  // Right-image x (undistorted pixels) and depth in metres; both -1 where there is no depth.
  double right_x(int i) const { return right_x_[i]; }
  double depth(int i) const { return depth_[i]; }
  bool HasDepth(int i) const { return depth_[i] > 0.0; }
  const std::vector<double>& right_xs() const { return right_x_; }
  const std::vector<double>& depths() const { return depth_; }
  const Descriptors& descriptors() const { return descriptors_; }
  DescriptorType descriptor_type() const { return descriptors_.type; }

  // Pyramid data: scale_factor^l, its square (ORB-SLAM2 mvLevelSigma2) and inverse square.
  int num_levels() const { return static_cast<int>(level_scales_.size()); }
  const std::vector<double>& level_scales() const { return level_scales_; }
  double LevelScale(int level) const { return level_scales_[level]; }
  double LevelSigma2(int level) const { return level_scales_[level] * level_scales_[level]; }
  double InvLevelSigma2(int level) const { return 1.0 / LevelSigma2(level); }
  // scale_factor (level_scales[1], or 1 with a single level) and its natural log.
  double scale_factor() const { return scale_factor_; }
  double log_scale_factor() const { return log_scale_factor_; }

  const ImageBounds& bounds() const { return bounds_; }
  int grid_cols() const { return grid_cols_; }
  int grid_rows() const { return grid_rows_; }

  // Indices (ascending) of the keypoints whose undistorted position lies in the square
  // |x' - x| < r, |y' - y| < r, with min_level <= octave <= max_level (a negative bound means
  // "no bound"), as ORB-SLAM2's GetFeaturesInArea.
  std::vector<int> FeaturesInArea(double x, double y, double r, int min_level = -1,
                                  int max_level = -1) const;

  // Point in the camera frame behind keypoint i at its depth; nullopt without depth.
  std::optional<Eigen::Vector3d> UnprojectToCamera(int i) const;

 private:
  bool CellOf(const cv::KeyPoint& kp, int* col, int* row) const;

  Camera camera_;
  std::vector<cv::KeyPoint> keypoints_;
  std::vector<cv::KeyPoint> undistorted_;
  std::vector<double> right_x_;
  std::vector<double> depth_;
  Descriptors descriptors_;
  std::vector<double> level_scales_;
  double scale_factor_ = 1.0;
  double log_scale_factor_ = 0.0;
  ImageBounds bounds_;
  int grid_cols_ = 0;
  int grid_rows_ = 0;
  double cells_per_pixel_x_ = 0.0;
  double cells_per_pixel_y_ = 0.0;
  std::vector<std::vector<int>> grid_;  // row-major cells, each ascending keypoint indices
};

}  // namespace dfslam

#endif  // DFSLAM_MAP_FRAME_FEATURES_H_
