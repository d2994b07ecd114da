// RGB-D tracking on synthetic frames with the real LocalMapper (deterministic mode).
#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/map_point.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

// Ground truth of frame k of the 60-frame motion: 2 m sideways, 0.4 m forward, a 15 degree yaw
// sweep, some pitch.
Rigid3d MotionPose(int k) {
  const double t = k / 59.0;
  return CameraPose(Eigen::Vector3d(2.0 * t, 0.15 * std::sin(3.0 * t), 0.4 * t),
                    15.0 * std::sin(2.0 * t), 3.0 * std::sin(4.0 * t));
}

class RgbdTrackingTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(RgbdTrackingTest, InitialisesFromTheFirstFrame) {
  WorldOptions world;
  world.type = GetParam();
  TrackingRig rig(world, SensorType::kRgbd);
  Frame frame = rig.MakeFrame(0, CameraPose(Eigen::Vector3d::Zero(), 0.0));
  int with_depth = 0;
  for (int i = 0; i < frame.size(); ++i) with_depth += frame.features().HasDepth(i) ? 1 : 0;
  ASSERT_GT(with_depth, 500);
  EXPECT_EQ(rig.tracker().state(), TrackingState::kNoImagesYet);
  const std::optional<Rigid3d> pose = rig.Step(std::move(frame));
  ASSERT_TRUE(pose.has_value());
  EXPECT_EQ(rig.tracker().state(), TrackingState::kOk);
  EXPECT_LT(pose->translation.norm(), 1e-12);
  EXPECT_LT(RotationAngle(pose->rotation), 1e-12);
  EXPECT_EQ(rig.map().NumKeyFrames(), 1u);
  EXPECT_EQ(static_cast<int>(rig.map().NumMapPoints()), with_depth);
  EXPECT_EQ(rig.map().KeyFrameOrigins().size(), 1u);
  EXPECT_TRUE(rig.database().Contains(rig.map().KeyFrames()[0]->id()));
  ASSERT_EQ(rig.tracker().frame_records().size(), 1u);
  EXPECT_EQ(rig.tracker().frame_records()[0].reference, rig.map().KeyFrames()[0]);
  // Every keypoint with depth has a point at its measured depth.
  const Frame& last = *rig.tracker().last_frame();
  for (int i = 0; i < last.size(); ++i) {
    if (!last.features().HasDepth(i)) continue;
    ASSERT_NE(last.map_point(i), nullptr);
    EXPECT_NEAR(last.map_point(i)->position().z(), last.features().depth(i), 1e-9);
  }
}

TEST_P(RgbdTrackingTest, WaitsForEnoughDepth) {
  WorldOptions world;
  world.type = GetParam();
  TrackingRig rig(world, SensorType::kRgbd);
  EXPECT_FALSE(rig.Step(rig.MakeFrame(0, CameraPose(Eigen::Vector3d::Zero(), 0.0), {}, false)));
  EXPECT_EQ(rig.tracker().state(), TrackingState::kNotInitialized);
  EXPECT_EQ(rig.map().NumKeyFrames(), 0u);
  EXPECT_EQ(rig.map().NumMapPoints(), 0u);
  EXPECT_TRUE(rig.Step(rig.MakeFrame(1, CameraPose(Eigen::Vector3d::Zero(), 0.0))));
  EXPECT_EQ(rig.map().NumKeyFrames(), 1u);
}

TEST_P(RgbdTrackingTest, TracksSixtyFramesOfMotion) {
  WorldOptions world;
  world.type = GetParam();
  TrackingRig rig(world, SensorType::kRgbd);
  double max_error = 0.0;
  for (int k = 0; k < 60; ++k) {
    const Rigid3d truth = MotionPose(k);
    const std::optional<Rigid3d> pose = rig.Step(rig.MakeFrame(k, truth));
    ASSERT_TRUE(pose.has_value()) << "frame " << k << " not tracked";
    max_error = std::max(max_error, (Center(*pose) - Center(truth)).norm());
  }
  const Rigid3d final_pose = rig.tracker().last_frame()->cam_from_world();
  const double final_error = (Center(final_pose) - Center(MotionPose(59))).norm();
  const double final_rotation_deg =
      RotationAngle(final_pose.rotation * MotionPose(59).rotation.conjugate()) * 180.0 / M_PI;
  RecordProperty("final_error_m", std::to_string(final_error));
  RecordProperty("max_error_m", std::to_string(max_error));
  std::printf(
      "[%s] final position error %.4f m, max %.4f m, rotation %.3f deg, %zu keyframes, "
      "%zu points\n",
      DescriptorTypeName(GetParam()), final_error, max_error, final_rotation_deg,
      rig.map().NumKeyFrames(), rig.map().NumMapPoints());
  EXPECT_LT(final_error, 0.02);
  EXPECT_LT(max_error, 0.03);
  EXPECT_LT(final_rotation_deg, 0.5);
  // Keyframes were made as the camera moved, and the trajectory records chain to them.
  EXPECT_GE(rig.map().NumKeyFrames(), 3u);
  const std::vector<FrameRecord>& records = rig.tracker().frame_records();
  ASSERT_EQ(records.size(), 60u);
  for (const FrameRecord& record : records) {
    ASSERT_EQ(record.state, TrackingState::kOk);
    ASSERT_NE(record.reference, nullptr);
  }
  const Rigid3d from_record =
      records.back().cam_from_reference * records.back().reference->cam_from_world();
  EXPECT_LT((from_record.translation - final_pose.translation).norm(), 1e-9);
}

