#include "dfslam/map/map.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>

#include "dfslam/vocabulary/keyframe_database.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::MakeKeyFrame;

TEST(Map, IssuesUniqueIncreasingIdsPerMap) {
  Map a, b;
  std::vector<KeyFrameId> ids_a, ids_b;
  for (int i = 0; i < 5; ++i) ids_a.push_back(MakeKeyFrame(a, 10, i)->id());
  for (int i = 0; i < 3; ++i) ids_b.push_back(MakeKeyFrame(b, 10, i)->id());
  EXPECT_EQ(ids_a, (std::vector<KeyFrameId>{0, 1, 2, 3, 4}));
  EXPECT_EQ(ids_b, (std::vector<KeyFrameId>{0, 1, 2}));  // independent of map a
  EXPECT_EQ(a.MaxKeyFrameId(), 4u);
  EXPECT_EQ(a.NumKeyFrames(), 5u);

  auto kf = a.GetKeyFrame(2);
  ASSERT_NE(kf, nullptr);
  std::vector<MapPointId> point_ids;
  for (int i = 0; i < 4; ++i) {
    auto p = a.NewMapPoint(Eigen::Vector3d(i, 0, 1), kf);
    a.AddMapPoint(p);
    point_ids.push_back(p->id());
  }
  EXPECT_EQ(point_ids, (std::vector<MapPointId>{0, 1, 2, 3}));
  EXPECT_EQ(b.NewMapPoint(Eigen::Vector3d::Zero(), b.GetKeyFrame(0))->id(), 0u);

  a.EraseKeyFrame(2);
  a.EraseMapPoint(1);
  a.EraseMapPoint(99);  // unknown: no-op
  EXPECT_EQ(a.GetKeyFrame(2), nullptr);
  EXPECT_EQ(kf->id(), 2u);  // still alive through our reference
  EXPECT_EQ(a.NumMapPoints(), 3u);
  std::vector<MapPointId> left;
  for (const auto& p : a.MapPoints()) left.push_back(p->id());
  EXPECT_EQ(left, (std::vector<MapPointId>{0, 2, 3}));
  std::vector<KeyFrameId> kf_left;
  for (const auto& k : a.KeyFrames()) kf_left.push_back(k->id());
  EXPECT_EQ(kf_left, (std::vector<KeyFrameId>{0, 1, 3, 4}));

  // Ids are never reused, not even after Clear().
  a.Clear();
  EXPECT_EQ(a.NumKeyFrames(), 0u);
  EXPECT_EQ(a.NumMapPoints(), 0u);
  EXPECT_EQ(a.MaxKeyFrameId(), kInvalidKeyFrameId);
  EXPECT_EQ(MakeKeyFrame(a, 10, 9)->id(), 5u);
  EXPECT_EQ(a.NewMapPoint(Eigen::Vector3d::Zero(), kf)->id(), 4u);
}

TEST(Map, ReferencePointsOriginsAndBigChanges) {
  Map map;
  auto kf = MakeKeyFrame(map, 10, 1);
  auto p = map.NewMapPoint(Eigen::Vector3d(0, 0, 1), kf);
  map.SetReferenceMapPoints({p});
  map.AddKeyFrameOrigin(kf);
  ASSERT_EQ(map.ReferenceMapPoints().size(), 1u);
  EXPECT_EQ(map.ReferenceMapPoints()[0], p);
  EXPECT_EQ(map.KeyFrameOrigins().size(), 1u);
  EXPECT_EQ(map.BigChangeIndex(), 0);
  map.InformBigChange();
  EXPECT_EQ(map.BigChangeIndex(), 1);
  { std::lock_guard<std::mutex> lock(map.update_mutex()); }
}

TEST(Map, ServesTheKeyFrameDatabase) {
  Map map;
  auto a = MakeKeyFrame(map, 60, 1);
  auto b = MakeKeyFrame(map, 60, 2);
  auto c = MakeKeyFrame(map, 60, 3);
  for (int i = 0; i < 20; ++i) {
    auto p = map.NewMapPoint(Eigen::Vector3d(0, 0, 1), a);
    Associate(a, i, p);
    Associate(b, i, p);
    map.AddMapPoint(p);
  }
  a->UpdateConnections();
  b->UpdateConnections();
  KeyFrameDatabase db(10);
  const BowVector bow = BowVector::FromWeights({{1, 1.0}, {2, 1.0}});
  db.Add(a->id(), bow);
  db.Add(b->id(), bow);
  db.Add(c->id(), BowVector::FromWeights({{1, 1.0}, {3, 1.0}}));
  // a's loop candidates exclude b (connected through the map) but may include c.
  const auto candidates = db.DetectLoopCandidates(a->id(), bow, 0.0, map);
  for (const auto& candidate : candidates) EXPECT_NE(candidate.id, b->id());
  EXPECT_EQ(candidates.size(), 1u);
}

