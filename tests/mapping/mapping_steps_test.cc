// ProcessNewKeyFrame, CullRecentMapPoints, SearchInNeighbors and CullKeyFrames on synthetic maps.
#include "dfslam/mapping/mapping_steps.h"

#include <gtest/gtest.h>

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

const Eigen::Vector3d kBoxLo(-2.0, -1.5, 5.0);
const Eigen::Vector3d kBoxHi(2.0, 1.5, 8.0);

TEST(ProcessNewKeyFrameTest, AssociatesTrackedPointsAndConnects) {
  SyntheticWorld world(11);
  Map map;
  const std::vector<int> ids = world.AddPoints(50, kBoxLo, kBoxHi);
  const BuiltKeyFrame kf0 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0, 0, 0}), ids), 0);
  const BuiltKeyFrame kf1 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.3, 0, 0}), ids), 1);
  std::vector<std::shared_ptr<MapPoint>> points;
  for (int id : ids) points.push_back(AddObservedPoint(&map, world, id, {&kf0, &kf1}));
  // The tracker matched the points in a new keyframe (keyframe side only), and created one more
  // point already observed by it (as stereo tracking does).
  const BuiltKeyFrame kf2 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.6, 0, 0}), ids), 2, false);
  for (size_t k = 0; k + 1 < ids.size(); ++k) {
    kf2.keyframe->AddMapPoint(kf2.index_of.at(ids[k]), points[k]);
  }
  map.EraseMapPoint(points.back()->id());
  points.back()->SetBadFlag();
  // A point culled after the tracker matched it (kf2 is not its observer, so it keeps the link).
  points[0]->SetBadFlag();
  map.EraseMapPoint(points[0]->id());
  const auto made_by_tracker = AddObservedPoint(&map, world, ids.back(), {&kf2});
  ASSERT_NE(made_by_tracker, nullptr);

  const auto vocabulary = world.TrainVocabulary();
  RecentMapPoints recent;
  const ProcessNewKeyFrameResult result =
      ProcessNewKeyFrame(kf2.keyframe, vocabulary.get(), &map, &recent);
  EXPECT_EQ(result.observations_added, 48);
  EXPECT_EQ(result.recent_points_added, 1);
  EXPECT_EQ(result.bad_points_dropped, 1);
  EXPECT_EQ(kf2.keyframe->GetMapPoint(kf2.index_of.at(ids[0])), nullptr);
  ASSERT_EQ(recent.size(), 1u);
  EXPECT_EQ(recent.front(), made_by_tracker);
  EXPECT_TRUE(kf2.keyframe->HasBow());
  EXPECT_EQ(map.GetKeyFrame(kf2.keyframe->id()), kf2.keyframe);
  EXPECT_EQ(points[1]->NumObservations(), 3);
  EXPECT_EQ(kf2.keyframe->Weight(kf0.keyframe->id()), 48);
  EXPECT_EQ(kf0.keyframe->Weight(kf2.keyframe->id()), 48);
  EXPECT_EQ(kf2.keyframe->parent(), kf0.keyframe);  // ties: the smaller id
}

// LocalMapping.clearBadPointLinks 0 (ORB-SLAM2): the link to a point culled after tracking stays.
TEST(ProcessNewKeyFrameTest, KeepsBadPointLinksWhenAsked) {
  SyntheticWorld world(4);
  Map map;
  const std::vector<int> ids = world.AddPoints(20, kBoxLo, kBoxHi);
  const BuiltKeyFrame kf0 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0, 0, 0}), ids), 0);
  const BuiltKeyFrame kf1 =
      MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.3, 0, 0}), ids), 1, false);
  std::vector<std::shared_ptr<MapPoint>> points;
  for (int id : ids) points.push_back(AddObservedPoint(&map, world, id, {&kf0}));
  for (size_t k = 0; k < ids.size(); ++k) {
    kf1.keyframe->AddMapPoint(kf1.index_of.at(ids[k]), points[k]);
  }
  points[0]->SetBadFlag();
  map.EraseMapPoint(points[0]->id());
  const auto vocabulary = world.TrainVocabulary();
  RecentMapPoints recent;
  const ProcessNewKeyFrameResult result =
      ProcessNewKeyFrame(kf1.keyframe, vocabulary.get(), &map, &recent, /*clear_bad_links=*/false);
  EXPECT_EQ(result.bad_points_dropped, 1);
  EXPECT_EQ(result.observations_added, 19);
  EXPECT_EQ(kf1.keyframe->GetMapPoint(kf1.index_of.at(ids[0])), points[0]);  // kept
  EXPECT_EQ(points[1]->NumObservations(), 2);
}

