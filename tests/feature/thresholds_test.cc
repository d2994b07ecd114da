// The default matcher thresholds (DefaultMatcherThresholds, measured with
// dfslam_descriptor_distances, docs/features.md "Matching thresholds") against the descriptor
// they were measured on: on a generated textured image and a warped, photometrically changed
// copy with a known homography, the ORB defaults must accept most true correspondences and few
// false nearest neighbours. A change of the ORB pattern or of the defaults that breaks the
// measured relation fails here.
#include <gtest/gtest.h>

#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/orb.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/io/settings.h"
#include "dfslam/util/random.h"
#include "feature/feature_test_images.h"
#include "tools/dfslam_descriptor_distances.h"

namespace dfslam::descdist {
namespace {

// Measured on these three pairs with the learned rBRIEF pattern (old random G II pattern in
// brackets: it fails the two "false" bounds, its distances are much smaller overall):
constexpr double kMinStrictAccepted = 0.65;           // true corresp. <= strict: 0.727 (0.890)
constexpr double kMinStrictCorrectNnAccepted = 0.88;  // correct NN <= strict: 0.939 (0.995)
constexpr double kMinLooseAccepted = 0.90;            // true corresp. <= loose: 0.958 (0.978)
constexpr double kMaxStrictFalseAccepted = 0.55;      // nearest non-match <= strict: 0.390 (0.912)
constexpr double kMaxLooseArbitraryAccepted = 0.30;   // arbitrary non-match <= loose: 0.184 (0.710)
constexpr double kMinRatioCorrectKept = 0.60;         // correct NN passing the ratio: 0.672 (0.580)
constexpr double kMaxRatioWrongKept = 0.15;           // wrong NN passing the ratio: 0.084 (0.079)

DistanceSamples OrbSamplesOnTexturedPairs(int pairs) {
  DetectorOptions options;
  options.num_features = 1000;
  const KeypointDetector detector(options);
  std::unique_ptr<DescriptorComputer> orb = CreateOrbDescriptor();
  const WarpOptions warp;
  Random random(11);
  DistanceSamples samples;
  for (int k = 0; k < pairs; ++k) {
    const cv::Mat gray1 = dfslam::testing::MakeTexturedImage(640, 480, 100 + k);
    const cv::Matx33d h = RandomHomography(gray1.size(), warp, &random);
    const cv::Mat gray2 = WarpAndDegrade(gray1, h, warp, &random);
    const ImagePyramid p1(gray1, options.pyramid), p2(gray2, options.pyramid);
    const std::vector<cv::KeyPoint> k1 = detector.Detect(p1), k2 = detector.Detect(p2);
    const cv::Mat d1 = orb->Compute(p1, k1).data, d2 = orb->Compute(p2, k2).data;
    cv::Mat dist;
    cv::batchDistance(d1, d2, dist, CV_32S, cv::noArray(), cv::NORM_HAMMING);
    dist.convertTo(dist, CV_32F);
    CollectPair(k1, k2, dist, h, gray2.size(), &samples);
  }
  return samples;
}

TEST(MatcherThresholdsTest, OrbDefaultsAcceptTrueCorrespondencesAndRejectFalseOnes) {
  const DistanceSamples s = OrbSamplesOnTexturedPairs(3);
  ASSERT_GT(s.true_distance.size(), 600u) << "too few true correspondences to judge";
  const MatcherThresholds t = DefaultMatcherThresholds(DescriptorType::kOrb);
  EXPECT_GE(FractionAtMost(s.true_distance, t.strict), kMinStrictAccepted);
  EXPECT_GE(FractionAtMost(s.correct_nn, t.strict), kMinStrictCorrectNnAccepted);
  EXPECT_GE(FractionAtMost(s.true_distance, t.loose), kMinLooseAccepted);
  EXPECT_LE(FractionAtMost(s.nearest_false, t.strict), kMaxStrictFalseAccepted);
  EXPECT_LE(FractionAtMost(s.random_false, t.loose), kMaxLooseArbitraryAccepted);
  // The ratio test keeps most correct nearest neighbours and drops most wrong ones.
  EXPECT_GE(FractionBelow(s.ratio_correct, t.ratio), kMinRatioCorrectKept);
  EXPECT_LE(FractionBelow(s.ratio_wrong, t.ratio), kMaxRatioWrongKept);
}

TEST(MatcherThresholdsTest, StatisticsOfExactAnswers) {
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 50), 3.0);
  EXPECT_DOUBLE_EQ(Percentile({0, 10}, 25), 2.5);
  EXPECT_DOUBLE_EQ(FractionAtMost({1, 2, 3, 4}, 2), 0.5);
  EXPECT_DOUBLE_EQ(FractionBelow({1, 2, 3, 4}, 2), 0.25);
  // Two keypoints, identity homography: 0 <-> 0 true (distance 5), 1 is far away (distance 9).
  const std::vector<cv::KeyPoint> k1 = {cv::KeyPoint(100, 100, 31, 0, 0, 0)};
  const std::vector<cv::KeyPoint> k2 = {cv::KeyPoint(101, 100, 31, 0, 0, 1),
                                        cv::KeyPoint(300, 200, 31, 0, 0, 0)};
  const cv::Mat dist = (cv::Mat_<float>(1, 2) << 5.f, 9.f);
  DistanceSamples s;
  CollectPair(k1, k2, dist, cv::Matx33d::eye(), cv::Size(640, 480), &s);
  ASSERT_EQ(s.true_distance.size(), 1u);
  EXPECT_EQ(s.true_distance[0], 5.0);
  EXPECT_EQ(s.nearest_false[0], 9.0);
  ASSERT_EQ(s.random_false.size(), 1u);
  EXPECT_EQ(s.random_false[0], 9.0);
  ASSERT_EQ(s.ratio_correct.size(), 1u);
  EXPECT_NEAR(s.ratio_correct[0], 5.0 / 9.0, 1e-12);
  EXPECT_TRUE(s.ratio_wrong.empty());
  // Two octaves apart: not a true correspondence, but still the (correct) nearest neighbour.
  const std::vector<cv::KeyPoint> far_octave = {cv::KeyPoint(101, 100, 31, 0, 0, 2), k2[1]};
  DistanceSamples t;
  CollectPair(k1, far_octave, dist, cv::Matx33d::eye(), cv::Size(640, 480), &t);
  EXPECT_TRUE(t.true_distance.empty());
  EXPECT_EQ(t.correct_nn.size(), 1u);
}

}  // namespace
}  // namespace dfslam::descdist
