#include "dfslam/map/map_point.h"

#include <gtest/gtest.h>

#include <bitset>
#include <limits>
#include <random>

#include "dfslam/map/map.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::TestCamera;
using map_testing::TestScales;

// A keyframe at `center` looking along +z whose keypoint 0 has `descriptor` and octave `level`.
std::shared_ptr<KeyFrame> KeyFrameWithDescriptor(Map& map, const cv::Mat& descriptor,
                                                 DescriptorType type, int level,
                                                 const Eigen::Vector3d& center) {
  Features f;
  f.keypoints.emplace_back(320.0f, 240.0f, 31.0f, 0.0f, 1.0f, level);
  f.descriptors.type = type;
  f.descriptors.data = descriptor.clone();
  Frame frame = Frame::Monocular(0, 0.0, f, TestCamera(), TestScales());
  frame.SetPose(Rigid3d(Eigen::Quaterniond::Identity(), -center));
  auto kf = map.NewKeyFrame(frame);
  map.AddKeyFrame(kf);
  return kf;
}

// The medoid by definition: least lower-median distance to the others, first on ties.
size_t BruteForceMedoid(const std::vector<cv::Mat>& rows, bool binary) {
  const size_t n = rows.size();
  size_t best = 0;
  double best_median = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    std::vector<double> d;
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      d.push_back(binary ? cv::norm(rows[i], rows[j], cv::NORM_HAMMING)
                         : cv::norm(rows[i], rows[j], cv::NORM_L2));
    }
    std::sort(d.begin(), d.end());
    const double median = d[(d.size() - 1) / 2];
    if (median < best_median) {
      best_median = median;
      best = i;
    }
  }
  return best;
}

std::shared_ptr<MapPoint> PointSeenWith(Map& map, const std::vector<cv::Mat>& rows,
                                        DescriptorType type) {
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (size_t i = 0; i < rows.size(); ++i) {
    kfs.push_back(KeyFrameWithDescriptor(map, rows[i], type, 0, Eigen::Vector3d(0.1 * i, 0, 0)));
  }
  auto point = map.NewMapPoint(Eigen::Vector3d(0, 0, 3), kfs.front());
  for (const auto& kf : kfs) Associate(kf, 0, point);
  point->ComputeDistinctiveDescriptor();
  return point;
}

TEST(MapPoint, DescriptorIsTheBinaryMedoid) {
  std::mt19937 rng(3);
  // Hand-made: a centre and copies with 10..50 distinct bits flipped; the centre is the medoid.
  cv::Mat center(1, 32, CV_8UC1);
  for (int b = 0; b < 32; ++b) center.at<uint8_t>(0, b) = static_cast<uint8_t>(rng());
  std::vector<cv::Mat> rows;
  for (int k = 0; k < 5; ++k) {
    cv::Mat row = center.clone();
    for (int bit = 0; bit < 10 * (k + 1); ++bit) {
      const int flip = (bit * 7 + 50 * k) % 256;
      row.at<uint8_t>(0, flip / 8) ^= static_cast<uint8_t>(1u << (flip % 8));
    }
    rows.push_back(row);
  }
  rows.insert(rows.begin() + 2, center);
  Map map;
  auto point = PointSeenWith(map, rows, DescriptorType::kOrb);
  ASSERT_EQ(BruteForceMedoid(rows, true), 2u);
  EXPECT_EQ(point->descriptor().type, DescriptorType::kOrb);
  EXPECT_EQ(cv::norm(point->descriptor().data, center, cv::NORM_HAMMING), 0.0);

  // Random descriptors: same answer as the brute-force definition.
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<cv::Mat> random_rows;
    const int n = 2 + trial % 9;
    for (int i = 0; i < n; ++i) {
      cv::Mat row(1, 32, CV_8UC1);
      for (int b = 0; b < 32; ++b) row.at<uint8_t>(0, b) = static_cast<uint8_t>(rng());
      random_rows.push_back(row);
    }
    Map m;
    auto p = PointSeenWith(m, random_rows, DescriptorType::kOrb);
    const size_t medoid = BruteForceMedoid(random_rows, true);
    EXPECT_EQ(cv::norm(p->descriptor().data, random_rows[medoid], cv::NORM_HAMMING), 0.0) << trial;
  }
}

TEST(MapPoint, DescriptorIsTheFloatMedoid) {
  std::mt19937 rng(4);
  std::normal_distribution<float> g(0.0f, 1.0f);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<cv::Mat> rows;
    const int n = 3 + trial % 7;
    for (int i = 0; i < n; ++i) {
      cv::Mat row(1, 128, CV_32FC1);
      for (int d = 0; d < 128; ++d) row.at<float>(0, d) = g(rng) + (d < 4 ? 3.0f : 0.0f);
      row /= cv::norm(row);
      rows.push_back(row);
    }
    Map map;
    auto point = PointSeenWith(map, rows, DescriptorType::kTFeat);
    const size_t medoid = BruteForceMedoid(rows, false);
    EXPECT_EQ(point->descriptor().type, DescriptorType::kTFeat);
    EXPECT_EQ(cv::norm(point->descriptor().data, rows[medoid], cv::NORM_L2), 0.0) << trial;
  }
}

