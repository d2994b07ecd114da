// Bundle adjustment over synthetic scenes with exact ground truth.
#include "dfslam/optim/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>

#include "dfslam/optim/synthetic_scene.h"

namespace dfslam {
namespace {

double PointRms(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return std::sqrt(sum / a.size());
}

double CenterRms(const std::vector<Rigid3d>& a, const std::vector<Rigid3d>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    sum += (a[i].Inverse().translation - b[i].Inverse().translation).squaredNorm();
  }
  return std::sqrt(sum / a.size());
}

bool BitIdentical(const Rigid3d& a, const Rigid3d& b) {
  return std::memcmp(a.rotation.coeffs().data(), b.rotation.coeffs().data(), 4 * sizeof(double)) ==
             0 &&
         std::memcmp(a.translation.data(), b.translation.data(), 3 * sizeof(double)) == 0;
}

struct Perturbed {
  std::vector<Rigid3d> poses;
  std::vector<bool> fixed;
  std::vector<Eigen::Vector3d> points;
};

// Poses with index < num_fixed keep the truth and are fixed; the rest are perturbed.
Perturbed Perturb(const SyntheticScene& scene, int num_fixed, double degrees, double metres,
                  double point_sigma, uint64_t seed) {
  Random random(seed);
  Perturbed p;
  for (size_t c = 0; c < scene.cam_from_world.size(); ++c) {
    const bool fixed = static_cast<int>(c) < num_fixed;
    p.fixed.push_back(fixed);
    p.poses.push_back(fixed ? scene.cam_from_world[c]
                            : PerturbPose(scene.cam_from_world[c], degrees, metres, &random));
  }
  p.points = scene.points_in_world;
  PerturbPoints(point_sigma, &random, &p.points);
  return p;
}

SyntheticScene Scene(int cameras, int points, double noise, double outliers, bool stereo,
                     uint64_t seed) {
  SyntheticSceneOptions options;
  options.num_cameras = cameras;
  options.num_points = points;
  options.pixel_noise = noise;
  options.outlier_fraction = outliers;
  options.stereo = stereo;
  options.seed = seed;
  return MakeSyntheticScene(options);
}

TEST(BundleAdjustmentTest, NoisyGlobalBaReducesErrorAndConverges) {
  const SyntheticScene scene = Scene(20, 500, 1.0, 0.0, false, 21);
  Perturbed p = Perturb(scene, 2, 2.0, 0.3, 0.3, 22);  // two fixed poses fix the mono gauge
  const double points_before = PointRms(p.points, scene.points_in_world);
  const double centers_before = CenterRms(p.poses, scene.cam_from_world);
  std::vector<bool> outliers;
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, &outliers, GlobalBundleAdjustmentOptions(20));
  const double points_after = PointRms(p.points, scene.points_in_world);
  const double centers_after = CenterRms(p.poses, scene.cam_from_world);
  EXPECT_LT(points_after, 0.15 * points_before);
  EXPECT_LT(centers_after, 0.15 * centers_before);

