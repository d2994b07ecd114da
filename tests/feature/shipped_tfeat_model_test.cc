// Regression test of the SHIPPED TFeat model (models/tfeat.onnx, trained by
// scripts/train_tfeat.py; models/README.md): on image pairs with a known homography it must
// match FAST keypoints far better than ORB on the very same keypoints.
//
// The pairs are made here: a procedural dead-leaves texture (always available) and an OpenCV
// sample photograph that is not in the training list (skipped when opencv-doc is absent), each
// warped by a known homography (rotation, scale, perspective) plus mild noise. graf and
// HPatches are kept for the benchmark (dfslam_descbench) and are not used here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/matcher.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

// Floors, set well below what the shipped model measures (models/README.md) and well above ORB.
// Measured with the shipped model (sha256 def3c623..., session 4): dead leaves 280/393 correct
// (ORB 219/381), aero3 284/390 (ORB 237/402); its predecessor (74033b41...) got 272 and 281, the
// plain-recipe model 195 and 174.
constexpr int kDeadLeavesMinCorrect = 245;
constexpr double kDeadLeavesMinPrecision = 0.6;
constexpr int kPhotoMinCorrect = 255;
constexpr double kPhotoMinPrecision = 0.62;
constexpr double kMinRatioOverOrb = 1.1;  // TFeat correct matches >= 1.1 x ORB's

// The shipped model; DFSLAM_TEST_TFEAT_MODEL overrides it (to check a candidate model).
std::string ShippedModel() {
  const char* override_path = std::getenv("DFSLAM_TEST_TFEAT_MODEL");
  if (override_path != nullptr && *override_path != '\0') return override_path;
  return std::string(DFSLAM_SOURCE_DIR) + "/models/tfeat.onnx";
}