// Deterministic: the same frames give bit-identical poses and maps (tracker and local mapping
// in the caller's thread).
TEST(RgbdDeterminismTest, TwoRunsGiveIdenticalPoses) {
  std::vector<std::vector<Rigid3d>> poses(2);
  std::vector<size_t> points(2);
  for (int run = 0; run < 2; ++run) {
    TrackingRig rig(WorldOptions(), SensorType::kRgbd);
    for (int k = 0; k < 30; ++k) {
      const std::optional<Rigid3d> pose = rig.Step(rig.MakeFrame(k, MotionPose(2 * k)));
      ASSERT_TRUE(pose.has_value());
      poses[run].push_back(*pose);
    }
    points[run] = rig.map().NumMapPoints();
  }
  EXPECT_EQ(points[0], points[1]);
  for (size_t k = 0; k < poses[0].size(); ++k) {
    EXPECT_EQ(poses[0][k].translation, poses[1][k].translation) << k;
    EXPECT_EQ(poses[0][k].rotation.coeffs(), poses[1][k].rotation.coeffs()) << k;
  }
}

// Stereo frames (right coordinates instead of a depth image; motion window 7 instead of 15),
// and RGB-D with ORB-SLAM2's localisation-mode visual-odometry points switched on.
struct Variant {
  SensorType sensor;
  bool visual_odometry_points;
};

class SensorVariantTest : public ::testing::TestWithParam<Variant> {};

TEST_P(SensorVariantTest, TracksSixtyFramesOfMotion) {
  WorldOptions world;
  TrackerOptions options = RigTrackerOptions(GetParam().sensor, world.type);
  options.steps.visual_odometry_points = GetParam().visual_odometry_points;
  TrackingRig rig(world, GetParam().sensor, &options);
  for (int k = 0; k < 60; ++k) {
    ASSERT_TRUE(rig.Step(rig.MakeFrame(k, MotionPose(k)))) << "frame " << k << " not tracked";
    // Temporary points never reach the map or survive into the last frame (which may hold
    // points local mapping culled after the frame was tracked: those are bad).
    const Frame& last = *rig.tracker().last_frame();
    for (int i = 0; i < last.size(); ++i) {
      const std::shared_ptr<MapPoint>& point = last.map_point(i);
      if (point == nullptr || point->IsBad()) continue;
      ASSERT_EQ(rig.map().GetMapPoint(point->id()), point) << k;
    }
  }
  const Rigid3d final_pose = rig.tracker().last_frame()->cam_from_world();
  const double final_error = (Center(final_pose) - Center(MotionPose(59))).norm();
  std::printf("[%s%s] final position error %.4f m, %zu keyframes, %zu points\n",
              SensorTypeName(GetParam().sensor),
              GetParam().visual_odometry_points ? " + VO points" : "", final_error,
              rig.map().NumKeyFrames(), rig.map().NumMapPoints());
  EXPECT_LT(final_error, 0.02);
  for (const auto& point : rig.map().MapPoints()) {
    ASSERT_GE(point->NumObservations(), 1);
    for (const Observation& observation : point->Observations()) {
      ASSERT_NE(rig.map().GetKeyFrame(observation.keyframe->id()), nullptr);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sensors, SensorVariantTest,
                         ::testing::Values(Variant{SensorType::kStereo, false},
                                           Variant{SensorType::kRgbd, true}),
                         [](const auto& info) {
                           return std::string(SensorTypeName(info.param.sensor)) +
                                  (info.param.visual_odometry_points ? "_vo_points" : "");
                         });

INSTANTIATE_TEST_SUITE_P(Descriptors, RgbdTrackingTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