TEST(MapPoint, ScaleInvarianceRangeAndPredictScaleAreConsistent) {
  Map map;
  cv::Mat d(1, 32, CV_8UC1, cv::Scalar(0));
  const int level = 3;
  auto ref = KeyFrameWithDescriptor(map, d, DescriptorType::kOrb, level, Eigen::Vector3d(0, 0, 0));
  auto other = KeyFrameWithDescriptor(map, d, DescriptorType::kOrb, 0, Eigen::Vector3d(1, 0, 0));
  const Eigen::Vector3d position(0, 0, 2.0);
  auto point = map.NewMapPoint(position, ref);
  Associate(ref, 0, point);
  Associate(other, 0, point);
  point->UpdateNormalAndDepth();
  const double s = 1.2;
  EXPECT_NEAR(point->MaxDistance(), 2.0 * std::pow(s, level), 1e-12);
  EXPECT_NEAR(point->MinDistance(), 2.0 * std::pow(s, level) / std::pow(s, 7), 1e-12);
  EXPECT_NEAR(point->MaxDistanceInvariance(), 1.2 * point->MaxDistance(), 1e-12);
  EXPECT_NEAR(point->MinDistanceInvariance(), 0.8 * point->MinDistance(), 1e-12);
  const Eigen::Vector3d expected_normal =
      (Eigen::Vector3d(0, 0, 1) + (position - Eigen::Vector3d(1, 0, 0)).normalized()) / 2.0;
  EXPECT_NEAR((point->normal() - expected_normal).norm(), 0.0, 1e-12);

  // From the reference distance the point is predicted at the reference level.
  EXPECT_EQ(point->PredictScale(2.0), level);
  EXPECT_EQ(point->PredictScale(point->MaxDistance()), 0);
  EXPECT_EQ(point->PredictScale(point->MinDistance()), 7);
  EXPECT_EQ(point->PredictScale(2.0 * s), level - 1);
  EXPECT_EQ(point->PredictScale(2.0 / s), level + 1);
  EXPECT_EQ(point->PredictScale(100.0), 0);
  EXPECT_EQ(point->PredictScale(1e-3), 7);
  // Between: s^(l-1) < max/d <= s^l.
  for (double dist = point->MinDistance(); dist <= point->MaxDistance(); dist *= 1.013) {
    const int l = point->PredictScale(dist);
    const double ratio = point->MaxDistance() / dist;
    EXPECT_LE(ratio, std::pow(s, l) * (1 + 1e-9)) << dist;
    if (l > 0) {
      EXPECT_GT(ratio, std::pow(s, l - 1)) << dist;
    }
  }
}

TEST(MapPoint, FrustumProjection) {
  Map map;
  cv::Mat d(1, 32, CV_8UC1, cv::Scalar(0));
  auto ref = KeyFrameWithDescriptor(map, d, DescriptorType::kOrb, 2, Eigen::Vector3d(0, 0, 0));
  const Eigen::Vector3d position(0.3, -0.2, 2.0);
  auto point = map.NewMapPoint(position, ref);
  Associate(ref, 0, point);
  point->UpdateNormalAndDepth();

  Features f = map_testing::RandomFeatures(5, 9);
  cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(10000));
  Frame frame = Frame::Rgbd(1, 0.0, f, TestCamera(), TestScales(), depth);
  frame.SetPose(Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.5)));
  const auto p = frame.ProjectInFrustum(*point, 0.5);
  ASSERT_TRUE(p.has_value());
  const Eigen::Vector2d uv = TestCamera().Project(position + Eigen::Vector3d(0, 0, 0.5));
  EXPECT_NEAR(p->u, uv.x(), 1e-9);
  EXPECT_NEAR(p->v, uv.y(), 1e-9);
  EXPECT_NEAR(p->depth, 2.5, 1e-12);
  EXPECT_NEAR(p->right_u, uv.x() - 40.0 / 2.5, 1e-9);
  EXPECT_NEAR(p->distance, (position + Eigen::Vector3d(0, 0, 0.5)).norm(), 1e-12);
  EXPECT_EQ(p->predicted_level, point->PredictScale(p->distance));
  EXPECT_EQ(p->predicted_level, 1);  // 25% farther than the level-2 reference: one level less
  EXPECT_GT(p->viewing_cos, 0.99);

  // Behind, outside the scale range, or seen from the side: not in the frustum.
  frame.SetPose(Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -3.0)));
  EXPECT_FALSE(frame.ProjectInFrustum(*point, 0.5).has_value());
  frame.SetPose(Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 20.0)));
  EXPECT_FALSE(frame.ProjectInFrustum(*point, 0.5).has_value());
  // Seen along a ray at cos 0.3 to the mean normal, from distance 2 (inside the range).
  const Eigen::Vector3d n = point->normal().normalized();
  const Eigen::Vector3d dir =
      0.3 * n + std::sqrt(1.0 - 0.09) * n.cross(Eigen::Vector3d::UnitY()).normalized();
  const Rigid3d world_from_side(Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), dir),
                                position - 2.0 * dir);
  frame.SetPose(world_from_side.Inverse());
  EXPECT_FALSE(frame.ProjectInFrustum(*point, 0.5).has_value());
  const auto side = frame.ProjectInFrustum(*point, 0.2);
  ASSERT_TRUE(side.has_value());
  EXPECT_NEAR(side->viewing_cos, 0.3 * point->normal().norm(), 1e-9);
  EXPECT_NEAR(side->u, TestCamera().cx, 1e-6);
}