// Dead leaves (discs and rotated rectangles, radii ~1/r^3) with soft edges and fine noise:
// the scale-invariant statistics of natural images, without any file.
cv::Mat DeadLeaves(int width, int height, uint64_t seed) {
  Random rng(seed);
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 6000; ++i) {
    const double u = rng.Uniform(0.0, 1.0);
    const double rmin = 2.0, rmax = 60.0;  // inverse CDF of p(r) ~ r^-3 on [rmin, rmax]
    const double r = 1.0 / std::sqrt(1.0 / (rmin * rmin) - u * (1.0 / (rmin * rmin) - 1.0 / (rmax * rmax)));
    // One draw per declarator, in the order GCC evaluated them as arguments of one call (right
    // to left; clang goes left to right, which drew another image).
    const double cy = rng.Uniform(-rmax, height + rmax), cx = rng.Uniform(-rmax, width + rmax);
    const cv::Point2f c(static_cast<float>(cx), static_cast<float>(cy));
    const cv::Scalar grey(rng.UniformInt(20, 235));
    if (rng.Uniform() < 0.6) {
      cv::circle(image, c, static_cast<int>(r), grey, cv::FILLED, cv::LINE_AA);
    } else {
      const double angle = rng.Uniform(0, 180), aspect = rng.Uniform(0.5, 2.0);
      const cv::RotatedRect box(c, cv::Size2f(float(2 * r), float(r * aspect)),
                                static_cast<float>(angle));
      cv::Point2f corners[4];
      box.points(corners);
      std::vector<cv::Point> poly(corners, corners + 4);
      cv::fillConvexPoly(image, poly, grey, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 0.8);
  return image;
}

// The view: rotation, scale and perspective about the centre.
cv::Matx33d TestHomography(cv::Size size) {
  const double a = 15.0 * CV_PI / 180.0, s = 0.9;
  const double cx = size.width / 2.0, cy = size.height / 2.0;
  const cv::Matx33d similarity(s * std::cos(a), -s * std::sin(a), 0, s * std::sin(a),
                               s * std::cos(a), 0, 0, 0, 1);
  const cv::Matx33d to_centre(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  const cv::Matx33d back(1, 0, cx + 10, 0, 1, cy - 6, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, 1.4e-3, 5e-4, 1);  // strong tilt
  return back * perspective * similarity * to_centre;
}

// The second image: warped (anti-aliased for the minification), then a camera-like change:
// lower contrast and brighter, slightly defocused, noisy.
cv::Mat Warp(const cv::Mat& image, const cv::Matx33d& h, uint64_t seed) {
  cv::Mat smooth, out;
  cv::GaussianBlur(image, smooth, cv::Size(0, 0), 0.7);
  cv::warpPerspective(smooth, out, cv::Mat(h), image.size(), cv::INTER_LINEAR);
  cv::GaussianBlur(out, out, cv::Size(0, 0), 0.8);
  cv::Mat value;
  out.convertTo(value, CV_32F, 0.75, 40.0);
  cv::Mat noise(out.size(), CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3.0);
  value += noise;
  value.convertTo(out, CV_8U);
  return out;
}

struct MatchScore {
  int matches = 0;
  int correct = 0;  // reprojection error below 3 pixels
  double precision() const { return matches > 0 ? double(correct) / matches : 0.0; }
};

// Mutual nearest neighbours (no ratio test), judged by the true homography.
MatchScore Score(const Features& a, const Features& b, const cv::Matx33d& b_from_a) {
  MatcherOptions options;
  options.ratio = 1.0f;
  options.mutual = true;
  MatchScore score;
  for (const cv::DMatch& m : MatchDescriptors(a.descriptors, b.descriptors, options)) {
    const cv::Point2f& p = a.keypoints[m.queryIdx].pt;
    const cv::Vec3d q = b_from_a * cv::Vec3d(p.x, p.y, 1.0);
    const cv::Point2f& r = b.keypoints[m.trainIdx].pt;
    ++score.matches;
    if (std::hypot(q[0] / q[2] - r.x, q[1] / q[2] - r.y) < 3.0) ++score.correct;
  }
  return score;
}

struct PairResult {
  MatchScore orb;
  MatchScore tfeat;
};

PairResult MatchPair(const cv::Mat& first, const cv::Mat& second, const cv::Matx33d& h) {
  FeatureExtractorOptions options;
  options.tfeat.executor = TFeatExecutor::kNative;
  options.detector.num_features = 1000;
  options.descriptor = DescriptorType::kOrb;
  auto orb = FeatureExtractor::Create(options);
  options.descriptor = DescriptorType::kTFeat;
  options.tfeat.model_path = ShippedModel();
  options.tfeat.num_threads = 2;
  auto tfeat = FeatureExtractor::Create(options);
  const Features orb1 = orb->Extract(first), orb2 = orb->Extract(second);
  const Features tf1 = tfeat->Extract(first), tf2 = tfeat->Extract(second);
  // Same detector: the descriptors are compared on exactly the same keypoints.
  EXPECT_EQ(orb1.keypoints.size(), tf1.keypoints.size());
  EXPECT_EQ(orb2.keypoints.size(), tf2.keypoints.size());
  return {Score(orb1, orb2, h), Score(tf1, tf2, h)};
}

TEST(ShippedTFeatModel, LoadsAndBothExecutorsAgree) {
  ASSERT_TRUE(std::filesystem::exists(ShippedModel())) << ShippedModel();
  TFeatOptions options;
  options.model_path = ShippedModel();
  options.executor = TFeatExecutor::kNative;
  TFeatSelfCheck check;
  auto network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
  ASSERT_NE(network, nullptr);
  EXPECT_TRUE(check.ran);
  EXPECT_TRUE(check.passed) << "max abs diff " << check.max_abs_diff;
  EXPECT_LT(check.max_abs_diff, kTFeatSelfCheckTolerance);
}

TEST(ShippedTFeatModel, BeatsOrbOnWarpedDeadLeaves) {
  const cv::Mat first = DeadLeaves(640, 480, 7);
  const cv::Matx33d h = TestHomography(first.size());
  const PairResult r = MatchPair(first, Warp(first, h, 8), h);
  RecordProperty("orb_correct", r.orb.correct);
  RecordProperty("tfeat_correct", r.tfeat.correct);
  std::printf("dead leaves: ORB %d/%d correct, TFeat %d/%d correct\n", r.orb.correct,
              r.orb.matches, r.tfeat.correct, r.tfeat.matches);
  EXPECT_GE(r.tfeat.correct, kDeadLeavesMinCorrect);
  EXPECT_GE(r.tfeat.precision(), kDeadLeavesMinPrecision);
  EXPECT_GE(r.tfeat.correct, kMinRatioOverOrb * r.orb.correct);
}

TEST(ShippedTFeatModel, BeatsOrbOnWarpedPhotograph) {
  // aero3 is not in scripts/training_images.txt (only its partner aero1 is, a different view
  // of the same city).
  const std::string path = "/usr/share/doc/opencv-doc/examples/data/aero3.jpg";
  const cv::Mat first = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (first.empty()) GTEST_SKIP() << path << " not found (Debian package opencv-doc)";
  const cv::Matx33d h = TestHomography(first.size());
  const PairResult r = MatchPair(first, Warp(first, h, 9), h);
  std::printf("aero3: ORB %d/%d correct, TFeat %d/%d correct\n", r.orb.correct, r.orb.matches,
              r.tfeat.correct, r.tfeat.matches);
  EXPECT_GE(r.tfeat.correct, kPhotoMinCorrect);
  EXPECT_GE(r.tfeat.precision(), kPhotoMinPrecision);
  EXPECT_GE(r.tfeat.correct, kMinRatioOverOrb * r.orb.correct);
}

}  // namespace
}  // namespace dfslam
