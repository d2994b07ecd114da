// Quality of the learned ORB pattern (rBRIEF, docs/orb_pattern.md): descriptors of unrelated
// corners must be ~128 bits apart and almost every bit balanced. The random G II pattern that
// was committed before fails both (measured on this image: see the comments below), so a
// regression to a random or badly learned table fails here.
#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/distance.h"
#include "dfslam/feature/orb.h"
#include "feature/feature_test_images.h"

namespace dfslam {
namespace {

struct PatternQuality {
  int median_unrelated = 0;  // median Hamming distance of keypoints > 32 px apart
  int unbalanced = 0;        // bits set in < 20% or > 80% of the descriptors
  int keypoints = 0;
};

PatternQuality MeasureOnTexturedImage(uint64_t seed) {
  const cv::Mat image = testing::MakeTexturedImage(640, 480, seed);
  DetectorOptions options;
  const ImagePyramid pyramid(image, options.pyramid);
  const std::vector<cv::KeyPoint> kps = KeypointDetector(options).Detect(pyramid);
  const Descriptors d = OrbDescriptorComputer().Compute(pyramid, kps);
  PatternQuality q;
  q.keypoints = d.size();
  std::vector<int> distances;
  for (int i = 0; i < d.size(); ++i) {
    for (int j = i + 1; j < d.size(); ++j) {
      if (cv::norm(kps[i].pt - kps[j].pt) <= 32.0) continue;
      distances.push_back(
          HammingDistance256(d.data.ptr<uint8_t>(i), d.data.ptr<uint8_t>(j)));
    }
  }
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  q.median_unrelated = distances[distances.size() / 2];
  for (int bit = 0; bit < 256; ++bit) {
    int ones = 0;
    for (int i = 0; i < d.size(); ++i) ones += (d.data.at<uint8_t>(i, bit / 8) >> (bit % 8)) & 1;
    const double f = static_cast<double>(ones) / d.size();
    q.unbalanced += f < 0.2 || f > 0.8;
  }
  return q;
}

TEST(OrbLearnedPattern, UnrelatedDescriptorsFarApartAndBitsBalanced) {
  const PatternQuality q = MeasureOnTexturedImage(31);
  RecordProperty("median_unrelated", q.median_unrelated);
  RecordProperty("unbalanced", q.unbalanced);
  ASSERT_GE(q.keypoints, 500);
  // Measured (same statistic, dfslam_learn_orb_pattern --eval on this image): learned table 124
  // bits / 0 unbalanced; the former G II table 88 / 92; OpenCV's ORB on the same keypoints 124 / 0.
  EXPECT_GT(q.median_unrelated, 115);
  EXPECT_LE(q.median_unrelated, 136);
  EXPECT_LT(q.unbalanced, 10);
}

// The learning tool keeps the two points of a test at least 5 px apart (Chebyshev), like ORB's
// non-overlapping 5x5 sub-windows: single-pixel tests on nearly the same pixel are noise.
TEST(OrbLearnedPattern, PointsOfATestAreSeparated) {
  for (const BriefPair& p : OrbPattern()) {
    EXPECT_GE(std::max(std::abs(p.x1 - p.x2), std::abs(p.y1 - p.y2)), 5)
        << int{p.x1} << " " << int{p.y1} << " " << int{p.x2} << " " << int{p.y2};
  }
}

}  // namespace
}  // namespace dfslam
