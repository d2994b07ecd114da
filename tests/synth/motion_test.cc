#include "dfslam/synth/motion.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dfslam/synth/sequence.h"
#include "dfslam/util/error.h"
#include "tests/synth/synth_test_util.h"

namespace dfslam::synth {
namespace {

AlignedBox RoomFreeSpace() {
  return AlignedBox{Eigen::Vector3d(1.6, 1.6, 0.8), Eigen::Vector3d(4.4, 3.4, 2.1)};
}

// Angular velocity (world frame) by a central difference of the rotation.
Eigen::Vector3d AngularVelocity(const CameraMotion& m, double t, double h) {
  const Eigen::Quaterniond a = m.WorldFromCam(t - h).rotation, b = m.WorldFromCam(t + h).rotation;
  const Eigen::AngleAxisd delta(b * a.conjugate());
  return delta.axis() * delta.angle() / (2.0 * h);
}

struct Limits {
  MotionType type;
  double max_speed;        // m/s
  double max_accel;        // m/s^2 (low-frequency path plus shake)
  double max_rate;         // rad/s
  double max_angular_acc;  // rad/s^2
};

// Smooth trajectories: analytic velocity matches finite differences, and speed, acceleration,
// angular rate and angular acceleration stay below the values a hand-held / MAV camera reaches.
TEST(CameraMotion, TrajectoriesAreSmoothWithBoundedAcceleration) {
  const Limits limits[] = {{MotionType::kHandheld, 1.0, 6.0, 1.5, 20.0},
                           {MotionType::kLoop, 1.0, 6.0, 1.5, 20.0},
                           {MotionType::kRotation, 0.2, 6.0, 2.0, 20.0},
                           {MotionType::kFast, 3.0, 15.0, 4.0, 40.0}};
  for (const Limits& l : limits) {
    MotionOptions options;
    options.type = l.type;
    const CameraMotion motion(options, RoomFreeSpace(), 15.0, 5);
    double speed = 0, accel = 0, rate = 0, angular_acc = 0;
    const double h = 1e-3, hp = 1e-4;  // hp for the positional finite differences (shake is 8 Hz)
    for (double t = 0.0; t <= 15.0; t += 0.01) {
      const Eigen::Vector3d fd = (motion.Position(t + hp) - motion.Position(t - hp)) / (2 * hp);
      ASSERT_LT((fd - motion.Velocity(t)).norm(), 1e-6);
      const Eigen::Vector3d fd2 = (motion.Velocity(t + hp) - motion.Velocity(t - hp)) / (2 * hp);
      ASSERT_LT((fd2 - motion.Acceleration(t)).norm(), 1e-3 * (1.0 + fd2.norm()));
      speed = std::max(speed, motion.Velocity(t).norm());
      accel = std::max(accel, motion.Acceleration(t).norm());
      const Eigen::Vector3d w = AngularVelocity(motion, t, h);
      rate = std::max(rate, w.norm());
      angular_acc =
          std::max(angular_acc, ((AngularVelocity(motion, t + 0.01, h) - w) / 0.01).norm());
    }
    const char* name = MotionTypeName(l.type);
    EXPECT_LT(speed, l.max_speed) << name;
    EXPECT_LT(accel, l.max_accel) << name;
    EXPECT_LT(rate, l.max_rate) << name;
    EXPECT_LT(angular_acc, l.max_angular_acc) << name;
    EXPECT_GT(rate, 0.1) << name << " should move its view";
  }
}

TEST(CameraMotion, LoopReturnsToItsStart) {
  MotionOptions options;
  options.type = MotionType::kLoop;
  const double duration = 15.0;
  const CameraMotion motion(options, RoomFreeSpace(), duration, 9);
  const Rigid3d start = motion.WorldFromCam(0.0);
  const Rigid3d back = motion.WorldFromCam(options.loop_fraction * duration);
  const Rigid3d half = motion.WorldFromCam(0.5 * options.loop_fraction * duration);
  // Only the (non-periodic) shake differs: millimetres and a fraction of a degree.
  EXPECT_LT((start.translation - back.translation).norm(), 0.02);
  EXPECT_LT(RotationAngle(start.rotation.conjugate() * back.rotation), 1.5 * M_PI / 180);
  // Half way round it is far away and looks the other way.
  EXPECT_GT((start.translation - half.translation).norm(), 1.0);
  EXPECT_GT(RotationAngle(start.rotation.conjugate() * half.rotation), M_PI / 2);
}

TEST(CameraMotion, RotationSequenceBarelyTranslates) {
  MotionOptions options;
  options.type = MotionType::kRotation;
  const CameraMotion motion(options, RoomFreeSpace(), 10.0, 3);
  double max_offset = 0, max_angle = 0;
  const Rigid3d start = motion.WorldFromCam(0.0);
  for (double t = 0; t < 10.0; t += 0.05) {
    const Rigid3d p = motion.WorldFromCam(t);
    max_offset = std::max(max_offset, (p.translation - start.translation).norm());
    max_angle = std::max(max_angle, RotationAngle(start.rotation.conjugate() * p.rotation));
  }
  EXPECT_LT(max_offset, 0.05);
  EXPECT_GT(max_angle, 40 * M_PI / 180);
}

// Every suite trajectory stays clear of the geometry and looks at surfaces at sensible distances.
TEST(CameraMotion, SuiteCamerasStayClearAndLookAtNearbySurfaces) {
  for (const char* name : {"tum_handheld", "tum_fast", "euroc_corridor", "euroc_loop"}) {
    const SyntheticSequence& seq = testing::CachedSequence(name);
    const Camera& camera = seq.spec().camera;
    for (int i = 0; i < seq.num_frames(); i += 10) {
      const Rigid3d pose = seq.WorldFromCam(i);
      ASSERT_TRUE(seq.scene().bounds.Contains(pose.translation)) << name << " frame " << i;
      ASSERT_GT(seq.scene().DistanceToGeometry(pose.translation), 0.4) << name << " frame " << i;
      std::vector<double> depths;
      for (int v = 20; v < camera.height; v += 55) {
        for (int u = 20; u < camera.width; u += 55) {
          const RayHit hit = seq.renderer().CastRay(camera, pose, Eigen::Vector2d(u, v));
          ASSERT_TRUE(hit.valid) << name << " frame " << i;
          depths.push_back(hit.depth);
        }
      }
      std::sort(depths.begin(), depths.end());
      EXPECT_GT(depths.front(), 0.3) << name << " frame " << i;
      const double median = depths[depths.size() / 2];
      EXPECT_GT(median, 0.5) << name << " frame " << i;
      EXPECT_LT(median, 5.0) << name << " frame " << i;
    }
  }
}

TEST(CameraMotion, InvalidOptionsThrow) {
  MotionOptions options;
  options.speed_scale = -1.0;
  EXPECT_THROW(CameraMotion(options, RoomFreeSpace(), 10.0, 1), InvalidArgument);
  EXPECT_THROW(CameraMotion(MotionOptions(), AlignedBox(), 10.0, 1), InvalidArgument);
}

}  // namespace
}  // namespace dfslam::synth
