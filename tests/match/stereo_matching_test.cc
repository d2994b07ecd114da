// Stereo matching on a synthetic rectified pair: a procedural texture seen by the right camera
// shifted by a known disparity per band of rows. Both images are made the same way (cubic
// upsampling x4, an integer shift at that resolution, area downsampling), so the true disparity
// is exact to 1/4 px steps and neither image is interpolated differently from the other.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/match/searches.h"
#include "dfslam/synth/texture.h"
#include "match/match_scene.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr int kUpsample = 4;
// Bands of rows [k * 160, (k + 1) * 160) with these disparities (multiples of 1/4 px).
constexpr double kBandDisparity[3] = {12.25, 24.75, 40.5};
constexpr int kBandRows = kHeight / 3;

double TrueDisparity(double y) {
  return kBandDisparity[std::min(2, std::max(0, static_cast<int>(y) / kBandRows))];
}

struct StereoPair {
  cv::Mat left, right;
};

StereoPair MakePair() {
  synth::ProceduralTextureOptions options;
  options.width = kWidth + 64;
  options.height = kHeight;
  options.contrast = 0.25f;
  options.small_leaf_contrast = 0.6f;
  options.noise_amplitude = 0.05f;
  const cv::Mat texture = synth::MakeProceduralTextureImage(options, 11);
  cv::Mat big;
  cv::resize(texture, big, cv::Size(), kUpsample, kUpsample, cv::INTER_CUBIC);
  StereoPair pair;
  const cv::Rect left_rect(0, 0, kWidth * kUpsample, kHeight * kUpsample);
  cv::resize(big(left_rect), pair.left, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_AREA);
  // right(x, y) = left(x + d, y): the right camera sees every point d pixels further left.
  cv::Mat right_big(kHeight * kUpsample, kWidth * kUpsample, big.type());
  for (int band = 0; band < 3; ++band) {
    const int shift = static_cast<int>(std::lround(kBandDisparity[band] * kUpsample));
    const cv::Rect rows(0, band * kBandRows * kUpsample, kWidth * kUpsample, kBandRows * kUpsample);
    big(rows + cv::Point(shift, 0)).copyTo(right_big(rows));
  }
  cv::resize(right_big, pair.right, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_AREA);
  return pair;
}

Camera StereoCamera() {
  Camera c = match_testing::SceneCamera();
  c.bf = 40.0;  // baseline 8 cm at fx 500
  return c;
}

struct Errors {
  std::vector<double> disparity;         // |estimated - true| (level-0 px)
  std::vector<double> level_disparity;   // the same in pixels of the keypoint's level
  std::vector<double> level0_disparity;  // keypoints of level 0 only
  std::vector<double> depth;             // |estimated - true| / true
  int evaluated = 0;                     // left keypoints away from band borders
};

