#include "dfslam/feature/detector.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/pyramid.h"
#include "dfslam/util/error.h"
#include "feature/feature_test_images.h"

namespace dfslam {
namespace {

using testing::MakeTexturedImage;
using testing::MakeUnevenImage;

// Fraction of the cells of a 10x10 grid over the image that hold at least one keypoint.
double GridCoverage(const std::vector<cv::KeyPoint>& keypoints, cv::Size size) {
  std::vector<char> occupied(100, 0);
  for (const cv::KeyPoint& kp : keypoints) {
    const int cx = std::clamp(static_cast<int>(kp.pt.x * 10 / size.width), 0, 9);
    const int cy = std::clamp(static_cast<int>(kp.pt.y * 10 / size.height), 0, 9);
    occupied[cy * 10 + cx] = 1;
  }
  return std::accumulate(occupied.begin(), occupied.end(), 0) / 100.0;
}

std::vector<cv::KeyPoint> Detect(const cv::Mat& image, const DetectorOptions& options = {}) {
  const ImagePyramid pyramid(image, options.pyramid);
  return KeypointDetector(options).Detect(pyramid);
}

TEST(FeaturesPerLevel, GeometricAndSumsToTotal) {
  const std::vector<int> counts = FeaturesPerLevel(1000, 8, 1.2);
  ASSERT_EQ(counts.size(), 8u);
  EXPECT_EQ(std::accumulate(counts.begin(), counts.end(), 0), 1000);
  // n0 = 1000 (1 - 1/1.2) / (1 - 1.2^-8) = 217.2
  EXPECT_EQ(counts[0], 217);
  for (int l = 1; l + 1 < 8; ++l) {
    EXPECT_NEAR(counts[l], counts[l - 1] / 1.2, 1.0) << "level " << l;
  }
  EXPECT_NEAR(counts[7], 217.2 * std::pow(1.2, -7), 2.0);
  for (int n : {1, 7, 500, 2000}) {
    const std::vector<int> c = FeaturesPerLevel(n, 8, 1.2);
    EXPECT_EQ(std::accumulate(c.begin(), c.end(), 0), n);
    for (int v : c) EXPECT_GE(v, 0);
  }
  EXPECT_EQ(FeaturesPerLevel(100, 1, 1.2), std::vector<int>{100});
}

TEST(KeypointDetector, CountsPerLevelFollowTheAllocation) {
  const cv::Mat image = MakeTexturedImage(640, 480, 1);
  DetectorOptions options;
  const std::vector<cv::KeyPoint> kps = Detect(image, options);
  const std::vector<int> share = FeaturesPerLevel(1000, 8, 1.2);
  std::vector<int> found(8, 0);
  for (const cv::KeyPoint& kp : kps) {
    ASSERT_GE(kp.octave, 0);
    ASSERT_LT(kp.octave, 8);
    ++found[kp.octave];
  }
  for (int l = 0; l < 8; ++l) {
    EXPECT_LE(found[l], share[l]) << "level " << l;
    EXPECT_GE(found[l], 0.95 * share[l]) << "level " << l;
  }
  EXPECT_GE(kps.size(), 980u);
}

TEST(KeypointDetector, KeypointAttributes) {
  const cv::Mat image = MakeTexturedImage(640, 480, 2);
  DetectorOptions options;
  const ImagePyramid pyramid(image, options.pyramid);
  const std::vector<cv::KeyPoint> kps = KeypointDetector(options).Detect(pyramid);
  ASSERT_FALSE(kps.empty());
  int previous_octave = 0;
  for (const cv::KeyPoint& kp : kps) {
    const double scale = pyramid.ScaleOfLevel(kp.octave);
    const cv::Mat& level = pyramid.level(kp.octave);
    const double x = kp.pt.x / scale, y = kp.pt.y / scale;
    // Level position is an integer pixel at least edge_margin inside the level.
    EXPECT_NEAR(x, std::round(x), 1e-3);
    EXPECT_NEAR(y, std::round(y), 1e-3);
    EXPECT_GE(std::round(x), options.edge_margin);
    EXPECT_GE(std::round(y), options.edge_margin);
    EXPECT_LT(std::round(x), level.cols - options.edge_margin);
    EXPECT_LT(std::round(y), level.rows - options.edge_margin);
    EXPECT_GE(kp.angle, 0.f);
    EXPECT_LT(kp.angle, 360.f);
    EXPECT_NEAR(kp.size, kOrbPatchSize * scale, 1e-3);
    EXPECT_GE(kp.response, options.min_fast_threshold);
    EXPECT_GE(kp.octave, previous_octave);  // grouped by level
    previous_octave = kp.octave;
  }
}

TEST(KeypointDetector, Deterministic) {
  const cv::Mat image = MakeTexturedImage(752, 480, 3);
  const std::vector<cv::KeyPoint> a = Detect(image);
  const std::vector<cv::KeyPoint> b = Detect(image.clone());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].pt, b[i].pt);
    EXPECT_EQ(a[i].angle, b[i].angle);
    EXPECT_EQ(a[i].octave, b[i].octave);
  }
}

