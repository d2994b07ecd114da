// Rotation-only frames in the Tracker (RotationOnlyOptions, docs/tracking.md): a monocular camera
// that turns in place beyond what its map covers keeps a pose, measured from the rotation, and
// tracks the map again when it turns back. Without them (max_seconds 0, ORB-SLAM2) the same
// frames have no pose.
#include <gtest/gtest.h>

#include <cmath>

#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

constexpr int kInitFrames = 60;  // sideways motion: initialisation and a map of > 5 keyframes
constexpr int kTurnFrames = 24;   // then 2.5 degrees per frame away, and back
constexpr double kTurnStepDeg = 2.5;

Eigen::Vector3d TurnCenter() { return Eigen::Vector3d(0.02 * kInitFrames, 0.0, 0.0); }

// Ground truth of frame k: sideways with a slow yaw, then a turn in place and back.
Rigid3d Truth(int k) {
  if (k < kInitFrames) return CameraPose(Eigen::Vector3d(0.02 * k, 0.0, 0.0), 0.1 * k);
  const int t = k - kInitFrames;
  const int out = t < kTurnFrames ? t : 2 * kTurnFrames - t;
  return CameraPose(TurnCenter(), 0.1 * kInitFrames + kTurnStepDeg * out, 0.05 * out);
}

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.conjugate() * b).angle() * 180.0 / M_PI;
}

WorldOptions Scene(DescriptorType type) {
  WorldOptions world;
  world.type = type;
  world.min_size = 0.05;
  world.max_size = 0.5;
  world.num_points = 4000;
  world.min_x = -4.0;
  world.max_x = 14.0;  // the turn looks at parts of the scene the map has not seen
  return world;
}

struct TurnRun {
  std::vector<std::optional<Rigid3d>> poses;  // per frame, from Track
  std::vector<TrackingState> states;
  int maps = 0;
};

TurnRun RunTurn(DescriptorType type, double rotation_only_seconds) {
  TrackerOptions options = RigTrackerOptions(SensorType::kMonocular, type);
  options.rotation_only.max_seconds = rotation_only_seconds;
  // The synthetic frames are 0.1 s apart: keep the map through the whole turn (4.8 s).
  options.lost_seconds_before_new_map = 10.0;
  // A monocular map of at most reset_max_keyframes (5) is given up at once when lost
  // (tracker_lost_test); the sideways start here makes about 5 with TFeat.
  options.reset_max_keyframes = 2;
  TrackingRig rig(Scene(type), SensorType::kMonocular, &options);
  TurnRun run;
  for (int k = 0; k < kInitFrames + 2 * kTurnFrames + 6; ++k) {
    run.poses.push_back(rig.Step(rig.MakeFrame(k, Truth(k))));
    run.states.push_back(rig.tracker().state());
  }
  run.maps = rig.map().num_maps_created();
  return run;
}

class RotationOnlyTrackerTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(RotationOnlyTrackerTest, TurnBeyondTheMapKeepsMeasuredPosesAndTracksAgain) {
  const TurnRun off = RunTurn(GetParam(), 0.0);
  const TurnRun on = RunTurn(GetParam(), 10.0);
  const int n = static_cast<int>(on.poses.size());
  const int first_turn = kInitFrames;
  ASSERT_EQ(on.states[first_turn - 1], TrackingState::kOk);

  // Without rotation-only frames the turn loses the map: frames without a pose.
  int off_without_pose = 0, on_without_pose = 0, on_rotation_only = 0;
  for (int k = first_turn; k < n; ++k) {
    off_without_pose += off.poses[k] ? 0 : 1;
    on_without_pose += on.poses[k] ? 0 : 1;
    on_rotation_only += on.states[k] == TrackingState::kRotationOnly ? 1 : 0;
    EXPECT_NE(off.states[k], TrackingState::kRotationOnly);
  }
  EXPECT_GE(off_without_pose, 5) << "the turn must leave the map for the test to mean anything";
  EXPECT_GE(on_rotation_only, 5);
  EXPECT_EQ(on_without_pose, 0);
  // Turned back: tracking against the map again, in the first map.
  EXPECT_EQ(on.states.back(), TrackingState::kOk);
  EXPECT_EQ(on.maps, 1);

  // Rotations relative to the last frame before the turn (the map's frame and scale do not
  // matter for them): every frame's, rotation-only or tracked, within 0.5 degrees; a
  // rotation-only frame after another keeps its camera centre.
  const Rigid3d ref_est = *on.poses[first_turn - 1];
  const Rigid3d ref_truth = Truth(first_turn - 1);
  double worst = 0.0;
  for (int k = first_turn; k < n; ++k) {
    ASSERT_TRUE(on.poses[k].has_value());
    const Eigen::Quaterniond est = on.poses[k]->rotation * ref_est.rotation.conjugate();
    const Eigen::Quaterniond truth = Truth(k).rotation * ref_truth.rotation.conjugate();
    worst = std::max(worst, AngleDeg(est, truth));
    // (After a tracked frame the last pose is first refreshed from its reference keyframe, which
    // local BA may have moved, as ORB-SLAM2's UpdateLastFrame does.)
    if (on.states[k] == TrackingState::kRotationOnly &&
        on.states[k - 1] == TrackingState::kRotationOnly) {
      EXPECT_LT((Center(*on.poses[k]) - Center(*on.poses[k - 1])).norm(), 1e-9);
    }
  }
  EXPECT_LT(worst, 0.5) << "degrees";
  std::printf("[%s] turn: off %d frames without a pose; on %d rotation-only, 0 without, worst "
              "rotation error %.3f deg\n",
              DescriptorTypeName(GetParam()), off_without_pose, on_rotation_only, worst);
}

INSTANTIATE_TEST_SUITE_P(Descriptors, RotationOnlyTrackerTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
