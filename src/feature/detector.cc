#include "dfslam/feature/detector.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/features2d.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "feature/quadtree.h"

namespace dfslam {
namespace {

constexpr int kFastRadius = 3;  // the segment test reads a circle of radius 3

// Half-width of the orientation disc on row offset v: the largest u with u^2 + v^2 <= r^2.
std::array<int, kOrientationRadius + 1> DiscHalfWidths() {
  std::array<int, kOrientationRadius + 1> umax{};
  for (int v = 0; v <= kOrientationRadius; ++v) {
    int u = 0;
    while ((u + 1) * (u + 1) + v * v <= kOrientationRadius * kOrientationRadius) ++u;
    umax[v] = u;
  }
  return umax;
}

// FAST corners of image(rect) with the threshold, shifted into image coordinates and appended.
void FastInRect(const cv::Mat& image, const cv::Rect& rect, int threshold,
                std::vector<cv::KeyPoint>* out) {
  std::vector<cv::KeyPoint> corners;
  cv::FAST(image(rect), corners, threshold, /*nonmaxSuppression=*/true);
  for (cv::KeyPoint& kp : corners) {
    kp.pt.x += rect.x;
    kp.pt.y += rect.y;
    out->push_back(kp);
  }
}

}  // namespace

std::vector<int> FeaturesPerLevel(int num_features, int num_levels, double scale_factor) {
  CHECK_GE(num_levels, 1);
  CHECK_GT(scale_factor, 1.0);
  std::vector<int> counts(num_levels, 0);
  const double f = 1.0 / scale_factor;
  double share = num_features * (1.0 - f) / (1.0 - std::pow(f, num_levels));
  int assigned = 0;
  for (int l = 0; l + 1 < num_levels; ++l) {
    counts[l] = std::min(static_cast<int>(std::lround(share)), num_features - assigned);
    assigned += counts[l];
    share *= f;
  }
  counts[num_levels - 1] = std::max(num_features - assigned, 0);
  return counts;
}

float IntensityCentroidAngle(const cv::Mat& image, cv::Point center) {
  static const std::array<int, kOrientationRadius + 1> kUmax = DiscHalfWidths();
  DCHECK(center.x >= kOrientationRadius && center.y >= kOrientationRadius &&
         center.x + kOrientationRadius < image.cols && center.y + kOrientationRadius < image.rows);
  const uint8_t* row = image.ptr<uint8_t>(center.y);
  int m10 = 0;
  int m01 = 0;
  for (int u = -kOrientationRadius; u <= kOrientationRadius; ++u) m10 += u * row[center.x + u];
  const size_t step = image.step1();
  for (int v = 1; v <= kOrientationRadius; ++v) {
    const uint8_t* below = row + v * step;
    const uint8_t* above = row - v * step;
    const int w = kUmax[v];
    int sum_diff = 0;  // sum of (below - above): the row pair's contribution to m01 over v
    for (int u = -w; u <= w; ++u) {
      const int b = below[center.x + u];
      const int a = above[center.x + u];
      m10 += u * (a + b);
      sum_diff += b - a;
    }
    m01 += v * sum_diff;
  }
  float angle = cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
  if (angle >= 360.f) angle -= 360.f;
  return angle;
}

KeypointDetector::KeypointDetector(const DetectorOptions& options) : options_(options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("detector." + why);
  features_per_level_ = FeaturesPerLevel(options.num_features, options.pyramid.num_levels,
                                         options.pyramid.scale_factor);
}

std::vector<cv::KeyPoint> KeypointDetector::DetectLevel(const cv::Mat& image, int count) const {
  const int margin = options_.edge_margin;
  // Corners may lie in [margin, size - margin); the segment test needs kFastRadius more.
  const cv::Rect area(margin, margin, image.cols - 2 * margin, image.rows - 2 * margin);
  if (count <= 0 || area.width < 1 || area.height < 1) return {};
  const cv::Rect search(area.x - kFastRadius, area.y - kFastRadius, area.width + 2 * kFastRadius,
                        area.height + 2 * kFastRadius);

  std::vector<cv::KeyPoint> corners;
  corners.reserve(4 * count);
  FastInRect(image, search, options_.initial_fast_threshold, &corners);

  // Grid of ~cell_size cells over `area`; empty cells get a second look at the low threshold.
  const int cols = std::max(1, area.width / options_.cell_size);
  const int rows = std::max(1, area.height / options_.cell_size);
  const int cell_w = (area.width + cols - 1) / cols;
  const int cell_h = (area.height + rows - 1) / rows;
  std::vector<char> occupied(cols * rows, 0);
  for (const cv::KeyPoint& kp : corners) {
    const int cx = std::min(static_cast<int>(kp.pt.x - area.x) / cell_w, cols - 1);
    const int cy = std::min(static_cast<int>(kp.pt.y - area.y) / cell_h, rows - 1);
    occupied[cy * cols + cx] = 1;
  }
  if (options_.min_fast_threshold < options_.initial_fast_threshold) {
    for (int cy = 0; cy < rows; ++cy) {
      for (int cx = 0; cx < cols; ++cx) {
        if (occupied[cy * cols + cx]) continue;
        const int x0 = area.x + cx * cell_w;
        const int y0 = area.y + cy * cell_h;
        const int x1 = std::min(x0 + cell_w, area.x + area.width);
        const int y1 = std::min(y0 + cell_h, area.y + area.height);
        if (x1 <= x0 || y1 <= y0) continue;
        const cv::Rect cell(x0 - kFastRadius, y0 - kFastRadius, x1 - x0 + 2 * kFastRadius,
                            y1 - y0 + 2 * kFastRadius);
        FastInRect(image, cell, options_.min_fast_threshold, &corners);
      }
    }
  }
  return internal::DistributeQuadtree(corners, cv::Rect2f(area), count);
}

std::vector<cv::KeyPoint> KeypointDetector::Detect(const ImagePyramid& pyramid) const {
  if (pyramid.num_levels() != options_.pyramid.num_levels) {
    throw InvalidArgument("KeypointDetector::Detect: the pyramid has " +
                          std::to_string(pyramid.num_levels()) + " levels, the detector expects " +
                          std::to_string(options_.pyramid.num_levels));
  }
  return DetectLevels(pyramid, 0, pyramid.num_levels());
}

std::vector<cv::KeyPoint> KeypointDetector::DetectLevels(const ImagePyramid& pyramid, int first,
                                                         int last) const {
  if (pyramid.num_levels() != options_.pyramid.num_levels || first < 0 || last < first ||
      last > pyramid.num_levels()) {
    throw InvalidArgument("KeypointDetector::DetectLevels: levels [" + std::to_string(first) +
                          ", " + std::to_string(last) + ") of a pyramid of " +
                          std::to_string(pyramid.num_levels()) + " levels, the detector expects " +
                          std::to_string(options_.pyramid.num_levels));
  }
  std::vector<cv::KeyPoint> keypoints;
  keypoints.reserve(options_.num_features);
  for (int l = first; l < last; ++l) {
    const cv::Mat& image = pyramid.level(l);
    const float scale = static_cast<float>(pyramid.ScaleOfLevel(l));
    for (cv::KeyPoint kp : DetectLevel(image, features_per_level_[l])) {
      const cv::Point center(cvRound(kp.pt.x), cvRound(kp.pt.y));
      kp.angle = IntensityCentroidAngle(image, center);
      kp.octave = l;
      kp.size = kOrbPatchSize * scale;
      kp.pt *= scale;
      keypoints.push_back(kp);
    }
  }
  return keypoints;
}

}  // namespace dfslam
