#include "dfslam/eval/rpe.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/eval/alignment.h"
#include "dfslam/util/error.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Builds an estimate whose every frame-to-frame motion is the ground truth's followed by a fixed
// drift: est_{i+1} = est_i * (gt_i^-1 gt_{i+1}) * drift.
Trajectory WithConstantDrift(const Trajectory& gt, const Rigid3d& drift) {
  Trajectory est = {gt.front()};
  for (size_t i = 1; i < gt.size(); ++i) {
    const Rigid3d motion = gt[i - 1].world_from_cam.Inverse() * gt[i].world_from_cam;
    est.push_back({gt[i].timestamp, est.back().world_from_cam * motion * drift});
  }
  return est;
}

// A straight line along x at 0.1 m per frame, camera not rotating.
Trajectory StraightLine(int n) {
  Trajectory t;
  for (int i = 0; i < n; ++i)
    t.push_back(
        {i * 0.05, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0, 0))});
  return t;
}

RpeResult Rpe(const Trajectory& gt, const Trajectory& est, const RpeOptions& options,
              double scale = 1.0) {
  return ComputeRpe(gt, est, AssociateByTimestamp(est, gt, AssociationOptions{}), options, scale);
}

TEST(RpeTest, ConstantDriftPerFrameIsMeasuredExactly) {
  const Trajectory gt = testing::LoopTrajectory(300);
  const Rigid3d drift(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * kDeg, Eigen::Vector3d(0, 1, 1).normalized())),
      Eigen::Vector3d(0.003, -0.004, 0.0));  // 5 mm and 0.5 deg per frame
  const RpeResult rpe = Rpe(gt, WithConstantDrift(gt, drift), RpeOptions{});
  EXPECT_EQ(rpe.num_pairs, 299);
  EXPECT_NEAR(rpe.translation.rmse, 0.005, 1e-9);
  EXPECT_NEAR(rpe.translation.max, 0.005, 1e-9);
  EXPECT_NEAR(rpe.translation.median, 0.005, 1e-9);
  EXPECT_NEAR(rpe.rotation_deg.rmse, 0.5, 1e-6);
  EXPECT_NEAR(rpe.rotation_deg.mean, 0.5, 1e-6);
}

TEST(RpeTest, DeltaInFramesAccumulatesTranslationDrift) {
  const Trajectory gt = StraightLine(100);
  const Trajectory est =
      WithConstantDrift(gt, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0.002, 0)));
  RpeOptions options;
  options.delta = 3;
  const RpeResult rpe = Rpe(gt, est, options);
  EXPECT_EQ(rpe.num_pairs, 97);
  EXPECT_NEAR(rpe.translation.mean, 0.006, 1e-12);
  EXPECT_NEAR(rpe.rotation_deg.max, 0.0, 1e-9);
}

TEST(RpeTest, DeltaInMetresUsesGroundTruthPathLength) {
  const Trajectory gt = StraightLine(100);  // 0.1 m per frame
  const Trajectory est =
      WithConstantDrift(gt, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.001)));
  RpeOptions options;
  options.unit = RpeUnit::kMeters;
  options.delta = 0.45;  // the first pose at least 0.45 m on is 5 frames later
  const RpeResult rpe = Rpe(gt, est, options);
  EXPECT_EQ(rpe.num_pairs, 95);
  EXPECT_NEAR(rpe.translation.rmse, 0.005, 1e-12);
  options.delta = 20.0;  // longer than the whole path (9.9 m)
  const RpeResult none = Rpe(gt, est, options);
  EXPECT_EQ(none.num_pairs, 0);
  EXPECT_TRUE(std::isnan(none.translation.rmse));
}

TEST(RpeTest, FramesWithoutGroundTruthAreSkipped) {
  Trajectory gt = StraightLine(50);
  gt.erase(gt.begin() + 20);  // estimate frame 20 has no partner
  const Trajectory est = StraightLine(50);
  const RpeResult rpe = Rpe(gt, est, RpeOptions{});
  EXPECT_EQ(rpe.num_pairs, 47);  // pairs (19,20) and (20,21) are gone
  EXPECT_NEAR(rpe.translation.max, 0.0, 1e-12);
}

TEST(RpeTest, IndependentOfTheEstimateWorldAndScaledForSim3) {
  const Trajectory gt = testing::LoopTrajectory(200);
  const Sim3d est_from_gt(0.5, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX())),
                          Eigen::Vector3d(1, 2, 3));
  const Trajectory est = testing::InOtherWorld(gt, est_from_gt);
  const RpeResult unscaled = Rpe(gt, est, RpeOptions{});
  EXPECT_GT(unscaled.translation.mean, 1e-3);  // half-size motions
  EXPECT_NEAR(unscaled.rotation_deg.max, 0.0, 1e-6);
  const RpeResult scaled = Rpe(gt, est, RpeOptions{}, 2.0);
  EXPECT_LT(scaled.translation.max, 1e-9);
}

TEST(RpeTest, OptionsCheck) {
  std::string why;
  RpeOptions options;
  EXPECT_TRUE(options.Check(&why));
  options.delta = 1.5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("whole number"), std::string::npos);
  options.unit = RpeUnit::kMeters;
  EXPECT_TRUE(options.Check(&why));
  options.delta = 0;
  EXPECT_FALSE(options.Check(&why));
  const Trajectory gt = StraightLine(10);
  EXPECT_THROW(Rpe(gt, gt, options), InvalidArgument);
  EXPECT_EQ(ParseRpeUnit("m"), RpeUnit::kMeters);
  EXPECT_EQ(ParseRpeUnit("frames"), RpeUnit::kFrames);
  EXPECT_FALSE(ParseRpeUnit("s").has_value());
}

}  // namespace
}  // namespace dfslam::eval
