#include "dfslam/feature/orb.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "dfslam/feature/detector.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam {
namespace {

// Padding of the smoothed level: a rotated pattern point is at most kOrbPatternRadius away.
constexpr int kPad = kOrbPatternRadius + 1;

// Pattern coordinates as floats, x1 y1 of every pair, then x2 y2 (laid out for the loop below).
struct FloatPattern {
  float x[2 * kOrbPatternPairs];
  float y[2 * kOrbPatternPairs];
  FloatPattern() {
    const auto& pattern = OrbPattern();
    for (int k = 0; k < kOrbPatternPairs; ++k) {
      x[2 * k] = pattern[k].x1;
      y[2 * k] = pattern[k].y1;
      x[2 * k + 1] = pattern[k].x2;
      y[2 * k + 1] = pattern[k].y2;
    }
  }
};

// One descriptor: `center` points at the keypoint's pixel of the padded smoothed level.
void DescribeOne(const FloatPattern& pattern, const uint8_t* center, int step, float angle_deg,
                 uint8_t* out) {
  const float angle = angle_deg * static_cast<float>(CV_PI / 180.0);
  const float c = std::cos(angle);
  const float s = std::sin(angle);
  int offsets[2 * kOrbPatternPairs];
  for (int i = 0; i < 2 * kOrbPatternPairs; ++i) {
    // Rotation (x right, y down): x' = x c - y s, y' = x s + y c.
    const int col = cvRound(pattern.x[i] * c - pattern.y[i] * s);
    const int row = cvRound(pattern.x[i] * s + pattern.y[i] * c);
    offsets[i] = row * step + col;
  }
  for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
    const int* o = offsets + 16 * byte;
    unsigned value = 0;
    for (int bit = 0; bit < 8; ++bit) {
      value |= static_cast<unsigned>(center[o[2 * bit]] < center[o[2 * bit + 1]]) << bit;
    }
    out[byte] = static_cast<uint8_t>(value);
  }
}

}  // namespace

Descriptors OrbDescriptorComputer::Compute(const ImagePyramid& pyramid,
                                           const std::vector<cv::KeyPoint>& keypoints) {
  static const FloatPattern kPattern;
  Descriptors result;
  result.type = DescriptorType::kOrb;
  result.data.create(static_cast<int>(keypoints.size()), kOrbDescriptorBytes, CV_8UC1);
  if (keypoints.empty()) return result;

  // Keypoint indices by level, so each level is smoothed once and only if used.
  std::vector<std::vector<int>> by_level(pyramid.num_levels());
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const int octave = keypoints[i].octave;
    if (octave < 0 || octave >= pyramid.num_levels()) {
      throw InvalidArgument("OrbDescriptorComputer: keypoint " + std::to_string(i) +
                            " has octave " + std::to_string(octave) + " but the pyramid has " +
                            std::to_string(pyramid.num_levels()) + " levels");
    }
    by_level[octave].push_back(static_cast<int>(i));
  }
  cv::Mat padded, smoothed;
  for (int l = 0; l < pyramid.num_levels(); ++l) {
    if (by_level[l].empty()) continue;
    const cv::Mat& level = pyramid.level(l);
    cv::copyMakeBorder(level, padded, kPad, kPad, kPad, kPad, cv::BORDER_REFLECT_101);
    cv::GaussianBlur(padded, smoothed, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
    const float inv_scale = static_cast<float>(1.0 / pyramid.ScaleOfLevel(l));
    const int step = static_cast<int>(smoothed.step1());
    for (int i : by_level[l]) {
      const cv::KeyPoint& kp = keypoints[i];
      const int x = std::clamp(cvRound(kp.pt.x * inv_scale), 0, level.cols - 1);
      const int y = std::clamp(cvRound(kp.pt.y * inv_scale), 0, level.rows - 1);
      const uint8_t* center = smoothed.ptr<uint8_t>(y + kPad) + x + kPad;
      DescribeOne(kPattern, center, step, kp.angle, result.data.ptr<uint8_t>(i));
    }
  }
  return result;
}

std::unique_ptr<DescriptorComputer> CreateOrbDescriptor() {
  return std::make_unique<OrbDescriptorComputer>();
}

}  // namespace dfslam
