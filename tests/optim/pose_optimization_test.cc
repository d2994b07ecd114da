// Motion-only BA: recovers a perturbed pose from noise-free observations and flags outliers.
#include "dfslam/optim/pose_optimization.h"

#include <gtest/gtest.h>

#include "dfslam/optim/synthetic_scene.h"

namespace dfslam {
namespace {

SyntheticScene OneCameraScene(bool stereo, double outlier_fraction, double noise, uint64_t seed) {
  SyntheticSceneOptions options;
  options.num_cameras = 1;
  options.num_points = 400;
  options.observations_per_point = 1;
  options.stereo = stereo;
  options.outlier_fraction = outlier_fraction;
  options.pixel_noise = noise;
  options.seed = seed;
  return MakeSyntheticScene(options);
}

double TranslationError(const Rigid3d& a, const Rigid3d& b) {
  return (a.Inverse().translation - b.Inverse().translation).norm();
}
double RotationErrorDegrees(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.angularDistance(b.rotation) * 180.0 / M_PI;
}

class PoseOptimizationTest : public ::testing::TestWithParam<bool> {};

TEST_P(PoseOptimizationTest, RecoversPerturbedPoseFromNoiseFreeObservations) {
  const bool stereo = GetParam();
  const SyntheticScene scene = OneCameraScene(stereo, 0.0, 0.0, 11);
  const std::vector<PoseObservation> obs = scene.PoseObservationsOf(0);
  ASSERT_GT(obs.size(), 300u);
  Random random(3);
  Rigid3d pose = PerturbPose(scene.cam_from_world[0], 3.0, 0.2, &random);
  ASSERT_GT(TranslationError(pose, scene.cam_from_world[0]), 0.1);
  std::vector<bool> outliers;
  const PoseOptimizationResult result =
      OptimizePose(scene.camera, scene.level_sigma2, obs, &pose, &outliers);
  EXPECT_TRUE(result.optimized);
  EXPECT_EQ(result.num_rounds, 4);
  EXPECT_EQ(result.num_inliers, static_cast<int>(obs.size()));
  EXPECT_EQ(result.num_outliers, 0);
  EXPECT_LT(TranslationError(pose, scene.cam_from_world[0]), 1e-3);
  EXPECT_LT(RotationErrorDegrees(pose, scene.cam_from_world[0]), 0.01);
  EXPECT_LT(result.final_cost, 1e-12);
}

TEST_P(PoseOptimizationTest, FlagsTwentyPercentGrossOutliersAndKeepsInliers) {
  const bool stereo = GetParam();
  const SyntheticScene scene = OneCameraScene(stereo, 0.2, 0.0, 12);
  std::vector<bool> truth;
  const std::vector<PoseObservation> obs = scene.PoseObservationsOf(0, &truth);
  int injected = 0;
  for (bool b : truth) injected += b;
  ASSERT_GT(injected, 50);
  Random random(4);
  Rigid3d pose = PerturbPose(scene.cam_from_world[0], 2.0, 0.1, &random);
  std::vector<bool> outliers;
  const PoseOptimizationResult result =
      OptimizePose(scene.camera, scene.level_sigma2, obs, &pose, &outliers);
  ASSERT_EQ(outliers.size(), obs.size());
  EXPECT_EQ(outliers, truth);  // every injected outlier flagged, every inlier kept
  EXPECT_EQ(result.num_outliers, injected);
  EXPECT_LT(TranslationError(pose, scene.cam_from_world[0]), 1e-3);
  EXPECT_LT(RotationErrorDegrees(pose, scene.cam_from_world[0]), 0.01);
}

TEST_P(PoseOptimizationTest, NoisyObservationsKeepMostInliers) {
  const bool stereo = GetParam();
  const SyntheticScene scene = OneCameraScene(stereo, 0.2, 1.0, 13);
  std::vector<bool> truth;
  const std::vector<PoseObservation> obs = scene.PoseObservationsOf(0, &truth);
  Random random(5);
  Rigid3d pose = PerturbPose(scene.cam_from_world[0], 2.0, 0.1, &random);
  std::vector<bool> outliers;
  OptimizePose(scene.camera, scene.level_sigma2, obs, &pose, &outliers);
  int missed = 0, false_alarms = 0, inliers = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (truth[i] && !outliers[i]) ++missed;
    if (!truth[i]) {
      ++inliers;
      false_alarms += outliers[i];
    }
  }
  EXPECT_EQ(missed, 0);
  // The chi-square gate is the 95% quantile: about 5% of true inliers fall outside it.
  EXPECT_LT(false_alarms, 0.10 * inliers);
  EXPECT_LT(TranslationError(pose, scene.cam_from_world[0]), 0.02);
  EXPECT_LT(RotationErrorDegrees(pose, scene.cam_from_world[0]), 0.2);
}

INSTANTIATE_TEST_SUITE_P(MonoAndStereo, PoseOptimizationTest, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "Stereo" : "Mono";
                         });

TEST(PoseOptimizationEdgeTest, TooFewCorrespondencesLeavesPoseUnchanged) {
  const SyntheticScene scene = OneCameraScene(false, 0.0, 0.0, 14);
  std::vector<PoseObservation> obs = scene.PoseObservationsOf(0);
  obs.resize(2);
  Rigid3d pose = scene.cam_from_world[0];
  pose.translation.x() += 0.5;
  const Rigid3d before = pose;
  std::vector<bool> outliers;
  const PoseOptimizationResult result =
      OptimizePose(scene.camera, scene.level_sigma2, obs, &pose, &outliers);
  EXPECT_FALSE(result.optimized);
  EXPECT_EQ(result.num_inliers, 0);
  EXPECT_EQ(pose.translation, before.translation);
  EXPECT_EQ(outliers, std::vector<bool>(2, false));
}

}  // namespace
}  // namespace dfslam
