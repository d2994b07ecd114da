// The metrics of dfslam_descbench (tools/dfslam_descbench.h) on pairs with exact answers, and
// its readers of the HPatches and OpenCV-sample layouts.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "testing/test_support.h"
#include "tools/dfslam_descbench.h"

namespace dfslam::descbench {
namespace {

using ::testing::HasSubstr;

// 200 keypoints in a 400 x 300 image 1 and their images under h in image 2; descriptors equal
// for corresponding points (first `correct` of them at the true position, the rest 10 px off),
// plus `extra` unmatched keypoints in image 2 with far-away descriptors.
struct Synthetic {
  ImagePair pair;
  DescribedImage a, b;
};

Synthetic MakeSynthetic(int correct, int wrong, int extra) {
  Synthetic s;
  s.pair.gray1 = cv::Mat(300, 400, CV_8UC1, cv::Scalar(0));
  s.pair.gray2 = cv::Mat(300, 400, CV_8UC1, cv::Scalar(0));
  s.pair.h_2_from_1 = cv::Matx33d(0.9, 0.05, 20, -0.04, 0.95, 10, 1e-5, 2e-5, 1.0);
  Random random(4);
  const int n = correct + wrong;
  s.a.descriptors = cv::Mat(n, 8, CV_32F);
  s.b.descriptors = cv::Mat(n + extra, 8, CV_32F);
  for (int i = 0; i < n; ++i) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another scene).
    const double y = random.Uniform(30, 270), x = random.Uniform(30, 370);
    const cv::Point2d p(x, y);
    cv::Point2d q = Apply(s.pair.h_2_from_1, p);
    if (i >= correct) q.x += 10.0;
    s.a.keypoints.emplace_back(cv::Point2f(p), 31.0f);
    s.b.keypoints.emplace_back(cv::Point2f(q), 31.0f);
    for (int k = 0; k < 8; ++k) {
      const float v = static_cast<float>(random.Uniform(0, 1));
      s.a.descriptors.at<float>(i, k) = v;
      s.b.descriptors.at<float>(i, k) = v;
    }
  }
  for (int i = n; i < n + extra; ++i) {
    const double y = random.Uniform(0, 300), x = random.Uniform(0, 400);
    s.b.keypoints.emplace_back(cv::Point2f(x, y), 31.0f);
    for (int k = 0; k < 8; ++k) s.b.descriptors.at<float>(i, k) = 100.0f + i;
  }
  s.a.norm = s.b.norm = cv::NORM_L2;
  return s;
}

TEST(DescbenchTest, CountsCorrectMatchesAndEstimatesTheHomography) {
  const Synthetic s = MakeSynthetic(150, 50, 30);
  const PairMetrics m = Evaluate(s.pair, s.a, s.b);
  EXPECT_EQ(m.keypoints1, 200);
  EXPECT_EQ(m.keypoints2, 230);
  EXPECT_EQ(m.matches, 200);
  EXPECT_EQ(m.correct, 150);
  EXPECT_DOUBLE_EQ(m.precision, 0.75);
  // All 200 image-1 points map inside image 2, and at least 200 image-2 points map back inside.
  EXPECT_EQ(m.overlap, 200);
  EXPECT_DOUBLE_EQ(m.matching_score, 0.75);
  EXPECT_TRUE(m.homography_ok);
  EXPECT_LT(m.corner_error, 0.05);  // RANSAC rejects the 10 px outliers, inliers are exact
  EXPECT_LT(m.oracle_corner_error, 1e-3);  // the correct matches are exact (float positions)
}

