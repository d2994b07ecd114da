// Fuse: duplicated points are merged (the one with more observations survives, the other leaves
// the map), free keypoints get the observation, bad points are skipped; both descriptor types.
#include <gtest/gtest.h>

#include "dfslam/match/searches.h"
#include "match/match_scene.h"

namespace dfslam {
namespace {

using match_testing::AddKeyFrame;
using match_testing::DefaultThresholds;
using match_testing::PoseAt;
using match_testing::Scene;
using match_testing::SceneOptions;
using match_testing::View;

std::shared_ptr<MapPoint> NewPoint(const Scene& scene, int p, Map* map,
                                   const std::vector<std::shared_ptr<KeyFrame>>& keyframes,
                                   const std::vector<const View*>& views) {
  std::shared_ptr<MapPoint> point;
  for (size_t k = 0; k < keyframes.size(); ++k) {
    const int i = views[k]->keypoint_of_point[p];
    if (i < 0) continue;
    if (point == nullptr) point = map->NewMapPoint(scene.points()[p], keyframes[k]);
    Associate(keyframes[k], i, point);
  }
  if (point == nullptr) return nullptr;
  point->ComputeDistinctiveDescriptor();
  point->UpdateNormalAndDepth();
  map->AddMapPoint(point);
  return point;
}

class FuseTest : public ::testing::TestWithParam<DescriptorType> {
 protected:
  void SetUp() override {
    SceneOptions options;
    options.type = GetParam();
    scene_ = std::make_unique<Scene>(options);
    for (const Rigid3d& pose :
         {PoseAt({0.0, 0.0, 0.0}), PoseAt({0.3, 0.0, 0.0}, 2.0), PoseAt({0.15, 0.05, 0.2}, -1.0),
          PoseAt({-0.2, 0.1, 0.1}, 1.0), PoseAt({0.1, -0.1, -0.1}, -2.0)}) {
      views_.push_back(scene_->Render(pose));
    }
    for (size_t k = 0; k < views_.size(); ++k) {
      keyframes_.push_back(AddKeyFrame(*scene_, views_[k], k, &map_));
    }
  }

  // Whether scene point p is seen by views k1..kn.
  bool SeenBy(int p, std::initializer_list<int> ks) const {
    for (int k : ks) {
      if (views_[k].keypoint_of_point[p] < 0) return false;
    }
    return true;
  }

