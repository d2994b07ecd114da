#include "dfslam/eval/ate.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/eval/evaluation.h"
#include "dfslam/util/error.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

using testing::InOtherWorld;
using testing::LoopTrajectory;
using testing::WithPositionNoise;

const Sim3d kEstFromGt(
    1.0, Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 1, 0.2).normalized())),
    Eigen::Vector3d(-3.0, 0.5, 7.0));

AteOptions Options(AlignmentType type) {
  AteOptions options;
  options.alignment = type;
  return options;
}

TEST(AteTest, GaussianNoiseGivesRmseNearSigmaTimesSqrt3) {
  const double sigma = 0.01;
  const Trajectory gt = LoopTrajectory(3000);
  const Trajectory est = InOtherWorld(WithPositionNoise(gt, sigma, 11), kEstFromGt);
  const AteResult ate = ComputeAte(gt, est, Options(AlignmentType::kSE3));
  EXPECT_EQ(ate.num_matched, 3000);
  EXPECT_EQ(ate.num_unmatched_estimates, 0);
  // E|n| for a 3D Gaussian = sigma * sqrt(8/pi); RMSE = sigma * sqrt(3).
  EXPECT_NEAR(ate.errors.rmse, sigma * std::sqrt(3.0), 0.03 * sigma * std::sqrt(3.0));
  EXPECT_NEAR(ate.errors.mean, sigma * std::sqrt(8.0 / M_PI), 0.03 * sigma * std::sqrt(8.0 / M_PI));
  EXPECT_NEAR(ate.errors.std * ate.errors.std + ate.errors.mean * ate.errors.mean,
              ate.errors.rmse * ate.errors.rmse, 1e-12);
  EXPECT_LE(ate.errors.min, ate.errors.median);
  EXPECT_LE(ate.errors.median, ate.errors.max);
  // The alignment undoes the world change despite the noise.
  const Sim3d gt_from_est = kEstFromGt.Inverse();
  EXPECT_LT((ate.gt_world_from_est_world.translation - gt_from_est.translation).norm(), 2e-3);
  EXPECT_EQ(ate.gt_world_from_est_world.scale, 1.0);
  ASSERT_EQ(ate.per_pose.size(), 3000u);
  EXPECT_EQ(ate.per_pose[10].gt_index, 10);
  EXPECT_EQ(ate.per_pose[10].timestamp, gt[10].timestamp);
}

TEST(AteTest, AlignedCopyHasZeroErrorUnderSE3) {
  const Trajectory gt = LoopTrajectory(400);
  const AteResult ate = ComputeAte(gt, InOtherWorld(gt, kEstFromGt), Options(AlignmentType::kSE3));
  EXPECT_LT(ate.errors.rmse, 1e-9);
  EXPECT_LT(ate.errors.max, 1e-9);
  const Sim3d expected = kEstFromGt.Inverse();
  EXPECT_LT((ate.gt_world_from_est_world.ToMatrix() - expected.ToMatrix()).norm(), 1e-9);
}

TEST(AteTest, ScaledCopyHasZeroErrorOnlyUnderSim3) {
  const Trajectory gt = LoopTrajectory(400);
  const Sim3d est_from_gt(0.25, kEstFromGt.rotation, kEstFromGt.translation);
  const Trajectory est = InOtherWorld(gt, est_from_gt);
  const AteResult sim3 = ComputeAte(gt, est, Options(AlignmentType::kSim3));
  EXPECT_LT(sim3.errors.rmse, 1e-9);
  EXPECT_NEAR(sim3.gt_world_from_est_world.scale, 4.0, 1e-9);
  EXPECT_LT((sim3.gt_world_from_est_world.ToMatrix() - est_from_gt.Inverse().ToMatrix()).norm(),
            1e-9);
  const AteResult se3 = ComputeAte(gt, est, Options(AlignmentType::kSE3));
  EXPECT_GT(se3.errors.rmse, 0.5);  // a quarter-size loop cannot fit a 4 m loop rigidly
}

TEST(AteTest, NoAlignmentComparesInTheEstimateFrame) {
  const Trajectory gt = LoopTrajectory(300);
  Trajectory shifted =
      InOtherWorld(gt, Sim3d(1.0, Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0, 0.4)));
  const AteResult none = ComputeAte(gt, shifted, Options(AlignmentType::kNone));
  EXPECT_NEAR(none.errors.rmse, 0.5, 1e-12);
  EXPECT_NEAR(none.errors.min, 0.5, 1e-12);
  EXPECT_EQ(none.gt_world_from_est_world.translation, Eigen::Vector3d::Zero());
}

TEST(AteTest, UnmatchedEstimatesAreCounted) {
  const Trajectory gt = LoopTrajectory(300);
  Trajectory est = gt;
  // 25 estimated poses long after the ground truth ends.
  for (int i = 0; i < 25; ++i)
    est.push_back({gt.back().timestamp + 1.0 + i, gt.back().world_from_cam});
  const AteResult ate = ComputeAte(gt, est, Options(AlignmentType::kSE3));
  EXPECT_EQ(ate.num_estimated, 325);
  EXPECT_EQ(ate.num_matched, 300);
  EXPECT_EQ(ate.num_unmatched_estimates, 25);
  EXPECT_LT(ate.errors.rmse, 1e-9);
}

TEST(AteTest, TooFewAssociationsExplainTheTimeRanges) {
  const Trajectory gt = LoopTrajectory(100, 30.0, 1403715273.0);
  Trajectory est = gt;
  for (TimedPose& p : est) p.timestamp *= 1e9;  // nanoseconds by mistake
  try {
    ComputeAte(gt, est, Options(AlignmentType::kSE3));
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("only 0 estimated pose(s)"), std::string::npos) << message;
    EXPECT_NE(message.find("max difference 0.02 s"), std::string::npos) << message;
    EXPECT_NE(message.find("ground truth: 100 poses, t in [1403715273"), std::string::npos)
        << message;
    EXPECT_NE(message.find("estimate: 100 poses, t in [1.403715273e+18"), std::string::npos)
        << message;
    EXPECT_NE(message.find("time units"), std::string::npos) << message;
  }
}

TEST(AteTest, BodyExtrinsicIsAppliedToTheGroundTruth) {
  // The ground truth is of the body; the estimate is of a camera 20 cm ahead and rotated.
  const Trajectory body = LoopTrajectory(300);
  const Rigid3d body_from_cam(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                              Eigen::Vector3d(0.0, 0.05, 0.2));
  const Trajectory cam = InOtherWorld(ApplyBodyFromCam(body, body_from_cam), kEstFromGt);
  EvaluationOptions options;
  options.gt_body_from_cam = body_from_cam;
  const EvaluationReport with = EvaluateTrajectories(body, {{"cam", "", cam}}, options);
  EXPECT_LT(with.results[0].ate.errors.rmse, 1e-9);
  EXPECT_LT(with.results[0].rpe.translation.max, 1e-9);
  options.gt_body_from_cam.reset();
  const EvaluationReport without = EvaluateTrajectories(body, {{"cam", "", cam}}, options);
  EXPECT_GT(without.results[0].ate.errors.rmse, 0.05);
}

TEST(AteTest, InvalidOptionsThrow) {
  AteOptions options;
  options.association.max_difference = -1;
  const Trajectory gt = LoopTrajectory(10);
  EXPECT_THROW(ComputeAte(gt, gt, options), InvalidArgument);
}

}  // namespace
}  // namespace dfslam::eval