TEST(KeypointDetector, SpreadsBetterThanPlainFast) {
  const cv::Mat image = MakeUnevenImage(640, 480, 4);
  DetectorOptions options;
  options.num_features = 500;
  options.pyramid.num_levels = 1;  // compare like with like: one level, 500 corners
  const std::vector<cv::KeyPoint> ours = Detect(image, options);
  ASSERT_EQ(ours.size(), 500u);

  std::vector<cv::KeyPoint> fast;
  cv::FAST(image, fast, options.initial_fast_threshold, true);
  ASSERT_GT(fast.size(), 500u);
  std::sort(fast.begin(), fast.end(),
            [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  fast.resize(500);

  const double ours_coverage = GridCoverage(ours, image.size());
  const double fast_coverage = GridCoverage(fast, image.size());
  RecordProperty("coverage_ours", std::to_string(ours_coverage));
  RecordProperty("coverage_fast", std::to_string(fast_coverage));
  EXPECT_GE(ours_coverage, 0.9);
  EXPECT_LE(fast_coverage, 0.7);
  EXPECT_GE(ours_coverage, fast_coverage + 0.25);
  // The grid-FAST fallback finds corners in the faint two thirds too.
  const auto right = std::count_if(ours.begin(), ours.end(),
                                   [&](const cv::KeyPoint& kp) { return kp.pt.x > 640 / 3 + 20; });
  EXPECT_GE(right, 250);
}

TEST(KeypointDetector, UniformImageGivesNothing) {
  for (int grey : {0, 128, 255}) {
    const cv::Mat image(480, 640, CV_8UC1, cv::Scalar(grey));
    EXPECT_TRUE(Detect(image).empty()) << grey;
  }
}

TEST(KeypointDetector, TinyImagesGiveNothing) {
  const cv::Mat image = MakeTexturedImage(40, 30, 5);
  EXPECT_TRUE(Detect(image).empty());
}

TEST(KeypointDetector, BadOptionsNameTheField) {
  auto message_of = [](const DetectorOptions& o) -> std::string {
    try {
      KeypointDetector detector(o);
    } catch (const SettingsError& e) {
      return e.what();
    }
    return "";
  };
  DetectorOptions o;
  o.num_features = 0;
  EXPECT_NE(message_of(o).find("detector.num_features"), std::string::npos) << message_of(o);
  o = {};
  o.min_fast_threshold = 30;
  EXPECT_NE(message_of(o).find("detector.min_fast_threshold"), std::string::npos);
  o = {};
  o.initial_fast_threshold = 0;
  EXPECT_NE(message_of(o).find("detector.initial_fast_threshold"), std::string::npos);
  o = {};
  o.cell_size = 2;
  EXPECT_NE(message_of(o).find("detector.cell_size"), std::string::npos);
  o = {};
  o.edge_margin = 10;
  EXPECT_NE(message_of(o).find("detector.edge_margin"), std::string::npos);
  o = {};
  o.pyramid.scale_factor = 1.0;
  EXPECT_NE(message_of(o).find("detector.pyramid.scale_factor"), std::string::npos);
  o = {};
  o.pyramid.num_levels = 0;
  EXPECT_NE(message_of(o).find("detector.pyramid.num_levels"), std::string::npos);
  EXPECT_EQ(message_of(DetectorOptions{}), "");
}

TEST(KeypointDetector, PyramidWithWrongLevelCountIsRejected) {
  const cv::Mat image = MakeTexturedImage(320, 240, 6);
  PyramidOptions p;
  p.num_levels = 4;
  const ImagePyramid pyramid(image, p);
  EXPECT_THROW(KeypointDetector(DetectorOptions{}).Detect(pyramid), InvalidArgument);
}

// Intensity centroid of a linear ramp points up the gradient.
TEST(IntensityCentroidAngle, RampDirections) {
  cv::Mat ramp(64, 64, CV_8UC1);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) ramp.at<uint8_t>(y, x) = static_cast<uint8_t>(60 + 2 * x);
  }
  EXPECT_NEAR(IntensityCentroidAngle(ramp, {32, 32}), 0.0, 0.5);
  cv::Mat rotated;
  cv::rotate(ramp, rotated, cv::ROTATE_90_CLOCKWISE);  // brighter towards +y
  EXPECT_NEAR(IntensityCentroidAngle(rotated, {31, 32}), 90.0, 0.5);
  cv::flip(ramp, rotated, 1);  // brighter towards -x
  EXPECT_NEAR(IntensityCentroidAngle(rotated, {31, 32}), 180.0, 0.5);
}

