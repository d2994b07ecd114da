// The multi-map store of Map (issue 15): map ids of new keyframes, new maps, relabelling on a
// merge (origins, active map, merge count) and Clear().
#include <gtest/gtest.h>

#include <memory>

#include "dfslam/map/map.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::MakeKeyFrame;

TEST(MultiMapStore, NewKeyFramesJoinTheActiveMap) {
  Map map;
  EXPECT_EQ(map.active_map_id(), 0);
  EXPECT_EQ(map.num_maps_created(), 1);
  auto a = MakeKeyFrame(map, 20, 1);
  map.AddKeyFrameOrigin(a);
  auto b = MakeKeyFrame(map, 20, 2);
  EXPECT_EQ(a->map_id(), 0);
  EXPECT_EQ(b->map_id(), 0);
  EXPECT_EQ(map.StartNewMap(), 1);
  EXPECT_EQ(map.active_map_id(), 1);
  EXPECT_EQ(map.num_maps_created(), 2);
  auto c = MakeKeyFrame(map, 20, 3);
  map.AddKeyFrameOrigin(c);
  EXPECT_EQ(c->map_id(), 1);
  EXPECT_EQ(map.NumKeyFramesOfMap(0), 2u);
  EXPECT_EQ(map.NumKeyFramesOfMap(1), 1u);
  ASSERT_EQ(map.KeyFramesOfMap(1).size(), 1u);
  EXPECT_EQ(map.KeyFramesOfMap(1)[0]->id(), c->id());
  map.SetActiveMap(0);
  EXPECT_EQ(MakeKeyFrame(map, 20, 4)->map_id(), 0);
}

TEST(MultiMapStore, RelabelMovesKeyFramesDropsTheOriginAndFollowsTheActiveMap) {
  Map map;
  auto a = MakeKeyFrame(map, 20, 1);
  map.AddKeyFrameOrigin(a);
  map.StartNewMap();
  auto b = MakeKeyFrame(map, 20, 2);
  auto c = MakeKeyFrame(map, 20, 3);
  map.AddKeyFrameOrigin(b);
  ASSERT_EQ(map.KeyFrameOrigins().size(), 2u);
  map.RelabelMap(/*from=*/1, /*into=*/0);
  EXPECT_EQ(b->map_id(), 0);
  EXPECT_EQ(c->map_id(), 0);
  EXPECT_EQ(map.NumKeyFramesOfMap(0), 3u);
  EXPECT_EQ(map.NumKeyFramesOfMap(1), 0u);
  EXPECT_EQ(map.active_map_id(), 0);  // the merged map was the active one
  EXPECT_EQ(map.num_merges(), 1);
  ASSERT_EQ(map.KeyFrameOrigins().size(), 1u);
  EXPECT_EQ(map.KeyFrameOrigins()[0]->id(), a->id());
  // A merge of an inactive map leaves the active map alone.
  map.StartNewMap();  // 2
  auto d = MakeKeyFrame(map, 20, 4);
  map.StartNewMap();  // 3
  map.RelabelMap(2, 0);
  EXPECT_EQ(d->map_id(), 0);
  EXPECT_EQ(map.active_map_id(), 3);
  EXPECT_EQ(map.num_merges(), 2);
}

TEST(MultiMapStore, ClearReturnsToOneMap) {
  Map map;
  MakeKeyFrame(map, 20, 1);
  map.StartNewMap();
  map.StartNewMap();
  map.RelabelMap(2, 1);
  map.Clear();
  EXPECT_EQ(map.active_map_id(), 0);
  EXPECT_EQ(map.num_maps_created(), 1);
  EXPECT_EQ(map.num_merges(), 0);
  EXPECT_EQ(MakeKeyFrame(map, 20, 2)->map_id(), 0);
}

TEST(MultiMapStore, MapScaleDefaultsToOne) {
  Map map;
  auto a = MakeKeyFrame(map, 20, 1);
  EXPECT_DOUBLE_EQ(a->map_scale(), 1.0);
  a->SetMapScale(2.5);
  EXPECT_DOUBLE_EQ(a->map_scale(), 2.5);
}

}  // namespace
}  // namespace dfslam
