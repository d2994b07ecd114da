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

TEST_P(LostTest, MonocularLostRightAfterInitialisationRequestsAReset) {
  WorldOptions world;
  world.type = GetParam();
  world.min_size = 0.05;
  world.max_size = 0.5;
  world.num_points = 3000;
  TrackingRig rig(world, SensorType::kMonocular);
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

INSTANTIATE_TEST_SUITE_P(Descriptors, LostTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