TEST(CullRecentMapPointsTest, RemovesLowFoundRatioAndUnderObservedPoints) {
  SyntheticWorld world(5);
  Map map;
  const std::vector<int> ids = world.AddPoints(4, kBoxLo, kBoxHi);
  std::vector<BuiltKeyFrame> kfs;
  for (int k = 0; k < 5; ++k) {
    kfs.push_back(MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.2 * k, 0, 0}), ids), k));
  }
  // All made by keyframe 0. a: found 1 of 10 -> culled at once; b: 2 observers -> culled at age
  // 2; c: 3 observers, ratio 0.5 -> kept, then forgotten at age 3; d: found 3 of 12 (0.25) kept.
  const auto a = AddObservedPoint(&map, world, ids[0], {&kfs[0], &kfs[1], &kfs[2]});
  const auto b = AddObservedPoint(&map, world, ids[1], {&kfs[0], &kfs[1]});
  const auto c = AddObservedPoint(&map, world, ids[2], {&kfs[0], &kfs[1], &kfs[2]});
  const auto d = AddObservedPoint(&map, world, ids[3], {&kfs[0], &kfs[1], &kfs[2]});
  a->IncreaseVisible(9);
  c->IncreaseVisible(3);
  c->IncreaseFound(1);
  d->IncreaseVisible(11);
  d->IncreaseFound(2);
  RecentMapPoints recent{a, b, c, d};
  LocalMappingOptions options;

  EXPECT_EQ(CullRecentMapPoints(*kfs[1].keyframe, options, &map, &recent), 1);  // age 1
  EXPECT_TRUE(a->IsBad());
  EXPECT_EQ(map.GetMapPoint(a->id()), nullptr);
  EXPECT_EQ(kfs[0].keyframe->GetMapPoint(kfs[0].index_of.at(ids[0])), nullptr);
  EXPECT_EQ(recent.size(), 3u);

  EXPECT_EQ(CullRecentMapPoints(*kfs[2].keyframe, options, &map, &recent), 1);  // age 2
  EXPECT_TRUE(b->IsBad());
  EXPECT_EQ(map.GetMapPoint(b->id()), nullptr);
  EXPECT_FALSE(c->IsBad());
  EXPECT_EQ(recent.size(), 2u);

  EXPECT_EQ(CullRecentMapPoints(*kfs[3].keyframe, options, &map, &recent), 0);  // age 3
  EXPECT_TRUE(recent.empty());
  EXPECT_EQ(map.GetMapPoint(c->id()), c);
  EXPECT_EQ(map.GetMapPoint(d->id()), d);

  // Stereo keeps points only with more than 3 observations (a stereo observation counts 2).
  RecentMapPoints again{c};
  options.sensor = SensorType::kStereo;
  EXPECT_EQ(CullRecentMapPoints(*kfs[2].keyframe, options, &map, &again), 1);
  EXPECT_TRUE(c->IsBad());
}

// Five keyframes along x sharing 100 points (octave 1); keyframe 4 also sees 60 points shared
// only with keyframe 3.
struct CullingScene {
  SyntheticWorld world{21};
  Map map;
  std::vector<BuiltKeyFrame> kfs;
  std::vector<int> shared, pair_only;

