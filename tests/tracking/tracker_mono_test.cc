// Monocular initialisation and tracking on synthetic frames with the real LocalMapper.
#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/map/map_point.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

// Sideways motion, 2 cm per frame, with a slight forward drift and yaw.
Rigid3d SidewaysPose(int k) {
  return CameraPose(Eigen::Vector3d(0.02 * k, 0.0, 0.003 * k), 0.1 * k);
}

WorldOptions MonoWorld(DescriptorType type) {
  WorldOptions world;
  world.type = type;
  world.min_size = 0.05;  // more level-0 keypoints: the initialisation search uses only those
  world.max_size = 0.5;
  world.num_points = 3000;
  return world;
}

class MonocularTrackingTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(MonocularTrackingTest, InitialisesOnSidewaysMotionAndTracks) {
  TrackingRig rig(MonoWorld(GetParam()), SensorType::kMonocular);
  int initialised_at = -1;
  // Track without local mapping until the map exists, to see it as the initialiser made it.
  for (int k = 0; k < 25 && initialised_at < 0; ++k) {
    if (rig.tracker().Track(rig.MakeFrame(k, SidewaysPose(k)))) initialised_at = k;
  }
  ASSERT_GT(initialised_at, 0) << "no initialisation within 25 frames";
  EXPECT_EQ(rig.map().NumKeyFrames(), 2u);
  EXPECT_GE(rig.map().NumMapPoints(), 100u);
  const std::vector<std::shared_ptr<KeyFrame>> keyframes = rig.map().KeyFrames();
  ASSERT_EQ(keyframes.size(), 2u);
  EXPECT_EQ(keyframes[0]->frame_index(), 0u);  // the first frame is the reference
  EXPECT_NEAR(keyframes[0]->SceneMedianDepth(), 1.0, 1e-9);
  EXPECT_LT(keyframes[0]->cam_from_world().translation.norm(), 1e-12);
  // Scale: the true baseline over the estimated one; the true median depth must agree.
  const Rigid3d truth_rel = SidewaysPose(initialised_at) * SidewaysPose(0).Inverse();
  const double scale =
      truth_rel.translation.norm() / keyframes[1]->cam_from_world().translation.norm();
  std::vector<double> true_depths;
  for (const auto& point : keyframes[0]->MapPoints()) {
    true_depths.push_back(point->position().z() * scale);
  }
  std::sort(true_depths.begin(), true_depths.end());
  const double median_true = true_depths[(true_depths.size() - 1) / 2];
  EXPECT_GT(median_true, 1.5);
  EXPECT_LT(median_true, 5.5);
  // The record of the reference frame got the first keyframe's pose.
  EXPECT_EQ(rig.tracker().frame_records()[0].reference, keyframes[0]);
  EXPECT_EQ(rig.mapper().ProcessQueue(), 2);

  // Keep tracking: keyframes follow, the trajectory matches the truth up to the fixed scale.
  const int last = initialised_at + 40;
  double max_error = 0.0;
  for (int k = initialised_at + 1; k <= last; ++k) {
    const std::optional<Rigid3d> pose = rig.Step(rig.MakeFrame(k, SidewaysPose(k)));
    ASSERT_TRUE(pose.has_value()) << "frame " << k << " lost";
    const Eigen::Vector3d truth = (SidewaysPose(0) * Center(SidewaysPose(k)));
    max_error = std::max(max_error, (Center(*pose) * scale - truth).norm());
  }
  const double travelled = 0.02 * last;
  std::printf(
      "[%s] initialised at frame %d with %zu points; %zu keyframes after %d frames; max "
      "error %.4f m over %.2f m (scale from the initial baseline)\n",
      DescriptorTypeName(GetParam()), initialised_at, keyframes[0]->MapPoints().size(),
      rig.map().NumKeyFrames(), last + 1, max_error, travelled);
  EXPECT_GE(rig.map().NumKeyFrames(), 4u);
  EXPECT_LT(max_error, 0.05 * travelled);
}

TEST_P(MonocularTrackingTest, StaticCameraMakesNoMap) {
  TrackingRig rig(MonoWorld(GetParam()), SensorType::kMonocular);
  for (int k = 0; k < 15; ++k) {
    EXPECT_FALSE(rig.Step(rig.MakeFrame(k, SidewaysPose(0))));
    EXPECT_EQ(rig.tracker().state(), TrackingState::kNotInitialized);
  }
  EXPECT_EQ(rig.map().NumKeyFrames(), 0u);
  EXPECT_EQ(rig.map().NumMapPoints(), 0u);
  EXPECT_EQ(rig.map().MaxKeyFrameId(), kInvalidKeyFrameId);
  for (const FrameRecord& record : rig.tracker().frame_records()) {
    EXPECT_EQ(record.reference, nullptr);
  }
}

INSTANTIATE_TEST_SUITE_P(Descriptors, MonocularTrackingTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