// Concurrent readers and one writer: no crash, no deadlock, consistent graph at the end.
TEST(Map, ConcurrentReadersAndWriterSmoke) {
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (int i = 0; i < 6; ++i) kfs.push_back(MakeKeyFrame(map, 400, 20 + i));
  std::atomic<bool> stop{false};
  std::atomic<long> reads{0};
  std::atomic<long> passes{0};
  auto reader = [&]() {
    do {  // at least one full pass, however the threads are scheduled
      ++passes;
      for (const auto& kf : map.KeyFrames()) {
        for (const auto& other : kf->OrderedCovisibles()) reads += other->Weight(kf->id()) >= 0;
        for (const auto& p : kf->MapPoints()) {
          reads += static_cast<long>(p->Observations().size());
          (void)p->descriptor();
          (void)p->PredictScale(1.0);
          (void)p->position();
        }
        (void)kf->cam_from_world();
        (void)map.BestCovisibles(kf->id(), 3);
      }
    } while (!stop.load());
  };
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) readers.emplace_back(reader);
  int next_index = 0;
  for (int round = 0; round < 300; ++round) {
    const int index = next_index++ % 400;
    auto p = map.NewMapPoint(Eigen::Vector3d(0.01 * round, 0, 2), kfs[round % 6]);
    for (int k = 0; k < 3; ++k) Associate(kfs[(round + k) % 6], index, p);
    map.AddMapPoint(p);
    p->ComputeDistinctiveDescriptor();
    p->UpdateNormalAndDepth();
    kfs[round % 6]->UpdateConnections(5);
    kfs[round % 6]->SetPose(
        Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.001 * round)));
    if (round % 7 == 0) {
      p->SetBadFlag();
      map.EraseMapPoint(p->id());
    }
  }
  stop = true;
  for (auto& t : readers) t.join();
  EXPECT_GE(passes.load(), 3);
  for (const auto& kf : kfs) kf->UpdateConnections(5);
  for (const auto& a : kfs) {
    for (const auto& b : kfs) {
      if (a != b) {
        EXPECT_EQ(a->Weight(b->id()), b->Weight(a->id()));
      }
    }
  }
}

}  // namespace
}  // namespace dfslam

namespace dfslam {
namespace {

// Keyframe culling (graph surgery) while readers walk the graph and the tree.
TEST(Map, CullingWhileReadingKeepsTheTreeConsistent) {
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (int i = 0; i < 10; ++i) kfs.push_back(MakeKeyFrame(map, 1000, 40 + i));
  int index = 0;
  for (int i = 0; i < 10; ++i) {
    for (int j = i + 1; j < std::min(10, i + 4); ++j) {
      for (int c = 0; c < 20 + 5 * (j - i); ++c) {
        auto p = map.NewMapPoint(Eigen::Vector3d(0, 0, 2), kfs[i]);
        ASSERT_LT(index, 1000);  // one fresh keypoint index per point in every keyframe
        for (int k : {i, j, (j + 1) % 10}) Associate(kfs[k], index, p);
        ++index;
        map.AddMapPoint(p);
      }
    }
  }
  for (const auto& kf : kfs) kf->UpdateConnections();
  std::atomic<bool> stop{false};
  std::atomic<long> visits{0};
  std::atomic<long> passes{0};
  auto reader = [&]() {
    do {
      ++passes;
      for (const auto& kf : map.KeyFrames()) {
        for (auto parent = kf->parent(); parent != nullptr; parent = parent->parent()) ++visits;
        for (const auto& child : kf->Children()) visits += child->IsBad() ? 0 : 1;
        for (const auto& other : kf->BestCovisibles(5)) visits += other->Weight(kf->id()) > 0;
        visits += kf->TrackedMapPoints(2);
      }
    } while (!stop.load());
  };
  std::thread r1(reader), r2(reader);
  for (int i : {3, 1, 5, 7, 2}) {
    if (kfs[i]->SetBadFlag()) map.EraseKeyFrame(kfs[i]->id());
    for (const auto& p : map.MapPoints()) {
      if (p->IsBad()) map.EraseMapPoint(p->id());
    }
  }
  stop = true;
  r1.join();
  r2.join();
  EXPECT_GE(passes.load(), 2);
  EXPECT_GT(visits.load(), 0);
  EXPECT_EQ(map.NumKeyFrames(), 5u);
  for (const auto& kf : map.KeyFrames()) {
    EXPECT_FALSE(kf->IsBad());
    const auto parent = kf->parent();
    if (kf->id() == 0) {
      EXPECT_EQ(parent, nullptr);
      continue;
    }
    ASSERT_NE(parent, nullptr) << kf->id();
    EXPECT_FALSE(parent->IsBad()) << kf->id();
    EXPECT_TRUE(parent->HasChild(kf->id())) << kf->id();
    for (const auto& other : kf->ConnectedKeyFrames()) EXPECT_FALSE(other->IsBad());
  }
  for (const auto& p : map.MapPoints()) {
    for (const auto& obs : p->Observations()) EXPECT_FALSE(obs.keyframe->IsBad());
  }
}

}  // namespace
}  // namespace dfslam