  CullingScene() {
    shared = world.AddPoints(100, kBoxLo, kBoxHi, 1);
    pair_only = world.AddPoints(60, kBoxLo, kBoxHi, 1);
    for (int k = 0; k < 5; ++k) {
      std::vector<int> seen = shared;
      if (k >= 3) seen.insert(seen.end(), pair_only.begin(), pair_only.end());
      kfs.push_back(
          MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.25 * k, 0, 0}), seen), k));
    }
    std::vector<const BuiltKeyFrame*> views;
    for (const auto& kf : kfs) views.push_back(&kf);
    for (int id : shared) AddObservedPoint(&map, world, id, views);
    for (int id : pair_only) AddObservedPoint(&map, world, id, {&kfs[3], &kfs[4]});
    for (auto& kf : kfs) kf.keyframe->UpdateConnections();
  }
};

TEST(CullKeyFramesTest, CullsRedundantKeyFramesKeepsOthersAndTheFirst) {
  CullingScene scene;
  LocalMappingOptions options;
  // Keyframe 0 is redundant by the test, but it is the map's first keyframe.
  EXPECT_TRUE(IsRedundantKeyFrame(*scene.kfs[0].keyframe, options));
  EXPECT_TRUE(IsRedundantKeyFrame(*scene.kfs[1].keyframe, options));
  EXPECT_FALSE(IsRedundantKeyFrame(*scene.kfs[3].keyframe, options));  // 100 of 160 redundant

  KeyFrameDatabase database(16);
  for (const auto& kf : scene.kfs)
    database.Add(kf.keyframe->id(), BowVector::FromWeights({{1, 1.0}}));
  const int culled = CullKeyFrames(scene.kfs[4].keyframe, options, &scene.map, &database);
  // 1 goes (points seen by 0, 2, 3, 4), then 2 (0, 3, 4 remain: still 3 others), then 3 keeps its
  // 60 pair-only points and the shared ones have only 3 observers left.
  EXPECT_EQ(culled, 2);
  EXPECT_FALSE(scene.kfs[0].keyframe->IsBad());
  EXPECT_TRUE(scene.kfs[1].keyframe->IsBad());
  EXPECT_TRUE(scene.kfs[2].keyframe->IsBad());
  EXPECT_FALSE(scene.kfs[3].keyframe->IsBad());
  EXPECT_FALSE(scene.kfs[4].keyframe->IsBad());
  EXPECT_EQ(scene.map.NumKeyFrames(), 3u);
  EXPECT_EQ(scene.map.GetKeyFrame(scene.kfs[1].keyframe->id()), nullptr);
  EXPECT_FALSE(database.Contains(scene.kfs[1].keyframe->id()));
  EXPECT_FALSE(database.Contains(scene.kfs[2].keyframe->id()));
  EXPECT_TRUE(database.Contains(scene.kfs[3].keyframe->id()));
  EXPECT_EQ(scene.map.NumMapPoints(), 160u);  // every point still has 2+ observers
  for (const auto& p : scene.map.MapPoints()) EXPECT_FALSE(p->IsBad());
  // Nothing more to cull.
  EXPECT_EQ(CullKeyFrames(scene.kfs[4].keyframe, options, &scene.map, &database), 0);
}