TEST(DescbenchTest, ReportsErrorAndKeypointSizeOfTheCorrectMatches) {
  Synthetic s = MakeSynthetic(150, 50, 30);
  for (int i = 0; i < 150; ++i) {
    s.b.keypoints[i].pt.x += 1.5f;                          // still correct (< 3 px)
    s.a.keypoints[i].size = i < 75 ? 31.0f * 1.44f : 31.0f;  // levels 2 and 0
    s.b.keypoints[i].size = 31.0f * 1.2f;                     // level 1
  }
  s.a.keypoints[160].size = 500.0f;  // a wrong match: must not count
  const PairMetrics m = Evaluate(s.pair, s.a, s.b);
  EXPECT_EQ(m.correct, 150);
  EXPECT_NEAR(m.correct_error, 1.5, 1e-3);
  EXPECT_NEAR(m.correct_size1, 31.0 * 1.22, 1e-3);
  EXPECT_NEAR(m.correct_size2, 31.0 * 1.2, 1e-3);
  // The correct matches are the truth shifted by 1.5 px in x: so is their least-squares fit.
  EXPECT_NEAR(m.oracle_corner_error, 1.5, 1e-3);
  const Summary summary = Summarise({m});
  EXPECT_DOUBLE_EQ(summary.oracle_homography_accuracy[0], 0.0);  // not under 1 px
  EXPECT_DOUBLE_EQ(summary.oracle_homography_accuracy[1], 1.0);  // under 3 px

  const PairMetrics none = Evaluate(MakeSynthetic(0, 100, 0).pair, MakeSynthetic(0, 100, 0).a,
                                    MakeSynthetic(0, 100, 0).b);
  EXPECT_EQ(none.correct, 0);
  EXPECT_TRUE(std::isnan(none.correct_error));
  EXPECT_TRUE(std::isnan(none.correct_size1));
  EXPECT_TRUE(std::isnan(none.oracle_corner_error));
  EXPECT_DOUBLE_EQ(Summarise({none}).oracle_homography_accuracy[3], 0.0);  // NaN: a failure
}

TEST(DescbenchTest, RecordsEveryMatchWithItsErrorAndRansacVerdict) {
  Synthetic s = MakeSynthetic(150, 50, 30);
  s.a.keypoints[7].octave = 3;
  s.b.keypoints[7].octave = 2;
  std::vector<MatchRecord> records(5);  // stale content must be replaced
  const PairMetrics m = Evaluate(s.pair, s.a, s.b, &records);
  ASSERT_EQ(records.size(), 200u);
  int correct = 0, inliers = 0, correct_inliers = 0, hits = 0;
  for (const MatchRecord& r : records) {
    const double error = cv::norm(Apply(s.pair.h_2_from_1, r.p1) - cv::Point2d(r.p2));
    EXPECT_NEAR(r.error, error, 1e-9);
    EXPECT_FLOAT_EQ(r.distance, 0.0f);  // corresponding descriptors are equal
    correct += r.error < kCorrectThresholdPx;
    inliers += r.inlier;
    correct_inliers += r.inlier && r.error < kCorrectThresholdPx;
    if (r.p1 == s.a.keypoints[7].pt) {
      ++hits;
      EXPECT_EQ(r.octave1, 3);
      EXPECT_EQ(r.octave2, 2);
    }
  }
  EXPECT_EQ(hits, 1);
  EXPECT_EQ(correct, m.correct);
  EXPECT_EQ(inliers, m.inliers);
  EXPECT_EQ(correct_inliers, 150);  // the 10 px outliers are not RANSAC inliers
  EXPECT_EQ(inliers, 150);
  EXPECT_EQ(m.wrong_inliers, 0);
}

TEST(DescbenchTest, MostlyWrongMatchesFailTheHomography) {
  const Synthetic s = MakeSynthetic(3, 100, 0);
  std::vector<MatchRecord> records;
  const PairMetrics m = Evaluate(s.pair, s.a, s.b, &records);
  EXPECT_EQ(m.correct, 3);
  EXPECT_NEAR(m.precision, 3.0 / 103, 1e-12);
  // 100 points consistently 10 px off: RANSAC finds that (wrong) homography.
  EXPECT_FALSE(m.homography_ok);
  EXPECT_GT(m.corner_error, 5.0);
  EXPECT_EQ(m.wrong_inliers, 100);  // the consistent 10-px set is what RANSAC keeps
  // Here the RANSAC verdict and correctness disagree on every match: the 3 correct ones are
  // RANSAC outliers, the 100 wrong ones its inliers.
  ASSERT_EQ(records.size(), 103u);
  for (const MatchRecord& r : records) EXPECT_NE(r.inlier, r.error < kCorrectThresholdPx);
  const Summary summary =
      Summarise({m, Evaluate(s.pair, MakeSynthetic(150, 50, 30).a, MakeSynthetic(150, 50, 30).b)});
  EXPECT_EQ(summary.pairs, 2);
  EXPECT_DOUBLE_EQ(summary.homography_rate, 0.5);
  EXPECT_NEAR(summary.correct, (3 + 150) / 2.0, 1e-12);
}

