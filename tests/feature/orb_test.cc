#include "dfslam/feature/orb.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <tuple>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/distance.h"
#include "dfslam/util/error.h"
#include "feature/feature_test_images.h"

namespace dfslam {
namespace {

using testing::MakeTexturedImage;

// The committed table is learned (rBRIEF, tools/dfslam_learn_orb_pattern.cc, docs/orb_pattern.md);
// GenerateBriefPattern (BRIEF G II) stays available as the random baseline. Its output must stay
// deterministic, and DFSLAM_PRINT_ORB_PATTERN=1 still prints it.
TEST(OrbPattern, GeneratorIsDeterministicAndDiffersFromTheLearnedTable) {
  const std::vector<BriefPair> generated =
      GenerateBriefPattern(kOrbPatternSeed, kOrbPatternPairs, kOrbPatternRadius);
  ASSERT_EQ(generated.size(), static_cast<size_t>(kOrbPatternPairs));
  if (const char* print = std::getenv("DFSLAM_PRINT_ORB_PATTERN"); print && *print == '1') {
    for (int i = 0; i < kOrbPatternPairs; ++i) {
      std::printf("%s{%d, %d, %d, %d},", i % 5 == 0 ? "\n    " : " ", generated[i].x1,
                  generated[i].y1, generated[i].x2, generated[i].y2);
    }
    std::printf("\n");
  }
  const std::vector<BriefPair> again =
      GenerateBriefPattern(kOrbPatternSeed, kOrbPatternPairs, kOrbPatternRadius);
  // The first pairs of the seed's G II pattern (the table committed before the learned one).
  EXPECT_EQ(std::make_tuple(generated[0].x1, generated[0].y1, generated[0].x2, generated[0].y2),
            std::make_tuple(7, -10, 11, 5));
  EXPECT_EQ(std::make_tuple(generated[1].x1, generated[1].y1, generated[1].x2, generated[1].y2),
            std::make_tuple(1, -9, -2, 5));
  const auto& table = OrbPattern();
  int same_as_table = 0;
  for (int i = 0; i < kOrbPatternPairs; ++i) {
    EXPECT_EQ(std::make_tuple(again[i].x1, again[i].y1, again[i].x2, again[i].y2),
              std::make_tuple(generated[i].x1, generated[i].y1, generated[i].x2, generated[i].y2))
        << "pair " << i;
    same_as_table += table[i].x1 == generated[i].x1 && table[i].y1 == generated[i].y1 &&
                     table[i].x2 == generated[i].x2 && table[i].y2 == generated[i].y2;
  }
  EXPECT_LT(same_as_table, 5);
}

TEST(OrbPattern, InsideTheDiscAndDistinctAndGeneratorGaussian) {
  const auto& table = OrbPattern();
  std::set<std::tuple<int, int, int, int>> seen;
  for (const BriefPair& p : table) {
    EXPECT_LE(p.x1 * p.x1 + p.y1 * p.y1, kOrbPatternRadius * kOrbPatternRadius);
    EXPECT_LE(p.x2 * p.x2 + p.y2 * p.y2, kOrbPatternRadius * kOrbPatternRadius);
    EXPECT_FALSE(p.x1 == p.x2 && p.y1 == p.y2);
    EXPECT_TRUE(seen.insert({p.x1, p.y1, p.x2, p.y2}).second);
    EXPECT_EQ(seen.count({p.x2, p.y2, p.x1, p.y1}), 0u);
  }
  // The G II generator: Gaussian statistics, and another seed gives another pattern.
  const std::vector<BriefPair> generated =
      GenerateBriefPattern(kOrbPatternSeed, kOrbPatternPairs, kOrbPatternRadius);
  double sum = 0.0, sum_sq = 0.0;
  for (const BriefPair& p : generated) {
    EXPECT_LE(p.x1 * p.x1 + p.y1 * p.y1, kOrbPatternRadius * kOrbPatternRadius);
    EXPECT_LE(p.x2 * p.x2 + p.y2 * p.y2, kOrbPatternRadius * kOrbPatternRadius);
    for (int v : {p.x1, p.y1, p.x2, p.y2}) {
      sum += v;
      sum_sq += v * v;
    }
  }
  const double n = 4.0 * kOrbPatternPairs;
  const double mean = sum / n;
  const double sigma = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.6);
  // sigma = 31 / 5 = 6.2, slightly less after rejecting the tails outside the disc.
  EXPECT_NEAR(sigma, 6.0, 0.5);
  const std::vector<BriefPair> other = GenerateBriefPattern(kOrbPatternSeed + 1, 256, 15);
  int same = 0;
  for (int i = 0; i < 256; ++i) {
    same += other[i].x1 == generated[i].x1 && other[i].y1 == generated[i].y1 &&
            other[i].x2 == generated[i].x2 && other[i].y2 == generated[i].y2;
  }
  EXPECT_LT(same, 5);
}

struct Extracted {
  std::vector<cv::KeyPoint> keypoints;
  Descriptors descriptors;
};

Extracted DetectAndDescribe(const cv::Mat& image) {
  DetectorOptions options;
  const ImagePyramid pyramid(image, options.pyramid);
  Extracted e;
  e.keypoints = KeypointDetector(options).Detect(pyramid);
  e.descriptors = OrbDescriptorComputer().Compute(pyramid, e.keypoints);
  return e;
}

TEST(OrbDescriptor, LayoutAndDeterminism) {
  const cv::Mat image = MakeTexturedImage(640, 480, 11);
  const Extracted a = DetectAndDescribe(image);
  const Extracted b = DetectAndDescribe(image.clone());
  EXPECT_EQ(a.descriptors.type, DescriptorType::kOrb);
  ASSERT_EQ(a.descriptors.size(), static_cast<int>(a.keypoints.size()));
  EXPECT_EQ(a.descriptors.data.type(), CV_8UC1);
  EXPECT_EQ(a.descriptors.data.cols, kOrbDescriptorBytes);
  EXPECT_EQ(cv::norm(a.descriptors.data, b.descriptors.data, cv::NORM_HAMMING), 0.0);
  // Steered G II tests are biased (the centroid direction makes "x2 > x1" tests favour one
  // answer; ORB's learned pattern avoids that), so only a weak balance is asserted: no stuck
  // bit, and most bits set in 20..80% of the descriptors (measured: 90 of 256 outside).
  int unbalanced = 0, stuck = 0;
  for (int bit = 0; bit < 256; ++bit) {
    int ones = 0;
    for (int i = 0; i < a.descriptors.size(); ++i) {
      ones += (a.descriptors.data.at<uint8_t>(i, bit / 8) >> (bit % 8)) & 1;
    }
    const double f = static_cast<double>(ones) / a.descriptors.size();
    unbalanced += f < 0.2 || f > 0.8;
    stuck += f < 0.02 || f > 0.98;
  }
  EXPECT_LE(unbalanced, 120);
  EXPECT_EQ(stuck, 0);
}

// The same corners on the image rotated by 90 degrees: steering makes the descriptors nearly
// equal, while descriptors of different corners are ~128 bits apart.
TEST(OrbDescriptor, RotationInvariant) {
  const cv::Mat image = MakeTexturedImage(480, 480, 12);
  cv::Mat rotated;
  cv::rotate(image, rotated, cv::ROTATE_90_CLOCKWISE);
  const Extracted a = DetectAndDescribe(image);
  const Extracted b = DetectAndDescribe(rotated);
  std::vector<int> same, random;
  for (size_t i = 0; i < a.keypoints.size(); ++i) {
    const cv::KeyPoint& ka = a.keypoints[i];
    const cv::Point2f expected(image.rows - 1 - ka.pt.y, ka.pt.x);
    for (size_t j = 0; j < b.keypoints.size(); ++j) {
      const cv::KeyPoint& kb = b.keypoints[j];
      if (kb.octave != ka.octave || cv::norm(kb.pt - expected) > 1.5 * std::pow(1.2, ka.octave)) {
        continue;
      }
      same.push_back(HammingDistance256(a.descriptors.data.ptr<uint8_t>(i),
                                        b.descriptors.data.ptr<uint8_t>(j)));
      break;
    }
    const size_t other = (i * 7919 + 13) % b.keypoints.size();
    random.push_back(HammingDistance256(a.descriptors.data.ptr<uint8_t>(i),
                                        b.descriptors.data.ptr<uint8_t>(other)));
  }
  ASSERT_GE(same.size(), 500u);
  std::sort(same.begin(), same.end());
  std::sort(random.begin(), random.end());
  const int same_median = same[same.size() / 2];
  const int same_p90 = same[same.size() * 9 / 10];
  const int random_median = random[random.size() / 2];
  const int random_p05 = random[random.size() / 20];
  RecordProperty("same_median", same_median);
  RecordProperty("same_p90", same_p90);
  RecordProperty("random_median", random_median);
  RecordProperty("random_p05", random_p05);
  // Measured: same 0 / 1 (level 0 is an exact rotation), random 85 / p05 46.
  EXPECT_LE(same_median, 10);
  EXPECT_LE(same_p90, 30);
  EXPECT_GE(random_median, 75);
  EXPECT_LE(random_median, 140);
  EXPECT_GE(random_p05, 35);
}

TEST(OrbDescriptor, KeypointsAtTheBorderAndEmptyInput) {
  const cv::Mat image = MakeTexturedImage(200, 150, 13);
  const ImagePyramid pyramid(image, PyramidOptions{});
  std::vector<cv::KeyPoint> kps = {cv::KeyPoint(0.f, 0.f, 31.f, 45.f, 1.f, 0),
                                   cv::KeyPoint(199.f, 149.f, 31.f, 300.f, 1.f, 0),
                                   cv::KeyPoint(150.f, 100.f, 37.f, 10.f, 1.f, 1)};
  OrbDescriptorComputer orb;
  const Descriptors d = orb.Compute(pyramid, kps);
  EXPECT_EQ(d.size(), 3);
  EXPECT_EQ(orb.Compute(pyramid, {}).size(), 0);
  EXPECT_EQ(orb.Compute(pyramid, {}).data.cols, kOrbDescriptorBytes);
  kps[2].octave = 8;
  EXPECT_THROW(orb.Compute(pyramid, kps), InvalidArgument);
}

}  // namespace
}  // namespace dfslam
