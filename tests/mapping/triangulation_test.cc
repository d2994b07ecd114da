// CreateNewMapPoints / TriangulateMatch on synthetic keyframes with exact projections.
#include <gtest/gtest.h>

#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/match/searches.h"
#include "mapping/mapping_test_scene.h"

namespace dfslam {
namespace {

using mapping_testing::AddObservedPoint;
using mapping_testing::BuiltKeyFrame;
using mapping_testing::CamFromWorldAt;
using mapping_testing::MakeSceneKeyFrame;
using mapping_testing::SyntheticWorld;
using mapping_testing::View;
using mapping_testing::ViewSpec;

const Eigen::Vector3d kBoxLo(-2.5, -1.7, 5.0);
const Eigen::Vector3d kBoxHi(2.5, 1.7, 9.0);

// Two monocular keyframes 0.6 m apart sharing 60 mapped points, plus 200 unmapped points seen in
// both and 80 distractor keypoints each.
struct TwoViewScene {
  SyntheticWorld world{7};
  Map map;
  std::vector<int> old_ids, new_ids;
  BuiltKeyFrame kf0, kf1;
  std::unique_ptr<Vocabulary> vocabulary;

  explicit TwoViewScene(bool stereo = false, double baseline = 0.6) {
    old_ids = world.AddPoints(60, kBoxLo, kBoxHi);
    new_ids = world.AddPoints(200, kBoxLo, kBoxHi);
    std::vector<int> all = old_ids;
    all.insert(all.end(), new_ids.begin(), new_ids.end());
    const ViewSpec spec0 = View(CamFromWorldAt({0, 0, 0}), all, 80, stereo, 0);
    const ViewSpec spec1 = View(CamFromWorldAt({baseline, 0.05, 0.1}, -0.03), all, 80, stereo, 3);
    kf0 = MakeSceneKeyFrame(&map, &world, spec0, 0);
    kf1 = MakeSceneKeyFrame(&map, &world, spec1, 5);
    for (int id : old_ids) AddObservedPoint(&map, world, id, {&kf0, &kf1});
    vocabulary = world.TrainVocabulary();
    for (auto* kf : {&kf0, &kf1}) {
      kf->keyframe->ComputeBow(*vocabulary);
      kf->keyframe->UpdateConnections();
    }
  }
};

TEST(CreateNewMapPointsTest, TriangulatesUnmatchedKeypointsOfKnownPoints) {
  TwoViewScene scene;
  const size_t points_before = scene.map.NumMapPoints();
  ASSERT_EQ(points_before, 60u);
  ASSERT_EQ(scene.kf1.keyframe->Weight(scene.kf0.keyframe->id()), 60);

  LocalMappingOptions options;
  RecentMapPoints recent;
  const int created = CreateNewMapPoints(scene.kf1.keyframe, options, &scene.map, &recent);

  // Every one of the 200 is visible in both; a few may fail the epipolar / scale checks.
  EXPECT_GE(created, 190);
  EXPECT_LE(created, 200);
  EXPECT_EQ(recent.size(), static_cast<size_t>(created));
  EXPECT_EQ(scene.map.NumMapPoints(), points_before + created);

  double max_error = 0.0;
  int correct = 0;
  for (const auto& point : recent) {
    ASSERT_EQ(point->NumObservations(), 2);
    const int i1 = point->IndexInKeyFrame(scene.kf1.keyframe->id());
    const int i0 = point->IndexInKeyFrame(scene.kf0.keyframe->id());
    ASSERT_GE(i1, 0);
    ASSERT_GE(i0, 0);
    EXPECT_EQ(scene.kf1.keyframe->GetMapPoint(i1), point);
    EXPECT_EQ(scene.kf0.keyframe->GetMapPoint(i0), point);
    ASSERT_TRUE(scene.kf1.world_of.count(i1));
    const int world_id = scene.kf1.world_of.at(i1);
    if (scene.kf0.world_of.count(i0) && scene.kf0.world_of.at(i0) == world_id) ++correct;
    max_error =
        std::max(max_error, (point->position() - scene.world.point(world_id).position).norm());
    EXPECT_EQ(point->reference_keyframe(), scene.kf1.keyframe);
    EXPECT_FALSE(point->descriptor().empty());
    EXPECT_NEAR(point->normal().norm(), 1.0, 0.01);
    EXPECT_GT(point->MaxDistance(), 4.0);
  }
  EXPECT_EQ(correct, created);
  // Keypoints are stored as float: ~1e-5 px rounding, about 1e-5 m at 9 m over a 0.6 m baseline.
  EXPECT_LT(max_error, 1e-3);
  // A second run finds no free pairs left.
  EXPECT_EQ(CreateNewMapPoints(scene.kf1.keyframe, options, &scene.map, &recent), 0);
}

TEST(CreateNewMapPointsTest, SkipsNeighboursWithTooSmallBaseline) {
  // 2 cm at ~7 m median depth: baseline / depth = 0.003 < 0.01.
  TwoViewScene scene(/*stereo=*/false, /*baseline=*/0.02);
  LocalMappingOptions options;
  RecentMapPoints recent;
  EXPECT_EQ(CreateNewMapPoints(scene.kf1.keyframe, options, &scene.map, &recent), 0);
  EXPECT_EQ(scene.map.NumMapPoints(), 60u);
}

TEST(CreateNewMapPointsTest, InterruptStopsAfterTheFirstNeighbour) {
  TwoViewScene scene;
  LocalMappingOptions options;
  RecentMapPoints recent;
  int asked = 0;
  // One neighbour: the interrupt is never consulted for the first.
  const int created = CreateNewMapPoints(scene.kf1.keyframe, options, &scene.map, &recent,
                                         [&asked] { return ++asked > 0; });
  EXPECT_EQ(asked, 0);
  EXPECT_GE(created, 190);
}

TEST(TriangulateMatchTest, RejectsLowParallaxWrongMatchesAndPointsBehind) {
  TwoViewScene scene;
  const KeyFrame& kf0 = *scene.kf0.keyframe;
  const KeyFrame& kf1 = *scene.kf1.keyframe;
  const int a = scene.new_ids[0];
  // Correct match: accepted, exact.
  const auto good = TriangulateMatch(kf1, scene.kf1.index_of.at(a), kf0, scene.kf0.index_of.at(a));
  ASSERT_TRUE(good.has_value());
  EXPECT_LT((*good - scene.world.point(a).position).norm(), 1e-3);
  // Wrong pairs: the triangulation must fail whenever the keypoint in kf0 is clearly off the
  // epipolar line of the keypoint in kf1 (pairs near the line are the search's business).
  const Eigen::Matrix3d fundamental =
      FundamentalFromPoses(kf1.cam_from_world(), kf0.cam_from_world(), kf1.camera());
  int far_pairs = 0, far_accepted = 0;
  for (size_t k = 0; k + 1 < scene.new_ids.size(); ++k) {
    const int i1 = scene.kf1.index_of.at(scene.new_ids[k]);
    const int i0 = scene.kf0.index_of.at(scene.new_ids[k + 1]);
    const cv::Point2f p1 = kf1.features().undistorted(i1).pt;
    const cv::Point2f p0 = kf0.features().undistorted(i0).pt;
    const Eigen::Vector3d line = fundamental * Eigen::Vector3d(p1.x, p1.y, 1.0);
    const double distance =
        std::abs(line.dot(Eigen::Vector3d(p0.x, p0.y, 1.0))) / line.head<2>().norm();
    if (distance < 6.0) continue;
    ++far_pairs;
    if (TriangulateMatch(kf1, i1, kf0, i0)) ++far_accepted;
  }
  EXPECT_GT(far_pairs, 150);
  EXPECT_EQ(far_accepted, 0);

  // Low parallax: the same camera moved 1 mm.
  SyntheticWorld world(3);
  Map map;
  const int id = world.AddPoint({0.2, 0.1, 6.0});
  const BuiltKeyFrame v0 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0, 0, 0}), {id}), 0);
  const BuiltKeyFrame v1 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.001, 0, 0}), {id}), 1);
  EXPECT_FALSE(TriangulateMatch(*v1.keyframe, 0, *v0.keyframe, 0).has_value());
  // Unless a keypoint has depth: then the stereo unprojection is used.
  const BuiltKeyFrame s0 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0, 0, 0}), {id}, 0, true), 2);
  const BuiltKeyFrame s1 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.001, 0, 0}), {id}, 0, true), 3);
  const auto stereo = TriangulateMatch(*s1.keyframe, 0, *s0.keyframe, 0);
  ASSERT_TRUE(stereo.has_value());
  EXPECT_LT((*stereo - world.point(id).position).norm(), 1e-4);

  // Scale consistency: the same place at octave 0 in one view and octave 0 or 7 in the other.
  const int fine = world.AddPoint({-0.3, 0.2, 7.0}, 0);
  const int coarse = world.AddPoint(world.point(fine).position, 7);
  const BuiltKeyFrame o0 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0, 0, 0}), {fine}), 4);
  const BuiltKeyFrame o1 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.5, 0, 0}), {fine, coarse}), 5);
  EXPECT_TRUE(TriangulateMatch(*o1.keyframe, 0, *o0.keyframe, 0).has_value());
  EXPECT_FALSE(TriangulateMatch(*o1.keyframe, 1, *o0.keyframe, 0).has_value());
}

TEST(CreateNewMapPointsTest, StereoKeyFramesTriangulateOrUnproject) {
  TwoViewScene scene(/*stereo=*/true);
  LocalMappingOptions options;
  options.sensor = SensorType::kStereo;
  RecentMapPoints recent;
  const int created = CreateNewMapPoints(scene.kf1.keyframe, options, &scene.map, &recent);
  EXPECT_GE(created, 190);
  EXPECT_LE(created, 200);
  for (const auto& point : recent) {
    const int i1 = point->IndexInKeyFrame(scene.kf1.keyframe->id());
    const int world_id = scene.kf1.world_of.at(i1);
    // Stereo observations count twice.
    EXPECT_EQ(point->NumObservations(), 4);
    EXPECT_LT((point->position() - scene.world.point(world_id).position).norm(), 1e-3);
  }
}

}  // namespace
}  // namespace dfslam