// Errors of the matched left keypoints at least `margin` pixels (times the level scale) away
// from a band border, where the SAD window sees one disparity only.
Errors Evaluate(const Features& left, const StereoMatches& m, const Camera& camera,
                const std::vector<double>& scales) {
  Errors e;
  for (size_t i = 0; i < left.keypoints.size(); ++i) {
    const cv::KeyPoint& kp = left.keypoints[i];
    const double margin = (6.0 + 2.0) * scales[kp.octave];
    const double in_band = std::fmod(kp.pt.y, static_cast<double>(kBandRows));
    if (in_band < margin || in_band > kBandRows - margin) continue;
    ++e.evaluated;
    if (m.right_x[i] < 0.0) continue;
    const double d_true = TrueDisparity(kp.pt.y);
    const double error = std::abs(kp.pt.x - m.right_x[i] - d_true);
    e.disparity.push_back(error);
    e.level_disparity.push_back(error / scales[kp.octave]);
    if (kp.octave == 0) e.level0_disparity.push_back(error);
    e.depth.push_back(std::abs(m.depth[i] - camera.bf / d_true) / (camera.bf / d_true));
  }
  return e;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 1e9;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

class StereoMatchingTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(StereoMatchingTest, SubPixelDisparityAndDepth) {
  FeatureExtractorOptions options;
  options.descriptor = GetParam();
  if (GetParam() == DescriptorType::kTFeat) {
    options.tfeat.model_path = testing::SourceDir() + "/models/tfeat.onnx";
    if (!std::ifstream(options.tfeat.model_path).good()) {
      GTEST_SKIP() << "no TFeat model at " << options.tfeat.model_path;
    }
    options.tfeat.num_threads = 1;
  }
  const StereoPair pair = MakePair();
  auto extractor = FeatureExtractor::Create(options);
  const Features left = extractor->Extract(pair.left);
  const Features right = extractor->Extract(pair.right);
  ASSERT_GT(left.keypoints.size(), 500u);
  const ImagePyramid left_pyramid(pair.left, options.detector.pyramid);
  const ImagePyramid right_pyramid(pair.right, options.detector.pyramid);
  const Camera camera = StereoCamera();
  const SearchThresholds thresholds = match_testing::DefaultThresholds(GetParam());

  const StereoMatches m =
      ComputeStereoMatches(left, left_pyramid, right, right_pyramid, camera, thresholds);
  ASSERT_EQ(m.right_x.size(), left.keypoints.size());
  ASSERT_EQ(m.depth.size(), left.keypoints.size());
  int with_depth = 0;
  for (size_t i = 0; i < m.depth.size(); ++i) {
    EXPECT_EQ(m.right_x[i] < 0.0, m.depth[i] < 0.0);
    with_depth += m.depth[i] > 0.0;
  }
  EXPECT_EQ(with_depth, m.num_matches);

  const Errors e = Evaluate(left, m, camera, extractor->level_scales());
  const double matched = static_cast<double>(e.disparity.size()) / e.evaluated;
  const double median = Quantile(e.disparity, 0.5);
  const double p90 = Quantile(e.disparity, 0.9);
  const double level_median = Quantile(e.level_disparity, 0.5);
  const double level_p90 = Quantile(e.level_disparity, 0.9);
  const double level0_median = Quantile(e.level0_disparity, 0.5);
  const double depth_median = Quantile(e.depth, 0.5);
  const double depth_p90 = Quantile(e.depth, 0.9);
  RecordProperty("keypoints", std::to_string(left.keypoints.size()));
  RecordProperty("matched_fraction", std::to_string(matched));
  RecordProperty("disparity_error_median_px", std::to_string(median));
  RecordProperty("disparity_error_p90_px", std::to_string(p90));
  RecordProperty("level_disparity_error_median", std::to_string(level_median));
  RecordProperty("level_disparity_error_p90", std::to_string(level_p90));
  RecordProperty("level0_disparity_error_median_px", std::to_string(level0_median));
  RecordProperty("depth_rel_error_median", std::to_string(depth_median));
  RecordProperty("depth_rel_error_p90", std::to_string(depth_p90));
  EXPECT_GE(matched, 0.5);
  // SAD + parabola has a pixel-locking bias of ~0.1 px of the keypoint's level (ORB-SLAM2's
  // method); errors scale with the level (measured: level-0 median 0.12 px, all levels 0.20 px).
  EXPECT_LT(level0_median, 0.15);
  EXPECT_LT(level_median, 0.17);
  EXPECT_LT(level_p90, 0.45);
  EXPECT_LT(median, 0.25);
  EXPECT_LT(p90, 0.8);
  EXPECT_LT(depth_median, 0.012);
  EXPECT_LT(depth_p90, 0.045);
  int gross = 0;  // wrong correspondences (off by more than 2 px)
  for (double d : e.disparity) gross += d > 2.0;
  EXPECT_LE(gross, 0.02 * e.disparity.size());

  // The outlier gate: with factor 1 about half the matches (SAD >= median) go; with a huge one
  // none.
  StereoMatchOptions no_gate;
  no_gate.outlier_factor = 1e9;
  StereoMatchOptions median_gate;
  median_gate.outlier_factor = 1.0;
  const int all =
      ComputeStereoMatches(left, left_pyramid, right, right_pyramid, camera, thresholds, no_gate)
          .num_matches;
  const int half = ComputeStereoMatches(left, left_pyramid, right, right_pyramid, camera,
                                        thresholds, median_gate)
                       .num_matches;
  RecordProperty("matches_default_gate", std::to_string(m.num_matches));
  RecordProperty("matches_without_gate", std::to_string(all));
  EXPECT_GE(all, m.num_matches);
  EXPECT_NEAR(half, 0.5 * all, 0.05 * all);
}

TEST(StereoMatchingLimitsTest, MinimumDepthLimitsDisparity) {
  // With minimum depth = 10 baselines the largest disparity is fx / 10 = 50 px ... 40.5 passes;
  // with 20 baselines (25 px) the 40.5 px band is lost and the others stay.
  const StereoPair pair = MakePair();
  FeatureExtractorOptions options;
  auto extractor = FeatureExtractor::Create(options);
  const Features left = extractor->Extract(pair.left);
  const Features right = extractor->Extract(pair.right);
  const ImagePyramid lp(pair.left, options.detector.pyramid);
  const ImagePyramid rp(pair.right, options.detector.pyramid);
  const SearchThresholds th = match_testing::DefaultThresholds(DescriptorType::kOrb);
  StereoMatchOptions o;
  o.min_depth_baselines = 20.0;
  const StereoMatches m = ComputeStereoMatches(left, lp, right, rp, StereoCamera(), th, o);
  int far_band = 0, near_bands = 0;
  for (size_t i = 0; i < left.keypoints.size(); ++i) {
    if (m.depth[i] < 0.0) continue;
    const double d = left.keypoints[i].pt.x - m.right_x[i];
    EXPECT_LT(d, 25.0);
    (TrueDisparity(left.keypoints[i].pt.y) > 30.0 ? far_band : near_bands) += 1;
  }
  EXPECT_GT(near_bands, 100);
  EXPECT_LT(far_band, 0.05 * near_bands);
}

INSTANTIATE_TEST_SUITE_P(BothDescriptors, StereoMatchingTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam
