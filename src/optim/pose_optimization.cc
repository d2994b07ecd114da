#include "dfslam/optim/pose_optimization.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <glog/logging.h>

#include <memory>

#include "ceres_util.h"
#include "classify.h"
#include "dfslam/optim/manifolds.h"
#include "dfslam/optim/residuals.h"

namespace dfslam {

bool PoseOptimizationOptions::Check(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (num_rounds < 1) return fail("PoseOptimizationOptions.num_rounds must be >= 1");
  if (iterations_per_round < 1) {
    return fail("PoseOptimizationOptions.iterations_per_round must be >= 1");
  }
  if (!(chi2_mono > 0.0) || !(chi2_stereo > 0.0)) {
    return fail("PoseOptimizationOptions.chi2_mono / chi2_stereo must be > 0");
  }
  if (min_correspondences < 1) {
    return fail("PoseOptimizationOptions.min_correspondences must be >= 1");
  }
  return solver.Check(why);
}

namespace {

ceres::CostFunction* NewPoseCost(const PinholeIntrinsics& k, const PoseObservation& obs,
                                 double sqrt_information) {
  if (obs.IsStereo()) {
    return PoseOnlyReprojectionError<3>::Create(
        k, Eigen::Vector3d(obs.pixel.x(), obs.pixel.y(), obs.right_x), sqrt_information,
        obs.point_in_world);
  }
  return PoseOnlyReprojectionError<2>::Create(k, obs.pixel, sqrt_information, obs.point_in_world);
}

}  // namespace

PoseOptimizationResult OptimizePose(const Camera& camera, const std::vector<double>& level_sigma2,
                                    const std::vector<PoseObservation>& observations,
                                    Rigid3d* cam_from_world, std::vector<bool>* outliers,
                                    const PoseOptimizationOptions& options) {
  CHECK(cam_from_world != nullptr);
  std::string why;
  CHECK(options.Check(&why)) << why;
  const size_t n = observations.size();
  std::vector<bool> is_outlier(n, false);
  PoseOptimizationResult result;
  if (static_cast<int>(n) < options.min_correspondences) {
    if (outliers != nullptr) *outliers = is_outlier;
    return result;
  }

  const PinholeIntrinsics k = PinholeIntrinsics::FromCamera(camera);
  std::vector<std::unique_ptr<ceres::CostFunction>> costs(n);
  std::vector<double> sqrt_info(n);
  for (size_t i = 0; i < n; ++i) {
    CHECK(!observations[i].IsStereo() || camera.IsStereo()) << "stereo observation, mono camera";
    sqrt_info[i] = optim_internal::SqrtInformation(level_sigma2, observations[i].octave);
    costs[i].reset(NewPoseCost(k, observations[i], sqrt_info[i]));
  }
  ceres::HuberLoss huber_mono(std::sqrt(options.chi2_mono));
  ceres::HuberLoss huber_stereo(std::sqrt(options.chi2_stereo));
  const std::unique_ptr<ceres::Manifold> manifold = NewPoseManifold();

  PoseBlock pose = ToPoseBlock(*cam_from_world);
  ceres::Solver::Options solver_options;
  optim_internal::ApplySolverOptions(options.solver, options.iterations_per_round, &solver_options);
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.num_threads = 1;  // 6 unknowns: threads cost more than they save

  for (int round = 0; round < options.num_rounds; ++round) {
    const bool robust = round + 1 < options.num_rounds || options.robust_last_round;
    ceres::Problem problem(optim_internal::BorrowingProblemOptions());
    problem.AddParameterBlock(pose.data(), kPoseBlockSize, manifold.get());
    int num_added = 0;
    for (size_t i = 0; i < n; ++i) {
      if (is_outlier[i]) continue;
      ceres::LossFunction* loss = nullptr;
      if (robust) loss = observations[i].IsStereo() ? &huber_stereo : &huber_mono;
      problem.AddResidualBlock(costs[i].get(), loss, pose.data());
      ++num_added;
    }
    if (num_added == 0) break;
    const SolveSummary summary = optim_internal::RunSolver(solver_options, &problem);
    result.num_iterations += summary.num_iterations;
    result.final_cost = summary.final_cost;
    ++result.num_rounds;

    const Rigid3d current = FromPoseBlock(pose.data());
    result.num_inliers = 0;
    for (size_t i = 0; i < n; ++i) {
      const PoseObservation& obs = observations[i];
      const double chi2 = optim_internal::MeasurementChi2(k, obs.pixel, obs.right_x, sqrt_info[i],
                                                          current * obs.point_in_world);
      is_outlier[i] = chi2 > (obs.IsStereo() ? options.chi2_stereo : options.chi2_mono);
      if (!is_outlier[i]) ++result.num_inliers;
    }
    if (result.num_inliers < options.min_inliers_to_continue) break;
  }

  *cam_from_world = FromPoseBlock(pose.data());
  result.num_outliers = static_cast<int>(n) - result.num_inliers;
  result.optimized = result.num_rounds > 0;
  if (outliers != nullptr) *outliers = std::move(is_outlier);
  return result;
}

}  // namespace dfslam