  // The floor that the noise leaves: the same points triangulated with all poses fixed at the
  // truth (measured: 0.017 m here; with the gauge fixed by two close cameras the free solution
  // sits at 0.039 m, its scale / orientation being uncertain too).
  Perturbed oracle = Perturb(scene, 20, 0.0, 0.0, 0.3, 22);
  BundleAdjust(scene.camera, scene.level_sigma2, &oracle.poses, oracle.fixed, &oracle.points,
               scene.observations, nullptr, GlobalBundleAdjustmentOptions(20));
  const double floor = PointRms(oracle.points, scene.points_in_world);
  EXPECT_LT(floor, 0.025);
  EXPECT_LT(points_after, 3.0 * floor);
  EXPECT_LT(centers_after, 0.05);
  EXPECT_EQ(result.num_free_poses, 18);
  EXPECT_EQ(result.num_free_points, 500);
  EXPECT_EQ(result.first_pass.linear_solver, ceres::DENSE_SCHUR);
  // Converged: the cost per observation is what noise of the stated sigma leaves,
  // 0.5 * (2 - parameters / observations), slightly less under the Huber kernel.
  const double per_obs = result.first_pass.final_cost / scene.observations.size();
  EXPECT_GT(per_obs, 0.6);
  EXPECT_LT(per_obs, 0.9);
  // ... and more iterations do not lower it noticeably.
  BundleAdjustmentOptions more = GlobalBundleAdjustmentOptions(20);
  std::vector<Rigid3d> poses2 = p.poses;
  std::vector<Eigen::Vector3d> points2 = p.points;
  const BundleAdjustmentResult again =
      BundleAdjust(scene.camera, scene.level_sigma2, &poses2, p.fixed, &points2, scene.observations,
                   nullptr, more);
  EXPECT_LT(result.first_pass.final_cost - again.first_pass.final_cost,
            1e-4 * result.first_pass.final_cost);
  // About 5% of true inliers exceed the 95% gate.
  int flagged = 0;
  for (bool b : outliers) flagged += b;
  EXPECT_LT(flagged, 0.1 * outliers.size());
}

TEST(BundleAdjustmentTest, FixedPosesStayBitIdenticalAndUnobservedDataUntouched) {
  SyntheticScene scene = Scene(8, 200, 0.5, 0.0, false, 23);
  // Camera 7 gets no observations: it must not move although it is not fixed.
  std::vector<ReprojectionObservation> obs;
  for (const ReprojectionObservation& o : scene.observations) {
    if (o.pose_index != 7) obs.push_back(o);
  }
  Perturbed p = Perturb(scene, 0, 1.0, 0.05, 0.05, 24);
  p.fixed = {true, false, true, false, false, true, false, false};
  p.points.emplace_back(1.0, 2.0, 3.0);  // an unobserved point
  const Perturbed before = p;
  BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points, obs, nullptr,
               GlobalBundleAdjustmentOptions(10));
  for (size_t c = 0; c < p.poses.size(); ++c) {
    if (p.fixed[c] || c == 7) {
      EXPECT_TRUE(BitIdentical(p.poses[c], before.poses[c])) << "pose " << c;
    } else {
      EXPECT_FALSE(BitIdentical(p.poses[c], before.poses[c])) << "pose " << c;
    }
  }
  EXPECT_EQ(p.points.back(), before.points.back());
}

TEST(BundleAdjustmentTest, AbortFlagSetBeforeTheCallChangesNothing) {
  const SyntheticScene scene = Scene(6, 100, 0.5, 0.0, false, 25);
  Perturbed p = Perturb(scene, 1, 1.0, 0.05, 0.05, 26);
  const Perturbed before = p;
  std::atomic<bool> abort(true);
  BundleAdjustmentOptions options = LocalBundleAdjustmentOptions();
  options.abort = &abort;
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, nullptr, options);
  EXPECT_TRUE(result.aborted);
  EXPECT_EQ(result.num_iterations(), 0);
  for (size_t c = 0; c < p.poses.size(); ++c)
    EXPECT_TRUE(BitIdentical(p.poses[c], before.poses[c]));
  EXPECT_EQ(p.points, before.points);
}

TEST(BundleAdjustmentTest, AbortFlagRaisedDuringTheSolveStopsEarly) {
  const SyntheticScene scene = Scene(20, 500, 1.0, 0.0, false, 27);
  Perturbed p = Perturb(scene, 2, 2.0, 0.2, 0.2, 28);
  const double points_before = PointRms(p.points, scene.points_in_world);
  std::atomic<bool> abort(false);
  BundleAdjustmentOptions options = LocalBundleAdjustmentOptions();
  options.num_iterations = 50;
  options.solver.function_tolerance = 0.0;  // would otherwise run all 50 + 10 iterations
  options.solver.gradient_tolerance = 0.0;
  options.solver.parameter_tolerance = 0.0;
  options.abort = &abort;
  int last_iteration = -1;
  options.on_iteration = [&](int iteration) {
    last_iteration = iteration;
    if (iteration == 2) abort = true;
  };
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, nullptr, options);
  EXPECT_TRUE(result.aborted);
  EXPECT_EQ(last_iteration, 2);
  EXPECT_EQ(result.first_pass.num_iterations, 2);
  EXPECT_EQ(result.second_pass.num_iterations, 0);  // skipped
  // The iterations that ran are kept.
  EXPECT_LT(PointRms(p.points, scene.points_in_world), points_before);
}

