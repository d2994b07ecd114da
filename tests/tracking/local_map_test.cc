// The local map (ORB-SLAM2 UpdateLocalKeyFrames / UpdateLocalPoints) and SearchLocalPoints.
#include "tracking/local_map.h"

#include <gtest/gtest.h>

#include <set>

#include "dfslam/map/map_point.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

Rigid3d Pose(int k) { return CameraPose(Eigen::Vector3d(0.04 * k, 0.0, 0.0), 0.3 * k); }

// One 50-frame RGB-D run shared by the tests (they only read its map and last frame, apart from
// visibility counters).
class LocalMapTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rig_ = new TrackingRig(WorldOptions(), SensorType::kRgbd);
    for (int k = 0; k < 50; ++k) ASSERT_TRUE(rig_->Step(rig_->MakeFrame(k, Pose(k))));
  }
  static void TearDownTestSuite() {
    delete rig_;
    rig_ = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(rig_, nullptr);
    ASSERT_EQ(rig_->tracker().state(), TrackingState::kOk);
    ASSERT_GE(rig_->map().NumKeyFrames(), 4u);
  }
  static TrackingRig* rig_;
};

TrackingRig* LocalMapTest::rig_ = nullptr;

TEST_F(LocalMapTest, KeyFramesPointsAndReference) {
  Frame frame = *rig_->tracker().last_frame();
  const tracking::LocalMap local = tracking::BuildLocalMap(TrackingStepOptions(), &frame);
  // Every keyframe observing a frame point is in, and the reference shares the most.
  std::map<KeyFrameId, int> shared;
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.map_point(i) == nullptr) continue;
    for (const Observation& o : frame.map_point(i)->Observations()) ++shared[o.keyframe->id()];
  }
  std::set<KeyFrameId> ids;
  for (const auto& kf : local.keyframes) {
    EXPECT_TRUE(ids.insert(kf->id()).second) << "keyframe twice";
    EXPECT_FALSE(kf->IsBad());
  }
  int best = 0;
  for (const auto& [id, count] : shared) {
    EXPECT_EQ(ids.count(id), 1u);
    best = std::max(best, count);
  }
  ASSERT_NE(local.reference, nullptr);
  EXPECT_EQ(shared[local.reference->id()], best);
  // Points: exactly the distinct non-bad points of the local keyframes.
  std::set<MapPointId> expected;
  for (const auto& kf : local.keyframes) {
    for (const auto& p : kf->MapPoints()) expected.insert(p->id());
  }
  std::set<MapPointId> got;
  for (const auto& p : local.points) EXPECT_TRUE(got.insert(p->id()).second) << "point twice";
  EXPECT_EQ(got, expected);
}

TEST_F(LocalMapTest, KeyFrameLimitStopsTheNeighbours) {
  Frame frame = *rig_->tracker().last_frame();
  TrackingStepOptions options;
  const tracking::LocalMap full = tracking::BuildLocalMap(options, &frame);
  options.local_max_keyframes = 1;
  const tracking::LocalMap first_level = tracking::BuildLocalMap(options, &frame);
  std::set<KeyFrameId> observing;
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.map_point(i) == nullptr) continue;
    for (const Observation& o : frame.map_point(i)->Observations())
      observing.insert(o.keyframe->id());
  }
  EXPECT_EQ(first_level.keyframes.size(), observing.size());  // all first-level, no neighbours
  EXPECT_GE(full.keyframes.size(), first_level.keyframes.size());
}

TEST_F(LocalMapTest, EmptyFrameHasNoLocalMap) {
  Frame frame = rig_->ClutterFrame(100);
  frame.SetPose(rig_->tracker().last_frame()->cam_from_world());
  const tracking::LocalMap local = tracking::BuildLocalMap(TrackingStepOptions(), &frame);
  EXPECT_TRUE(local.keyframes.empty());
  EXPECT_TRUE(local.points.empty());
  EXPECT_EQ(local.reference, nullptr);
}

// From the true pose and the motion-model matches removed, the local-map search finds the
// frame's points again; points it predicted visible get counted.
TEST_F(LocalMapTest, SearchLocalPointsRecoversMatches) {
  const Frame& tracked = *rig_->tracker().last_frame();
  Frame frame = rig_->MakeFrame(50, Pose(50));
  frame.SetPose(tracked.cam_from_world());
  // Seed the frame with one tracked point so the local map is that of the last frame.
  for (int i = 0; i < tracked.size(); ++i) {
    if (tracked.map_point(i) != nullptr) {
      frame.SetMapPoint(0, tracked.map_point(i));
      break;
    }
  }
  const tracking::LocalMap local = tracking::BuildLocalMap(TrackingStepOptions(), &frame);
  std::vector<int> visible_before;
  for (const auto& p : local.points) visible_before.push_back(p->visible());
  const TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, DescriptorType::kOrb);
  const int found = tracking::SearchLocalPoints(options, local, {}, &frame);
  EXPECT_GT(found, 300);
  int increased = 0;
  for (size_t k = 0; k < local.points.size(); ++k) {
    increased += local.points[k]->visible() > visible_before[k] ? 1 : 0;
  }
  EXPECT_GE(increased, found);
  // Skipped points are not searched.
  Frame again = rig_->MakeFrame(50, Pose(50));
  again.SetPose(tracked.cam_from_world());
  const int found_skipping = tracking::SearchLocalPoints(options, local, local.points, &again);
  EXPECT_EQ(found_skipping, 0);
}

}  // namespace
}  // namespace dfslam::tracking_testing