TEST(CullKeyFramesTest, FinerScaleObservationsAreNotRedundant) {
  // Keyframe 2 sees the shared points two levels finer than the others (octave 1 vs 3): the
  // others' observations are coarser than level + 1, so it is not redundant; keyframes 1 and 3
  // are (3 still has 0, 2 and 4 after 1 goes).
  SyntheticWorld world(33);
  Map map;
  const std::vector<int> coarse = world.AddPoints(80, kBoxLo, kBoxHi, 3);
  std::vector<int> fine;
  for (int id : coarse) fine.push_back(world.AddPoint(world.point(id).position, 1));
  std::vector<BuiltKeyFrame> kfs;
  for (int k = 0; k < 5; ++k) {
    kfs.push_back(MakeSceneKeyFrame(
        &map, &world, View(CamFromWorldAt({0.25 * k, 0, 0}), k == 2 ? fine : coarse), k));
  }
  for (size_t j = 0; j < coarse.size(); ++j) {
    const auto p = map.NewMapPoint(world.point(coarse[j]).position, kfs[0].keyframe);
    for (int k = 0; k < 5; ++k) {
      const int id = k == 2 ? fine[j] : coarse[j];
      Associate(kfs[k].keyframe, kfs[k].index_of.at(id), p);
    }
    p->UpdateNormalAndDepth();
    map.AddMapPoint(p);
  }
  for (auto& kf : kfs) kf.keyframe->UpdateConnections();
  LocalMappingOptions options;
  EXPECT_FALSE(IsRedundantKeyFrame(*kfs[2].keyframe, options));
  EXPECT_TRUE(IsRedundantKeyFrame(*kfs[1].keyframe, options));
  const int culled = CullKeyFrames(kfs[4].keyframe, options, &map, nullptr);
  EXPECT_EQ(culled, 2);
  EXPECT_FALSE(kfs[0].keyframe->IsBad());
  EXPECT_TRUE(kfs[1].keyframe->IsBad());
  EXPECT_FALSE(kfs[2].keyframe->IsBad());
  EXPECT_TRUE(kfs[3].keyframe->IsBad());
}

TEST(SearchInNeighborsTest, FusesDuplicatePointsAndAddsMissingObservations) {
  // Three keyframes see 80 points. Keyframes 0 and 1 hold one map point per place; the new
  // keyframe 2 holds 40 duplicates of them (made independently) and has the other 40 keypoints
  // free.
  SyntheticWorld world(44);
  Map map;
  const std::vector<int> ids = world.AddPoints(80, kBoxLo, kBoxHi);
  std::vector<BuiltKeyFrame> kfs;
  for (int k = 0; k < 3; ++k) {
    kfs.push_back(MakeSceneKeyFrame(&map, &world, View(CamFromWorldAt({0.3 * k, 0, 0}), ids), k));
  }
  std::vector<std::shared_ptr<MapPoint>> originals;
  for (int id : ids) originals.push_back(AddObservedPoint(&map, world, id, {&kfs[0], &kfs[1]}));
  for (int j = 0; j < 40; ++j) {
    const auto duplicate = map.NewMapPoint(world.point(ids[j]).position, kfs[2].keyframe);
    Associate(kfs[2].keyframe, kfs[2].index_of.at(ids[j]), duplicate);
    duplicate->ComputeDistinctiveDescriptor();
    duplicate->UpdateNormalAndDepth();
    map.AddMapPoint(duplicate);
  }
  // Give keyframe 2 a covisibility link through 20 shared observations of originals 40..59.
  for (int j = 40; j < 60; ++j)
    Associate(kfs[2].keyframe, kfs[2].index_of.at(ids[j]), originals[j]);
  for (auto& kf : kfs) kf.keyframe->UpdateConnections();
  ASSERT_EQ(map.NumMapPoints(), 120u);

  LocalMappingOptions options;
  const int fused = SearchInNeighbors(kfs[2].keyframe, options, &map);
  EXPECT_GE(fused, 60);  // 40 replacements + 20 new observations (60..79), both ways
  EXPECT_EQ(map.NumMapPoints(), 80u);
  int shared = 0;
  for (const auto& p : kfs[2].keyframe->MapPoints()) {
    if (p->NumObservations() == 3) ++shared;
  }
  EXPECT_EQ(shared, 80);
  EXPECT_EQ(kfs[2].keyframe->Weight(kfs[0].keyframe->id()), 80);
}

}  // namespace
}  // namespace dfslam
