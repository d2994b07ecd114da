#include "dfslam/map/keyframe.h"

#include <gtest/gtest.h>

#include <map>

#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::MakeKeyFrame;

// Builds points observed by chosen keyframes, at fresh keypoint indices of each.
class SceneBuilder {
 public:
  explicit SceneBuilder(Map* map) : map_(map) {}
  void Share(const std::vector<std::shared_ptr<KeyFrame>>& keyframes, int count) {
    for (int c = 0; c < count; ++c) {
      auto point = map_->NewMapPoint(Eigen::Vector3d(0.1 * c, 0.2, 3.0), keyframes.front());
      for (const auto& kf : keyframes) Associate(kf, next_index_[kf->id()]++, point);
      map_->AddMapPoint(point);
    }
  }

 private:
  Map* map_;
  std::map<KeyFrameId, int> next_index_;
};

std::vector<KeyFrameId> Ids(const std::vector<std::shared_ptr<KeyFrame>>& kfs) {
  std::vector<KeyFrameId> ids;
  for (const auto& kf : kfs) ids.push_back(kf->id());
  return ids;
}

TEST(KeyFrame, CovisibilityWeightsAndOrdering) {
  Map map;
  auto a = MakeKeyFrame(map, 100, 1);
  auto b = MakeKeyFrame(map, 100, 2);
  auto c = MakeKeyFrame(map, 100, 3);
  auto d = MakeKeyFrame(map, 100, 4);
  SceneBuilder scene(&map);
  scene.Share({a, b}, 20);
  scene.Share({a, c}, 16);
  scene.Share({b, c}, 5);
  scene.Share({a, b, c}, 3);
  scene.Share({a, d}, 4);
  scene.Share({b, d}, 6);
  for (const auto& kf : {a, b, c, d}) kf->UpdateConnections();

  EXPECT_EQ(a->Weight(b->id()), 23);
  EXPECT_EQ(b->Weight(a->id()), 23);
  EXPECT_EQ(a->Weight(c->id()), 19);
  EXPECT_EQ(c->Weight(a->id()), 19);
  EXPECT_EQ(b->Weight(c->id()), 8);
  EXPECT_EQ(c->Weight(b->id()), 8);
  EXPECT_EQ(a->Weight(d->id()), 4);
  EXPECT_EQ(c->Weight(d->id()), 0);

  // Edges: weight >= 15, or only the best one when none reaches it.
  EXPECT_EQ(Ids(a->OrderedCovisibles()), (std::vector<KeyFrameId>{b->id(), c->id()}));
  EXPECT_EQ(Ids(b->OrderedCovisibles()), (std::vector<KeyFrameId>{a->id()}));
  EXPECT_EQ(Ids(c->OrderedCovisibles()), (std::vector<KeyFrameId>{a->id()}));
  EXPECT_EQ(Ids(d->OrderedCovisibles()), (std::vector<KeyFrameId>{b->id()}));
  EXPECT_EQ(Ids(a->BestCovisibles(1)), (std::vector<KeyFrameId>{b->id()}));
  EXPECT_EQ(Ids(a->BestCovisibles(10)).size(), 2u);
  EXPECT_EQ(Ids(a->CovisiblesByWeight(20)), (std::vector<KeyFrameId>{b->id()}));
  EXPECT_EQ(Ids(a->CovisiblesByWeight(19)), (std::vector<KeyFrameId>{b->id(), c->id()}));
  EXPECT_TRUE(a->CovisiblesByWeight(24).empty());
  // Connected (any weight) is wider than the edges.
  EXPECT_EQ(Ids(b->ConnectedKeyFrames()), (std::vector<KeyFrameId>{a->id(), c->id(), d->id()}));

  // Map as the keyframe database's CovisibilityProvider.
  EXPECT_EQ(map.BestCovisibles(a->id(), 1), (std::vector<KeyFrameId>{b->id()}));
  EXPECT_TRUE(map.IsConnected(b->id(), d->id()));
  EXPECT_FALSE(map.IsConnected(c->id(), d->id()));
  EXPECT_TRUE(map.BestCovisibles(12345, 3).empty());

  // Spanning tree parents: the older keyframe sharing the most points.
  EXPECT_EQ(a->parent(), nullptr);
  EXPECT_EQ(b->parent(), a);
  EXPECT_EQ(c->parent(), a);
  EXPECT_EQ(d->parent(), b);
  EXPECT_EQ(Ids(a->Children()), (std::vector<KeyFrameId>{b->id(), c->id()}));
  EXPECT_EQ(a->TrackedMapPoints(0), 43);
  EXPECT_EQ(a->MapPoints().size(), 43u);
}

