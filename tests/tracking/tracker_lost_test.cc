// Tracking lost: a frame that sees nothing mapped ends in kLost without touching the map.
#include <gtest/gtest.h>

#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

Rigid3d Pose(int k) { return CameraPose(Eigen::Vector3d(0.02 * k, 0.0, 0.0), 0.1 * k); }

class LostTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(LostTest, RgbdFrameSeeingNothingMappedIsLostAndTheMapIsUntouched) {
  WorldOptions world;
  world.type = GetParam();
  TrackingRig rig(world, SensorType::kRgbd);
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(rig.Step(rig.MakeFrame(k, Pose(k))));
  ASSERT_EQ(rig.tracker().state(), TrackingState::kOk);
  const MapSnapshot before = MapSnapshot::Of(rig.map());
  const size_t database_size = rig.database().size();

  EXPECT_FALSE(rig.tracker().Track(rig.ClutterFrame(10)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kLost);
  EXPECT_FALSE(rig.tracker().reset_requested());  // only monocular maps ask for a reset
  EXPECT_EQ(rig.mapper().KeyFramesInQueue(), 0u);
  EXPECT_TRUE(MapSnapshot::Of(rig.map()) == before);
  EXPECT_EQ(rig.database().size(), database_size);
  ASSERT_EQ(rig.tracker().frame_records().size(), 11u);
  EXPECT_EQ(rig.tracker().frame_records().back().state, TrackingState::kLost);
  EXPECT_EQ(rig.tracker().frame_records().back().reference, nullptr);

  // Another frame seeing nothing: still lost (relocalization fails), still without touching the
  // map. (Relocalization at mapped places: relocalization_test.cc.)
  EXPECT_FALSE(rig.Step(rig.ClutterFrame(11)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kLost);
  EXPECT_TRUE(MapSnapshot::Of(rig.map()) == before);

  // Reset forgets the tracker's state; a new map can start.
  rig.tracker().Reset();
  EXPECT_EQ(rig.tracker().state(), TrackingState::kNoImagesYet);
  EXPECT_TRUE(rig.tracker().frame_records().empty());
  EXPECT_FALSE(rig.tracker().last_frame().has_value());
}

WorldOptions SmallWorld(DescriptorType type) {
  WorldOptions world;
  world.type = type;
  world.min_size = 0.05;
  world.max_size = 0.5;
  world.num_points = 3000;
  return world;
}

// ORB-SLAM2's rule (Tracking.multiMap: 0): a monocular map lost right after initialisation asks
// for a reset.
TEST_P(LostTest, MonocularLostRightAfterInitialisationRequestsAResetWithoutMultiMap) {
  TrackerOptions options = RigTrackerOptions(SensorType::kMonocular, GetParam());
  options.multi_map = false;
  TrackingRig rig(SmallWorld(GetParam()), SensorType::kMonocular, &options);
  int k = 0;
  for (; k < 25 && rig.tracker().state() != TrackingState::kOk; ++k) {
    rig.Step(rig.MakeFrame(k, Pose(k)));
  }
  ASSERT_EQ(rig.tracker().state(), TrackingState::kOk);
  const MapSnapshot before = MapSnapshot::Of(rig.map());
  EXPECT_FALSE(rig.Step(rig.ClutterFrame(k)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kLost);
  EXPECT_TRUE(rig.tracker().reset_requested());
  EXPECT_TRUE(MapSnapshot::Of(rig.map()) == before);
  // The flag describes the last Track call only.
  rig.tracker().Reset();
  EXPECT_FALSE(rig.tracker().reset_requested());
}

// Multi-map store (default): the small map is given up at once and kept, no reset; the next
// frames initialise a new map (id 1) whose keyframes are apart from the first map's, and the
// frame records of the first map keep their poses.
TEST_P(LostTest, MonocularLostRightAfterInitialisationStartsANewMap) {
  TrackerOptions options = RigTrackerOptions(SensorType::kMonocular, GetParam());
  options.relocalization.min_inliers = 1000000;  // the first map can never come back
  TrackingRig rig(SmallWorld(GetParam()), SensorType::kMonocular, &options);
  int k = 0;
  for (; k < 25 && rig.tracker().state() != TrackingState::kOk; ++k) {
    rig.Step(rig.MakeFrame(k, Pose(k)));
  }
  ASSERT_EQ(rig.tracker().state(), TrackingState::kOk);
  const size_t first_keyframes = rig.map().NumKeyFrames();
  const MapSnapshot before = MapSnapshot::Of(rig.map());
  int tracked_before = 0;
  for (const FrameRecord& r : rig.tracker().frame_records()) {
    tracked_before += r.state == TrackingState::kOk ? 1 : 0;
  }
  EXPECT_FALSE(rig.Step(rig.ClutterFrame(k)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kNotInitialized);
  EXPECT_FALSE(rig.tracker().reset_requested());
  EXPECT_TRUE(MapSnapshot::Of(rig.map()) == before);
  int j = k + 1;
  for (; j < k + 40 && rig.tracker().state() != TrackingState::kOk; ++j) {
    rig.Step(rig.MakeFrame(j, Pose(j)));
  }
  ASSERT_EQ(rig.tracker().state(), TrackingState::kOk);
  EXPECT_EQ(rig.map().num_maps_created(), 2);
  EXPECT_EQ(rig.map().NumKeyFramesOfMap(0), first_keyframes);
  EXPECT_GE(rig.map().NumKeyFramesOfMap(1), 1u);
  EXPECT_EQ(rig.map().active_map_id(), rig.tracker().last_frame()->reference_keyframe()->map_id());
  int tracked_after = 0;
  for (const FrameRecord& r : rig.tracker().frame_records()) {
    tracked_after += r.state == TrackingState::kOk ? 1 : 0;
  }
  EXPECT_GT(tracked_after, tracked_before);  // nothing recorded before the loss was dropped
}

// Coming back to the mapped place while no new map exists yet reactivates the first map.
TEST_P(LostTest, MonocularLostThenBackReactivatesTheMap) {
  TrackingRig rig(SmallWorld(GetParam()), SensorType::kMonocular);
  int k = 0;
  for (; k < 25 && rig.tracker().state() != TrackingState::kOk; ++k) {
    rig.Step(rig.MakeFrame(k, Pose(k)));
  }
  ASSERT_EQ(rig.tracker().state(), TrackingState::kOk);
  EXPECT_FALSE(rig.Step(rig.ClutterFrame(k)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kNotInitialized);
  EXPECT_TRUE(rig.Step(rig.MakeFrame(k + 1, Pose(k - 1))));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kOk);
  EXPECT_EQ(rig.map().num_maps_created(), 1);
  EXPECT_EQ(rig.map().active_map_id(), 0);
  EXPECT_EQ(rig.tracker().num_relocalizations(), 1);
}

INSTANTIATE_TEST_SUITE_P(Descriptors, LostTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