  std::unique_ptr<Scene> scene_;
  std::vector<View> views_;
  Map map_;
  std::vector<std::shared_ptr<KeyFrame>> keyframes_;
};

TEST_P(FuseTest, MergesDuplicatesKeepingTheBetterObservedPoint) {
  // Points "a" observed by keyframes 0 and 2; duplicates "b" of every third such point observed
  // by keyframe 1 only (b loses), of every third + 1 by keyframes 1, 3 and 4 (b survives, when
  // all three see it); the rest have no point in keyframe 1 (fuse adds the observation).
  // Every fifth "a" is bad and must be skipped.
  auto kf = [&](int k) { return std::vector<std::shared_ptr<KeyFrame>>{keyframes_[k]}; };
  auto view = [&](int k) { return std::vector<const View*>{&views_[k]}; };
  std::vector<std::shared_ptr<MapPoint>> a_points;
  int expect_b_lost = 0, expect_b_kept = 0, expect_added = 0, bad = 0;
  std::vector<std::pair<std::shared_ptr<MapPoint>, std::shared_ptr<MapPoint>>> loses, keeps;
  std::vector<std::shared_ptr<MapPoint>> added;
  for (int p = 0; p < static_cast<int>(scene_->points().size()); ++p) {
    if (!SeenBy(p, {0, 1, 2})) continue;
    auto a = NewPoint(*scene_, p, &map_, {keyframes_[0], keyframes_[2]}, {&views_[0], &views_[2]});
    a_points.push_back(a);
    const int kind = static_cast<int>(a_points.size()) % 3;
    if (a_points.size() % 5 == 0) {
      a->SetBadFlag();
      ++bad;
      continue;
    }
    if (kind == 0) {
      loses.emplace_back(a, NewPoint(*scene_, p, &map_, kf(1), view(1)));
      ++expect_b_lost;
    } else if (kind == 1 && SeenBy(p, {3, 4})) {
      keeps.emplace_back(a,
                         NewPoint(*scene_, p, &map_, {keyframes_[1], keyframes_[3], keyframes_[4]},
                                  {&views_[1], &views_[3], &views_[4]}));
      ++expect_b_kept;
    } else {
      added.push_back(a);
      ++expect_added;
    }
  }
  ASSERT_GT(expect_b_lost, 30);
  ASSERT_GT(expect_b_kept, 20);
  ASSERT_GT(bad, 10);
  const size_t points_before = map_.NumMapPoints();

  const int fused = Fuse(keyframes_[1], a_points, DefaultThresholds(GetParam()), {}, &map_);
  const int expected = expect_b_lost + expect_b_kept + expect_added;
  EXPECT_GE(fused, 0.95 * expected);
  EXPECT_LE(fused, expected);

  int lost_ok = 0, kept_ok = 0, added_ok = 0;
  for (const auto& [a, b] : loses) {  // b (1 observation) replaced by a (2)
    if (b->IsBad() && b->replaced_by() == a && a->NumObservations() == 3 &&
        a->IsInKeyFrame(keyframes_[1]->id()) && map_.GetMapPoint(b->id()) == nullptr) {
      ++lost_ok;
    }
  }
  for (const auto& [a, b] : keeps) {  // a (2 observations) replaced by b (3)
    if (a->IsBad() && a->replaced_by() == b && b->NumObservations() == 5 &&
        b->IsInKeyFrame(keyframes_[0]->id()) && b->IsInKeyFrame(keyframes_[2]->id()) &&
        map_.GetMapPoint(a->id()) == nullptr &&
        keyframes_[0]->GetMapPoint(b->IndexInKeyFrame(keyframes_[0]->id())) == b) {
      ++kept_ok;
    }
  }
  for (const auto& a : added) {
    const int i = a->IndexInKeyFrame(keyframes_[1]->id());
    if (i >= 0 && keyframes_[1]->GetMapPoint(i) == a && a->NumObservations() == 3) ++added_ok;
  }
  EXPECT_GE(lost_ok, 0.95 * expect_b_lost);
  EXPECT_GE(kept_ok, 0.95 * expect_b_kept);
  EXPECT_GE(added_ok, 0.95 * expect_added);
  EXPECT_EQ(map_.NumMapPoints(), points_before - lost_ok - kept_ok);
  for (const auto& a : a_points) {  // bad points untouched
    if (a->IsBad() && a->replaced_by() == nullptr) {
      EXPECT_FALSE(a->IsInKeyFrame(keyframes_[1]->id()));
    }
  }
  // A second pass has nothing left to do (every point is now in keyframe 1 or bad).
  std::vector<std::shared_ptr<MapPoint>> survivors;
  for (const auto& p : map_.MapPoints()) survivors.push_back(p);
  const int again = Fuse(keyframes_[1], survivors, DefaultThresholds(GetParam()), {}, &map_);
  EXPECT_LE(again, static_cast<int>(0.05 * expected));
}

TEST_P(FuseTest, SkipsPointsOutsideTheViewOrWithWrongDescriptors) {
  // A point behind keyframe 1 and one whose position projects onto a keypoint with an unrelated
  // descriptor: neither is fused.
  int p = 0;
  while (views_[0].keypoint_of_point[p] < 0 || views_[1].keypoint_of_point[p] < 0) ++p;
  auto a = NewPoint(*scene_, p, &map_, {keyframes_[0]}, {&views_[0]});
  a->SetPosition(keyframes_[1]->world_from_cam() * Eigen::Vector3d(0.0, 0.0, -5.0));
  EXPECT_EQ(Fuse(keyframes_[1], {a}, DefaultThresholds(GetParam()), {}, &map_), 0);
  int q = p + 1;
  while (views_[0].keypoint_of_point[q] < 0 || views_[1].keypoint_of_point[q] < 0) ++q;
  auto b = NewPoint(*scene_, q, &map_, {keyframes_[0]}, {&views_[0]});
  b->SetPosition(scene_->points()[p]);  // lands on p's keypoint in keyframe 1
  EXPECT_EQ(Fuse(keyframes_[1], {b}, DefaultThresholds(GetParam()), {}, &map_), 0);
  EXPECT_EQ(b->NumObservations(), 1);
}

INSTANTIATE_TEST_SUITE_P(BothDescriptors, FuseTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam
