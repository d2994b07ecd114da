#include "dfslam/optim/bundle_adjustment.h"

#include <ceres/loss_function.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <glog/logging.h>

#include <memory>

#include "ceres_util.h"
#include "classify.h"
#include "dfslam/optim/manifolds.h"
#include "dfslam/optim/residuals.h"
#include "dfslam/util/timer.h"

namespace dfslam {

bool BundleAdjustmentOptions::Check(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (num_iterations < 1) return fail("BundleAdjustmentOptions.num_iterations must be >= 1");
  if (second_pass_iterations < 0) {
    return fail("BundleAdjustmentOptions.second_pass_iterations must be >= 0");
  }
  if (!(chi2_mono > 0.0) || !(chi2_stereo > 0.0)) {
    return fail("BundleAdjustmentOptions.chi2_mono / chi2_stereo must be > 0");
  }
  return solver.Check(why);
}

BundleAdjustmentOptions LocalBundleAdjustmentOptions() {
  BundleAdjustmentOptions options;
  options.num_iterations = 5;
  options.robust = true;
  options.second_pass_iterations = 10;
  return options;
}

BundleAdjustmentOptions GlobalBundleAdjustmentOptions(int num_iterations) {
  BundleAdjustmentOptions options;
  options.num_iterations = num_iterations;
  options.robust = true;
  options.second_pass_iterations = 0;
  return options;
}

BundleAdjustmentOptions TwoViewBundleAdjustmentOptions() {
  return GlobalBundleAdjustmentOptions(20);
}

namespace {

// Everything the passes share: cost functions, weights, kernels, the manifold, pose blocks.
struct BaContext {
  const Camera* camera = nullptr;
  const std::vector<ReprojectionObservation>* observations = nullptr;
  const std::vector<bool>* pose_fixed = nullptr;
  std::vector<Eigen::Vector3d>* points = nullptr;
  const BundleAdjustmentOptions* options = nullptr;
  PinholeIntrinsics intrinsics;
  std::vector<PoseBlock> pose_blocks;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  std::vector<double> sqrt_info;
  std::unique_ptr<ceres::Manifold> pose_manifold;
  std::unique_ptr<ceres::LossFunction> huber_mono, huber_stereo;
  std::vector<char> pose_in_problem;  // of the last pass
};

ceres::CostFunction* NewCost(const PinholeIntrinsics& k, const ReprojectionObservation& obs,
                             double sqrt_information, bool analytic) {
  if (obs.IsStereo()) {
    const Eigen::Vector3d measured(obs.pixel.x(), obs.pixel.y(), obs.right_x);
    return analytic ? AnalyticReprojectionError<3>::Create(k, measured, sqrt_information)
                    : ReprojectionError<3>::Create(k, measured, sqrt_information);
  }
  return analytic ? AnalyticReprojectionError<2>::Create(k, obs.pixel, sqrt_information)
                  : ReprojectionError<2>::Create(k, obs.pixel, sqrt_information);
}

// One LM solve over the observations not `excluded`.
SolveSummary SolvePass(BaContext* ctx, const std::vector<bool>& excluded, bool robust,
                       int max_iterations, int first_iteration, BundleAdjustmentResult* result) {
  const std::vector<ReprojectionObservation>& observations = *ctx->observations;
  ceres::Problem problem(optim_internal::BorrowingProblemOptions());
  std::vector<char> point_in_problem(ctx->points->size(), 0);
  ctx->pose_in_problem.assign(ctx->pose_blocks.size(), 0);
  for (size_t i = 0; i < observations.size(); ++i) {
    if (excluded[i]) continue;
    const ReprojectionObservation& obs = observations[i];
    ceres::LossFunction* loss = nullptr;
    if (robust) loss = obs.IsStereo() ? ctx->huber_stereo.get() : ctx->huber_mono.get();
    problem.AddResidualBlock(ctx->costs[i].get(), loss, ctx->pose_blocks[obs.pose_index].data(),
                             (*ctx->points)[obs.point_index].data());
    ctx->pose_in_problem[obs.pose_index] = 1;
    point_in_problem[obs.point_index] = 1;
  }
  SolveSummary summary;
  if (problem.NumResidualBlocks() == 0) return summary;

  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  int num_free_poses = 0, num_free_points = 0;
  for (size_t p = 0; p < point_in_problem.size(); ++p) {
    if (!point_in_problem[p]) continue;
    ordering->AddElementToGroup((*ctx->points)[p].data(), 0);
    ++num_free_points;
  }
  for (size_t c = 0; c < ctx->pose_blocks.size(); ++c) {
    if (!ctx->pose_in_problem[c]) continue;
    double* block = ctx->pose_blocks[c].data();
    problem.SetManifold(block, ctx->pose_manifold.get());
    if ((*ctx->pose_fixed)[c]) {
      problem.SetParameterBlockConstant(block);
    } else {
      ++num_free_poses;
    }
    ordering->AddElementToGroup(block, 1);
  }

  ceres::Solver::Options solver_options;
  optim_internal::ApplySolverOptions(ctx->options->solver, max_iterations, &solver_options);
  if (num_free_poses == 0) {
    // Structure only: independent 3x3 blocks, no Schur complement to form.
    solver_options.linear_solver_type =
        HasSparseSolver() ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  } else {
    solver_options.linear_solver_type =
        ChooseBundleAdjustmentSolver(num_free_poses, ctx->options->solver);
    solver_options.linear_solver_ordering = ordering;
    solver_options.preconditioner_type = ceres::SCHUR_JACOBI;
  }
  optim_internal::AbortCallback callback(ctx->options->abort, &ctx->options->on_iteration,
                                         first_iteration);
  solver_options.callbacks.push_back(&callback);
  summary = optim_internal::RunSolver(solver_options, &problem);
  summary.aborted = callback.aborted();
  if (first_iteration == 0) {
    result->num_free_poses = num_free_poses;
    result->num_free_points = num_free_points;
    result->num_residuals = problem.NumResidualBlocks();
  }
  return summary;
}

// Marks observations over the chi-square gate or behind their camera; returns the count.
int ClassifyOutliers(const BaContext& ctx, std::vector<bool>* outlier) {
  int count = 0;
  const std::vector<ReprojectionObservation>& observations = *ctx.observations;
  for (size_t i = 0; i < observations.size(); ++i) {
    const ReprojectionObservation& obs = observations[i];
    const Eigen::Vector3d x_cam = optim_internal::TransformByPose<double>(
        ctx.pose_blocks[obs.pose_index].data(), (*ctx.points)[obs.point_index]);
    const double chi2 = optim_internal::MeasurementChi2(ctx.intrinsics, obs.pixel, obs.right_x,
                                                        ctx.sqrt_info[i], x_cam);
    const double gate = obs.IsStereo() ? ctx.options->chi2_stereo : ctx.options->chi2_mono;
    (*outlier)[i] = !(chi2 <= gate);
    if ((*outlier)[i]) ++count;
  }
  return count;
}

}  // namespace

BundleAdjustmentResult BundleAdjust(const Camera& camera, const std::vector<double>& level_sigma2,
                                    std::vector<Rigid3d>* poses,
                                    const std::vector<bool>& pose_fixed,
                                    std::vector<Eigen::Vector3d>* points,
                                    const std::vector<ReprojectionObservation>& observations,
                                    std::vector<bool>* observation_outlier,
                                    const BundleAdjustmentOptions& options) {
  Timer timer;
  CHECK(poses != nullptr && points != nullptr);
  CHECK_EQ(pose_fixed.size(), poses->size());
  std::string why;
  CHECK(options.Check(&why)) << why;

  BaContext ctx;
  ctx.camera = &camera;
  ctx.observations = &observations;
  ctx.pose_fixed = &pose_fixed;
  ctx.points = points;
  ctx.options = &options;
  ctx.intrinsics = PinholeIntrinsics::FromCamera(camera);
  ctx.pose_blocks.reserve(poses->size());
  for (const Rigid3d& pose : *poses) ctx.pose_blocks.push_back(ToPoseBlock(pose));
  ctx.costs.resize(observations.size());
  ctx.sqrt_info.resize(observations.size());
  for (size_t i = 0; i < observations.size(); ++i) {
    const ReprojectionObservation& obs = observations[i];
    CHECK(obs.pose_index >= 0 && static_cast<size_t>(obs.pose_index) < poses->size())
        << "observation " << i << ": pose_index " << obs.pose_index << " out of range";
    CHECK(obs.point_index >= 0 && static_cast<size_t>(obs.point_index) < points->size())
        << "observation " << i << ": point_index " << obs.point_index << " out of range";
    CHECK(!obs.IsStereo() || camera.IsStereo()) << "stereo observation, mono camera";
    ctx.sqrt_info[i] = optim_internal::SqrtInformation(level_sigma2, obs.octave);
    ctx.costs[i].reset(NewCost(ctx.intrinsics, obs, ctx.sqrt_info[i], options.analytic_jacobians));
  }
  ctx.pose_manifold = NewPoseManifold();
  ctx.huber_mono = std::make_unique<ceres::HuberLoss>(std::sqrt(options.chi2_mono));
  ctx.huber_stereo = std::make_unique<ceres::HuberLoss>(std::sqrt(options.chi2_stereo));

  BundleAdjustmentResult result;
  std::vector<bool> outlier(observations.size(), false);
  if (optim_internal::IsAborted(options.abort)) {
    result.aborted = true;
  } else {
    result.first_pass =
        SolvePass(&ctx, outlier, options.robust, options.num_iterations, 0, &result);
    result.aborted = result.first_pass.aborted || optim_internal::IsAborted(options.abort);
    if (!result.aborted && options.second_pass_iterations > 0) {
      ClassifyOutliers(ctx, &outlier);
      result.second_pass =
          SolvePass(&ctx, outlier, /*robust=*/false, options.second_pass_iterations,
                    result.first_pass.num_iterations, &result);
      result.aborted = result.second_pass.aborted;
    }
    std::vector<char> observed(poses->size(), 0);
    for (const ReprojectionObservation& obs : observations) observed[obs.pose_index] = 1;
    for (size_t c = 0; c < poses->size(); ++c) {
      if (!pose_fixed[c] && observed[c]) (*poses)[c] = FromPoseBlock(ctx.pose_blocks[c].data());
    }
  }
  result.num_outliers = ClassifyOutliers(ctx, &outlier);
  if (observation_outlier != nullptr) *observation_outlier = std::move(outlier);
  result.seconds = timer.ElapsedSeconds();
  return result;
}

}  // namespace dfslam