// Rotating the image by 90 degrees about its centre: the same corners come back (mapped), and
// their orientation grows by 90 degrees.
struct RotationCheck {
  int detected = 0, matched = 0, good = 0, level0 = 0, level0_good = 0;
};

RotationCheck CheckRotation(const cv::Mat& image) {
  cv::Mat rotated;
  cv::rotate(image, rotated, cv::ROTATE_90_CLOCKWISE);  // (x, y) -> (H - 1 - y, x)
  const std::vector<cv::KeyPoint> a = Detect(image);
  const std::vector<cv::KeyPoint> b = Detect(rotated);
  RotationCheck c;
  c.detected = static_cast<int>(a.size());
  for (const cv::KeyPoint& ka : a) {
    const cv::Point2f expected(image.rows - 1 - ka.pt.y, ka.pt.x);
    const double tolerance = 1.5 * std::pow(1.2, ka.octave);
    for (const cv::KeyPoint& kb : b) {
      if (kb.octave != ka.octave || cv::norm(kb.pt - expected) > tolerance) continue;
      ++c.matched;
      double diff = std::fmod(kb.angle - ka.angle - 90.0 + 720.0, 360.0);
      if (diff > 180.0) diff -= 360.0;
      c.good += std::abs(diff) < 5.0;
      if (ka.octave == 0) {
        ++c.level0;
        c.level0_good += std::abs(diff) < 1.0;
      }
      break;
    }
  }
  return c;
}

TEST(KeypointDetector, OrientationFollowsImageRotation) {
  const RotationCheck c = CheckRotation(MakeTexturedImage(480, 480, 7));
  RecordProperty("matched", c.matched);
  RecordProperty("good", c.good);
  RecordProperty("level0", c.level0);
  RecordProperty("level0_good", c.level0_good);
  EXPECT_GE(c.matched, 0.75 * c.detected);    // measured 848 of 1000
  EXPECT_GE(c.good, 0.97 * c.matched);        // measured all
  EXPECT_GE(c.level0_good, 0.98 * c.level0);  // level 0 is an exact rotation: error < 1 deg
}

// The same on a real photograph (Debian's opencv-doc examples), when installed.
TEST(KeypointDetector, OrientationFollowsRotationOnAPhoto) {
  const std::string path = "/usr/share/doc/opencv-doc/examples/data/building.jpg";
  const cv::Mat photo = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (photo.empty()) GTEST_SKIP() << path << " is not installed (package opencv-doc)";
  const int side = std::min(photo.cols, photo.rows);
  const RotationCheck c = CheckRotation(photo(cv::Rect(0, 0, side, side)).clone());
  RecordProperty("matched", c.matched);
  RecordProperty("good", c.good);
  EXPECT_GE(c.detected, 900);
  EXPECT_GE(c.matched, 0.6 * c.detected);
  EXPECT_GE(c.good, 0.95 * c.matched);
  EXPECT_GE(c.level0_good, 0.98 * c.level0);
}

}  // namespace
}  // namespace dfslam