TEST(BundleAdjustmentTest, LocalBaFlagsInjectedOutliers) {
  const SyntheticScene scene = Scene(12, 400, 0.5, 0.1, false, 29);
  // Local window: cameras 4..11 free, 0..3 fixed (the "outer" keyframes).
  Perturbed p = Perturb(scene, 4, 0.5, 0.05, 0.05, 30);
  std::vector<bool> outliers;
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, &outliers, LocalBundleAdjustmentOptions());
  EXPECT_GT(result.second_pass.num_iterations, 0);
  int injected = 0, missed = 0, false_alarms = 0;
  for (size_t i = 0; i < outliers.size(); ++i) {
    injected += scene.observation_is_outlier[i];
    missed += scene.observation_is_outlier[i] && !outliers[i];
    false_alarms += !scene.observation_is_outlier[i] && outliers[i];
  }
  ASSERT_GT(injected, 200);
  EXPECT_EQ(missed, 0);
  EXPECT_LT(false_alarms, 0.1 * (outliers.size() - injected));
  EXPECT_EQ(result.num_outliers, injected + false_alarms);
  EXPECT_LT(CenterRms(p.poses, scene.cam_from_world), 0.01);
  EXPECT_LT(PointRms(p.points, scene.points_in_world), 0.01);
}

TEST(BundleAdjustmentTest, StereoBaWithOneFixedPose) {
  const SyntheticScene scene = Scene(10, 300, 1.0, 0.0, true, 31);
  Perturbed p = Perturb(scene, 1, 1.0, 0.1, 0.1, 32);
  const double before = PointRms(p.points, scene.points_in_world);
  BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points, scene.observations,
               nullptr, GlobalBundleAdjustmentOptions(20));
  EXPECT_LT(PointRms(p.points, scene.points_in_world), 0.1 * before);
  EXPECT_LT(CenterRms(p.poses, scene.cam_from_world), 0.02);
}

TEST(BundleAdjustmentTest, TwoViewInitialisationUpToScale) {
  SyntheticSceneOptions options;
  options.num_cameras = 2;
  options.num_points = 300;
  options.arc_degrees = 15.0;
  options.pixel_noise = 0.5;
  options.seed = 33;
  const SyntheticScene scene = MakeSyntheticScene(options);
  Perturbed p = Perturb(scene, 1, 2.0, 0.2, 0.3, 34);
  const double points_before = PointRms(p.points, scene.points_in_world);
  BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points, scene.observations,
               nullptr, TwoViewBundleAdjustmentOptions());
  // Monocular: the baseline length is free. Compare direction, rotation and scaled points.
  const Rigid3d cam1_from_cam0 = p.poses[1] * p.poses[0].Inverse();
  const Rigid3d true_cam1_from_cam0 = scene.cam_from_world[1] * scene.cam_from_world[0].Inverse();
  const double angle = std::acos(std::min(1.0, cam1_from_cam0.translation.normalized().dot(
                                                   true_cam1_from_cam0.translation.normalized())));
  EXPECT_LT(angle * 180.0 / M_PI, 1.0);
  EXPECT_LT(cam1_from_cam0.rotation.angularDistance(true_cam1_from_cam0.rotation) * 180.0 / M_PI,
            0.05);
  const double scale = true_cam1_from_cam0.translation.norm() / cam1_from_cam0.translation.norm();
  // Points relative to camera 0 (fixed at the truth), rescaled.
  const Eigen::Vector3d c0 = scene.cam_from_world[0].Inverse().translation;
  double sum = 0.0;
  for (size_t i = 0; i < p.points.size(); ++i) {
    sum += ((c0 + scale * (p.points[i] - c0)) - scene.points_in_world[i]).squaredNorm();
  }
  // 0.5 px noise (x 1.2^octave) over a 1.6 m baseline at 3-8 m depth: a few cm of depth error.
  const double points_after = std::sqrt(sum / p.points.size());
  EXPECT_LT(points_after, 0.08);
  EXPECT_LT(points_after, 0.2 * points_before);
}