TEST(DescbenchTest, HomographyAccuracyAtSeveralThresholds) {
  // Corner errors 0.5, 2, 4, 8 px and one pair without an estimate: the shares under 1, 3, 5,
  // 10 px are 1/5, 2/5, 3/5, 4/5; the 5-px share equals the "H ok" rate.
  std::vector<PairMetrics> metrics(5);
  const double errors[5] = {0.5, 2.0, 4.0, 8.0, std::numeric_limits<double>::infinity()};
  for (int i = 0; i < 5; ++i) {
    metrics[i].corner_error = errors[i];
    metrics[i].homography_ok = errors[i] < kHomographyCornerErrorPx;
  }
  const Summary s = Summarise(metrics);
  ASSERT_EQ(kNumHomographyAccuracyThresholds, 4);
  EXPECT_DOUBLE_EQ(kHomographyAccuracyThresholdsPx[2], kHomographyCornerErrorPx);
  EXPECT_NEAR(s.homography_accuracy[0], 0.2, 1e-12);
  EXPECT_NEAR(s.homography_accuracy[1], 0.4, 1e-12);
  EXPECT_NEAR(s.homography_accuracy[2], 0.6, 1e-12);
  EXPECT_NEAR(s.homography_accuracy[3], 0.8, 1e-12);
  EXPECT_NEAR(s.homography_accuracy[2], s.homography_rate, 1e-12);
  EXPECT_DOUBLE_EQ(s.median_corner_error, 4.0);
}

TEST(DescbenchTest, SignTestPValueIsTheExactBinomialTail) {
  EXPECT_DOUBLE_EQ(SignTestPValue(0, 0), 1.0);  // no discordant pair: no evidence
  EXPECT_DOUBLE_EQ(SignTestPValue(3, 3), 1.0);
  EXPECT_DOUBLE_EQ(SignTestPValue(1, 0), 1.0);   // 2 * 1/2
  EXPECT_NEAR(SignTestPValue(5, 0), 0.0625, 1e-12);             // 2 / 2^5
  EXPECT_NEAR(SignTestPValue(1, 3), 0.625, 1e-12);              // 2 * 5/16
  EXPECT_NEAR(SignTestPValue(9, 1), 22.0 / 1024.0, 1e-12);      // 2 * (1 + 10) / 2^10
  EXPECT_NEAR(SignTestPValue(1, 9), SignTestPValue(9, 1), 1e-15);  // two-sided: symmetric
  // Large counts stay finite and positive (log-space terms): 2 * 2^-2000 underflows to 0, but
  // 600 : 400 must be tiny and 1010 : 990 must not be.
  EXPECT_GT(SignTestPValue(600, 400), 0.0);
  EXPECT_LT(SignTestPValue(600, 400), 1e-9);
  EXPECT_GT(SignTestPValue(1010, 990), 0.5);
  EXPECT_LE(SignTestPValue(1010, 990), 1.0);
}

