#include "dfslam/map/frame_features.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam {

// Upper bound of FrameOptions::grid_cols / grid_rows.
constexpr int kMaxGridCells = 1024;

bool FrameOptions::Check(std::string* why) const {
  // The upper bound keeps a hostile map file from making each keyframe allocate gigabytes of
  // grid cells (a fuzz finding; ORB-SLAM2 uses 64 x 48).
  if (grid_cols < 1 || grid_rows < 1 || grid_cols > kMaxGridCells || grid_rows > kMaxGridCells) {
    if (why != nullptr) {
      *why = "grid_cols and grid_rows must be in 1.." + std::to_string(kMaxGridCells) + ", not " +
             std::to_string(grid_cols) + " x " + std::to_string(grid_rows);
    }
    return false;
  }
  return true;
}

namespace {

// floor(cell) as an int in [-1, limit]; NaN gives -1. (A NaN or out-of-range double cast to int
// is undefined: a query at a NaN or huge position, e.g. from a corrupt map file, finds nothing.)
int GridIndex(double cell, int limit) {
  const double f = std::floor(cell);
  if (!(f >= -1.0)) return -1;
  return f >= limit ? limit : static_cast<int>(f);
}

ImageBounds UndistortedBounds(const Camera& camera) {
  ImageBounds b;
  if (!camera.HasDistortion()) {
    b.max_x = camera.width;
    b.max_y = camera.height;
    return b;
  }
  const double w = camera.width, h = camera.height;
  const Eigen::Vector2d tl = camera.UndistortPixel({0.0, 0.0});
  const Eigen::Vector2d tr = camera.UndistortPixel({w, 0.0});
  const Eigen::Vector2d bl = camera.UndistortPixel({0.0, h});
  const Eigen::Vector2d br = camera.UndistortPixel({w, h});
  b.min_x = std::min(tl.x(), bl.x());
  b.max_x = std::max(tr.x(), br.x());
  b.min_y = std::min(tl.y(), tr.y());
  b.max_y = std::max(bl.y(), br.y());
  return b;
}

std::vector<double> MeasurementsOrNone(std::vector<double> values, size_t n, const char* name) {
  if (values.empty()) return std::vector<double>(n, -1.0);
  if (values.size() != n) {
    throw InvalidArgument(DescribeProblem("", name,
                                          "has " + std::to_string(values.size()) + " entries for " +
                                              std::to_string(n) + " keypoints"));
  }
  for (double& v : values) {
    if (!(v > 0.0) || !std::isfinite(v)) v = -1.0;
  }
  return values;
}

}  // namespace