TEST(KeyFrame, SetBadFlagReparentsChildrenToBestCovisibleCandidate) {
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> k;
  for (int i = 0; i < 5; ++i) {
    k.push_back(MakeKeyFrame(
        map, 200, 10 + i, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0, 0))));
  }
  SceneBuilder scene(&map);
  scene.Share({k[0], k[1]}, 30);
  scene.Share({k[1], k[2]}, 25);
  scene.Share({k[0], k[2]}, 20);
  scene.Share({k[1], k[3]}, 30);
  scene.Share({k[2], k[3]}, 18);
  scene.Share({k[0], k[3]}, 10);
  scene.Share({k[2], k[4]}, 20);
  for (const auto& kf : k) kf->UpdateConnections();
  ASSERT_EQ(k[1]->parent(), k[0]);
  ASSERT_EQ(k[2]->parent(), k[1]);
  ASSERT_EQ(k[3]->parent(), k[1]);
  ASSERT_EQ(k[4]->parent(), k[2]);

  EXPECT_FALSE(k[0]->SetBadFlag());  // the root stays
  EXPECT_FALSE(k[0]->IsBad());

  const Rigid3d expected_cam_from_parent = k[1]->cam_from_world() * k[0]->world_from_cam();
  ASSERT_TRUE(k[1]->SetBadFlag());
  EXPECT_TRUE(k[1]->IsBad());
  // k2 links to the candidate k0 with weight 20 (k3 only with 10, not an edge): k2 -> k0.
  // Then k3's best link into {k0, k2} is k2 (18): k3 -> k2. k4 keeps k2.
  EXPECT_EQ(k[2]->parent(), k[0]);
  EXPECT_EQ(k[3]->parent(), k[2]);
  EXPECT_EQ(k[4]->parent(), k[2]);
  EXPECT_EQ(Ids(k[0]->Children()), (std::vector<KeyFrameId>{k[2]->id()}));
  EXPECT_EQ(Ids(k[2]->Children()), (std::vector<KeyFrameId>{k[3]->id(), k[4]->id()}));
  EXPECT_TRUE(k[1]->Children().empty());
  EXPECT_NEAR((k[1]->cam_from_parent().translation - expected_cam_from_parent.translation).norm(),
              0.0, 1e-12);
  // Gone from the graph and from its points.
  for (int i : {0, 2, 3}) {
    EXPECT_EQ(k[i]->Weight(k[1]->id()), 0) << i;
    for (const auto& kf : k[i]->OrderedCovisibles()) EXPECT_NE(kf, k[1]);
  }
  EXPECT_TRUE(k[1]->MapPoints().empty());
  for (const auto& point : map.MapPoints()) EXPECT_FALSE(point->IsInKeyFrame(k[1]->id()));
  // Points seen only by k1 and one other keyframe are now bad (<= 2 observations).
  int bad = 0;
  for (const auto& point : map.MapPoints()) bad += point->IsBad() ? 1 : 0;
  EXPECT_EQ(bad, 30 + 25 + 30);
  EXPECT_EQ(k[0]->MapPoints().size(), 30u);  // 20 with k2, 10 with k3
}

TEST(KeyFrame, NotEraseDefersTheBadFlag) {
  Map map;
  auto a = MakeKeyFrame(map, 50, 1);
  auto b = MakeKeyFrame(map, 50, 2);
  SceneBuilder scene(&map);
  scene.Share({a, b}, 20);
  a->UpdateConnections();
  b->UpdateConnections();
  b->SetNotErase();
  EXPECT_FALSE(b->SetBadFlag());
  EXPECT_FALSE(b->IsBad());
  b->SetErase();  // carries out the deferred request
  EXPECT_TRUE(b->IsBad());
  EXPECT_TRUE(a->Children().empty());
}

TEST(KeyFrame, CopiesFramePoseAndSharesFeatures) {
  Map map;
  Frame frame = Frame::Monocular(42, 4.2, map_testing::RandomFeatures(10, 3),
                                 map_testing::TestCamera(), map_testing::TestScales());
  const Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(1, 2, 3));
  frame.SetPose(pose);
  auto kf = map.NewKeyFrame(frame);
  EXPECT_EQ(kf->frame_index(), 42u);
  EXPECT_EQ(kf->timestamp(), 4.2);
  EXPECT_EQ(&kf->features(), &frame.features());
  EXPECT_NEAR((kf->CameraCenter() - pose.Inverse().translation).norm(), 0.0, 1e-12);
  EXPECT_EQ(kf->SceneMedianDepth(), -1.0);
}

}  // namespace
}  // namespace dfslam