TEST(DescbenchTest, PairedComparisonCountsThePairsOnlyOneDescriptorGetsRight) {
  // Six pairs, corner errors of A and B (inf: no estimate). At 1 px A only wins pair 0; at
  // 3 px A wins pair 1 (pair 0 is a tie), B pair 3; at 5 px A wins 1 and 4, B wins 3; at 10 px B
  // wins 3 and pairs 4 and 5 are ties. Pair 5 sits exactly on the 5-px threshold for A, which
  // fails it as Summarise does (strict <), while B's 4.99 px passes.
  const double inf = std::numeric_limits<double>::infinity();
  const double a_err[6] = {0.5, 2.0, 0.8, 20.0, 4.0, 5.0};
  const double b_err[6] = {1.5, 6.0, 0.9, 2.5, 9.0, 4.99};
  std::vector<PairMetrics> a(6), b(6);
  for (int i = 0; i < 6; ++i) {
    a[i].corner_error = a_err[i];
    b[i].corner_error = b_err[i];
  }
  PairedComparison c = ComparePaired(a, b);
  const int only_a[4] = {1, 1, 2, 0}, only_b[4] = {0, 1, 2, 1};
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(c.only_a[t], only_a[t]) << "threshold " << t;
    EXPECT_EQ(c.only_b[t], only_b[t]) << "threshold " << t;
    EXPECT_NEAR(c.p_value[t], SignTestPValue(only_a[t], only_b[t]), 1e-15);
  }
  // The same rule as the H@t shares: A is within 5 px on pairs 0, 1, 2, 4 (4 of 6).
  EXPECT_NEAR(Summarise(a).homography_accuracy[2], 4.0 / 6.0, 1e-12);
  // Swapping A and B swaps the counts; a missing estimate counts as a failure.
  a[2].corner_error = inf;
  c = ComparePaired(b, a);
  EXPECT_EQ(c.only_a[0], 1);  // pair 2: B 0.9 px, A none
  EXPECT_EQ(c.only_b[0], 1);  // pair 0
  EXPECT_EQ(c.only_a[1], 2);  // pairs 2 and 3
  EXPECT_EQ(c.only_b[1], 1);  // pair 1
}

TEST(DescbenchTest, ReadsHPatchesLayout) {
  testing::TempDir dir;
  const std::string seq = dir.File("v_test");
  std::filesystem::create_directories(seq);
  for (int k = 1; k <= 3; ++k) {
    cv::imwrite(seq + "/" + std::to_string(k) + ".ppm",
                cv::Mat(40, 50, CV_8UC3, cv::Scalar(10 * k, 20, 30)));
  }
  testing::WriteTextFile(seq + "/H_1_2", "1 0 5\n0 1 -3\n0 0 1\n");
  testing::WriteTextFile(seq + "/H_1_3", "2 0 0 0 2 0 0 0 1");
  const std::vector<ImagePair> pairs = LoadHPatches(dir.path());
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].name, "v_test 1-2");
  EXPECT_EQ(pairs[1].name, "v_test 1-3");
  EXPECT_EQ(pairs[0].gray2.type(), CV_8UC1);
  EXPECT_DOUBLE_EQ(pairs[0].h_2_from_1(0, 2), 5.0);
  EXPECT_DOUBLE_EQ(pairs[1].h_2_from_1(1, 1), 2.0);
  // The same from the sequence folder itself (with a trailing slash).
  EXPECT_EQ(LoadHPatches(seq + "/")[1].name, "v_test 1-3");

  testing::WriteTextFile(seq + "/H_1_3", "2 0 0 0 2 0 0 0");
  try {
    LoadHPatches(seq);
    FAIL() << "expected DatasetError";
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr("H_1_3"));
  }
  EXPECT_THROW(LoadHPatches(dir.File("missing")), DatasetError);
}

TEST(DescbenchTest, ReadsOpenCvGrafSample) {
  const std::string dir = "/usr/share/doc/opencv-doc/examples/data";
  if (!std::filesystem::exists(dir + "/H1to3p.xml")) {
    GTEST_SKIP() << "opencv-doc sample data not installed (" << dir << ")";
  }
  const ImagePair pair = LoadGrafPair(dir);
  EXPECT_EQ(pair.gray1.type(), CV_8UC1);
  EXPECT_FALSE(pair.gray2.empty());
  EXPECT_NEAR(pair.h_2_from_1(0, 0), 0.76285898, 1e-7);
  EXPECT_NEAR(pair.h_2_from_1(1, 2), -76.999973, 1e-5);
}

}  // namespace
}  // namespace dfslam::descbench