FrameFeatures::FrameFeatures(const Features& features, const Camera& camera,
                             std::vector<double> level_scales, std::vector<double> right_x,
                             std::vector<double> depth, const FrameOptions& options)
    : camera_(camera),
      keypoints_(features.keypoints),
      descriptors_(features.descriptors),
      level_scales_(std::move(level_scales)) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument(DescribeProblem("", "FrameOptions", why));
  if (!camera.Check(&why)) throw InvalidArgument(DescribeProblem("", "Camera", why));
  if (level_scales_.empty()) {
    throw InvalidArgument(DescribeProblem("", "level_scales", "is empty"));
  }
  const size_t n = keypoints_.size();
  if (static_cast<size_t>(descriptors_.size()) != n) {
    throw InvalidArgument(DescribeProblem("", "descriptors",
                                          "have " + std::to_string(descriptors_.size()) +
                                              " rows for " + std::to_string(n) + " keypoints"));
  }
  depth_ = MeasurementsOrNone(std::move(depth), n, "depth");
  // A right coordinate exists exactly where the depth does; it may be negative (the virtual
  // right camera of a near RGB-D point), so it is copied, not filtered.
  if (right_x.empty()) right_x.assign(n, -1.0);
  if (right_x.size() != n) {
    throw InvalidArgument(DescribeProblem("", "right_x",
                                          "has " + std::to_string(right_x.size()) +
                                              " entries for " + std::to_string(n) + " keypoints"));
  }
  right_x_ = std::move(right_x);
  for (size_t i = 0; i < n; ++i) {
    if (depth_[i] < 0.0 || !std::isfinite(right_x_[i])) right_x_[i] = depth_[i] = -1.0;
  }
  scale_factor_ = level_scales_.size() > 1 ? level_scales_[1] : 1.0;
  log_scale_factor_ = std::log(scale_factor_);

  undistorted_ = keypoints_;
  const bool distorted = camera_.HasDistortion();
  for (size_t i = 0; i < n; ++i) {
    const int octave = keypoints_[i].octave;
    if (octave < 0 || octave >= num_levels()) {
      throw InvalidArgument(DescribeProblem("", "keypoints",
                                            "octave " + std::to_string(octave) + " outside the " +
                                                std::to_string(num_levels()) + " pyramid levels"));
    }
    if (distorted) {
      const Eigen::Vector2d u = camera_.UndistortPixel({keypoints_[i].pt.x, keypoints_[i].pt.y});
      undistorted_[i].pt = cv::Point2f(static_cast<float>(u.x()), static_cast<float>(u.y()));
    }
  }

  bounds_ = UndistortedBounds(camera_);
  grid_cols_ = options.grid_cols;
  grid_rows_ = options.grid_rows;
  cells_per_pixel_x_ = grid_cols_ / (bounds_.max_x - bounds_.min_x);
  cells_per_pixel_y_ = grid_rows_ / (bounds_.max_y - bounds_.min_y);
  grid_.assign(static_cast<size_t>(grid_cols_) * grid_rows_, {});
  for (size_t i = 0; i < n; ++i) {
    int col = 0, row = 0;
    if (CellOf(undistorted_[i], &col, &row)) {
      grid_[static_cast<size_t>(row) * grid_cols_ + col].push_back(static_cast<int>(i));
    }
  }
}

bool FrameFeatures::CellOf(const cv::KeyPoint& kp, int* col, int* row) const {
  const double cx = std::floor((kp.pt.x - bounds_.min_x) * cells_per_pixel_x_);
  const double cy = std::floor((kp.pt.y - bounds_.min_y) * cells_per_pixel_y_);
  // Written so that a NaN coordinate is outside too: casting it to int is undefined.
  if (!(cx >= 0 && cy >= 0 && cx < grid_cols_ && cy < grid_rows_)) return false;
  *col = static_cast<int>(cx);
  *row = static_cast<int>(cy);
  return true;
}

std::vector<int> FrameFeatures::FeaturesInArea(double x, double y, double r, int min_level,
                                               int max_level) const {
  std::vector<int> found;
  const int min_col = std::max(0, GridIndex((x - r - bounds_.min_x) * cells_per_pixel_x_, grid_cols_));
  const int max_col =
      std::min(grid_cols_ - 1, GridIndex((x + r - bounds_.min_x) * cells_per_pixel_x_, grid_cols_));
  const int min_row = std::max(0, GridIndex((y - r - bounds_.min_y) * cells_per_pixel_y_, grid_rows_));
  const int max_row =
      std::min(grid_rows_ - 1, GridIndex((y + r - bounds_.min_y) * cells_per_pixel_y_, grid_rows_));
  if (min_col > max_col || min_row > max_row) return found;
  for (int row = min_row; row <= max_row; ++row) {
    for (int col = min_col; col <= max_col; ++col) {
      for (int i : grid_[static_cast<size_t>(row) * grid_cols_ + col]) {
        const cv::KeyPoint& kp = undistorted_[i];
        if (min_level >= 0 && kp.octave < min_level) continue;
        if (max_level >= 0 && kp.octave > max_level) continue;
        if (std::abs(kp.pt.x - x) < r && std::abs(kp.pt.y - y) < r) found.push_back(i);
      }
    }
  }
  std::sort(found.begin(), found.end());
  return found;
}

std::optional<Eigen::Vector3d> FrameFeatures::UnprojectToCamera(int i) const {
  const double z = depth_[i];
  if (!(z > 0.0)) return std::nullopt;
  const cv::Point2f& p = undistorted_[i].pt;
  return camera_.Unproject(Eigen::Vector2d(p.x, p.y), z);
}

}  // namespace dfslam