TEST(BundleAdjustmentTest, StructureOnlyWithAllPosesFixedIsExact) {
  const SyntheticScene scene = Scene(5, 200, 0.0, 0.0, false, 35);
  Perturbed p = Perturb(scene, 5, 0.0, 0.0, 0.1, 36);
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, nullptr, GlobalBundleAdjustmentOptions(20));
  EXPECT_EQ(result.num_free_poses, 0);
  EXPECT_LT(PointRms(p.points, scene.points_in_world), 1e-6);
}

TEST(BundleAdjustmentTest, LargeTrajectoryPicksSparseSchurAndConverges) {
  SyntheticSceneOptions options;
  options.layout = SyntheticLayout::kTrajectory;
  options.num_cameras = 60;  // > SolverOptions::dense_max_poses free poses
  options.num_points = 1500;
  options.trajectory_step = 0.5;
  options.pixel_noise = 0.5;
  options.seed = 39;
  const SyntheticScene scene = MakeSyntheticScene(options);
  Perturbed p = Perturb(scene, 2, 0.5, 0.05, 0.1, 40);
  // Fix both ends: with the gauge fixed at one end only, a monocular 30 m strip drifts in scale.
  for (int c : {58, 59}) {
    p.fixed[c] = true;
    p.poses[c] = scene.cam_from_world[c];
  }
  const double before = PointRms(p.points, scene.points_in_world);
  const BundleAdjustmentResult result =
      BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                   scene.observations, nullptr, GlobalBundleAdjustmentOptions(20));
  EXPECT_EQ(result.num_free_poses, 56);
  EXPECT_EQ(result.first_pass.linear_solver, ceres::SPARSE_SCHUR);
  EXPECT_LT(PointRms(p.points, scene.points_in_world), 0.2 * before);
}

TEST(BundleAdjustmentTest, DenseSparseAndIterativeSchurAgree) {
  const SyntheticScene scene = Scene(15, 300, 1.0, 0.0, false, 37);
  const Perturbed start = Perturb(scene, 2, 1.0, 0.1, 0.1, 38);
  std::vector<double> costs;
  for (LinearSolverChoice choice :
       {LinearSolverChoice::kDense, LinearSolverChoice::kSparse, LinearSolverChoice::kIterative}) {
    Perturbed p = start;
    BundleAdjustmentOptions options = GlobalBundleAdjustmentOptions(30);
    options.solver.linear_solver = choice;
    const BundleAdjustmentResult result =
        BundleAdjust(scene.camera, scene.level_sigma2, &p.poses, p.fixed, &p.points,
                     scene.observations, nullptr, options);
    costs.push_back(result.first_pass.final_cost);
    EXPECT_EQ(result.first_pass.linear_solver,
              choice == LinearSolverChoice::kDense    ? ceres::DENSE_SCHUR
              : choice == LinearSolverChoice::kSparse ? ceres::SPARSE_SCHUR
                                                      : ceres::ITERATIVE_SCHUR);
  }
  EXPECT_NEAR(costs[1], costs[0], 1e-6 * costs[0]);
  EXPECT_NEAR(costs[2], costs[0], 1e-3 * costs[0]);
}

}  // namespace
}  // namespace dfslam