TEST(MapPoint, ObservationsReferenceAndBadFlag) {
  Map map;
  cv::Mat d(1, 32, CV_8UC1, cv::Scalar(0));
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (int i = 0; i < 4; ++i) {
    kfs.push_back(
        KeyFrameWithDescriptor(map, d, DescriptorType::kOrb, 0, Eigen::Vector3d(i, 0, 0)));
  }
  auto point = map.NewMapPoint(Eigen::Vector3d(0, 0, 5), kfs[0]);
  for (const auto& kf : kfs) Associate(kf, 0, point);
  EXPECT_EQ(point->NumObservations(), 4);
  EXPECT_EQ(point->first_keyframe_id(), kfs[0]->id());
  EXPECT_EQ(point->reference_keyframe(), kfs[0]);
  point->EraseObservation(*kfs[0]);
  EXPECT_EQ(point->reference_keyframe(), kfs[1]);  // oldest remaining observer
  EXPECT_EQ(point->IndexInKeyFrame(kfs[0]->id()), -1);
  EXPECT_FALSE(point->IsBad());
  point->EraseObservation(*kfs[2]);  // two left -> bad
  EXPECT_TRUE(point->IsBad());
  EXPECT_EQ(kfs[1]->GetMapPoint(0), nullptr);
  EXPECT_EQ(kfs[3]->GetMapPoint(0), nullptr);
  EXPECT_EQ(kfs[0]->GetMapPoint(0), point);  // erasing the observation is one-sided

  // A stereo observation counts twice.
  Features f;
  f.keypoints.emplace_back(100.0f, 100.0f, 31.0f, 0.0f, 1.0f, 0);
  f.descriptors.data = d.clone();
  Frame stereo = Frame::Stereo(0, 0.0, f, TestCamera(), TestScales(), {80.0}, {2.0});
  stereo.SetPose(Rigid3d());
  auto skf = map.NewKeyFrame(stereo);
  auto p2 = map.NewMapPoint(Eigen::Vector3d(0, 0, 2), skf);
  Associate(skf, 0, p2);
  EXPECT_EQ(p2->NumObservations(), 2);
}

TEST(MapPoint, ReplaceMovesObservationsAndCounters) {
  Map map;
  cv::Mat d(1, 32, CV_8UC1, cv::Scalar(0));
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (int i = 0; i < 4; ++i) {
    kfs.push_back(
        KeyFrameWithDescriptor(map, d, DescriptorType::kOrb, 0, Eigen::Vector3d(i, 0, 0)));
  }
  auto old_point = map.NewMapPoint(Eigen::Vector3d(0, 0, 5), kfs[0]);
  auto new_point = map.NewMapPoint(Eigen::Vector3d(0, 0, 5.1), kfs[2]);
  Associate(kfs[0], 0, old_point);
  Associate(kfs[1], 0, old_point);
  Associate(kfs[2], 0, old_point);
  // kfs[2] sees both (different keypoints in a real frame; index 0 suffices for the bookkeeping).
  new_point->AddObservation(kfs[2], 0);
  Associate(kfs[3], 0, new_point);
  old_point->IncreaseVisible(9);  // 10
  old_point->IncreaseFound(4);    // 5
  old_point->Replace(new_point);
  EXPECT_TRUE(old_point->IsBad());
  EXPECT_EQ(old_point->replaced_by(), new_point);
  EXPECT_EQ(old_point->NumObservations(), 0);
  EXPECT_EQ(new_point->NumObservations(), 4);
  EXPECT_EQ(kfs[0]->GetMapPoint(0), new_point);
  EXPECT_EQ(kfs[1]->GetMapPoint(0), new_point);
  EXPECT_EQ(kfs[2]->GetMapPoint(0), nullptr);  // already seen there: dropped
  EXPECT_EQ(new_point->visible(), 11);
  EXPECT_EQ(new_point->found(), 6);
  EXPECT_NEAR(new_point->FoundRatio(), 6.0 / 11.0, 1e-12);
  EXPECT_FALSE(new_point->descriptor().empty());
}

}  // namespace
}  // namespace dfslam
