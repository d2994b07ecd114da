#include "dfslam/optim/sim3_optimization.h"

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

bool Sim3OptimizationOptions::Check(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(chi2_threshold > 0.0)) return fail("Sim3OptimizationOptions.chi2_threshold must be > 0");
  if (first_iterations < 1 || second_iterations_with_outliers < 0 ||
      second_iterations_without_outliers < 0) {
    return fail("Sim3OptimizationOptions iterations must be >= 1 (first) and >= 0 (second)");
  }
  if (min_inliers < 0) return fail("Sim3OptimizationOptions.min_inliers must be >= 0");
  return solver.Check(why);
}

namespace {

struct MatchTerms {
  std::unique_ptr<ceres::CostFunction> forward;  // point 2 into image 1
  std::unique_ptr<ceres::CostFunction> inverse;  // point 1 into image 2
  double sqrt_info1 = 1.0, sqrt_info2 = 1.0;
};

// Whether both directions of a match pass the gate at the similarity `block`.
bool IsInlier(const PinholeIntrinsics& k, const Sim3Match& m, const MatchTerms& terms,
              const double* block, double gate) {
  const Sim3d cam1_from_cam2 = FromSim3Block(block);
  const double chi2_1 = optim_internal::MeasurementChi2(k, m.pixel1, -1.0, terms.sqrt_info1,
                                                        cam1_from_cam2 * m.point2_in_cam2);
  const double chi2_2 = optim_internal::MeasurementChi2(
      k, m.pixel2, -1.0, terms.sqrt_info2, cam1_from_cam2.Inverse() * m.point1_in_cam1);
  return chi2_1 <= gate && chi2_2 <= gate;
}

int SolveAndCount(const PinholeIntrinsics& k, const std::vector<Sim3Match>& matches,
                  const std::vector<MatchTerms>& terms, ceres::Manifold* manifold,
                  ceres::LossFunction* loss, const Sim3OptimizationOptions& options, int iterations,
                  double* block, std::vector<bool>* outlier, int* num_iterations) {
  ceres::Problem problem(optim_internal::BorrowingProblemOptions());
  problem.AddParameterBlock(block, kSim3BlockSize, manifold);
  for (size_t i = 0; i < matches.size(); ++i) {
    if ((*outlier)[i]) continue;
    problem.AddResidualBlock(terms[i].forward.get(), loss, block);
    problem.AddResidualBlock(terms[i].inverse.get(), loss, block);
  }
  if (problem.NumResidualBlocks() > 0 && iterations > 0) {
    ceres::Solver::Options solver_options;
    optim_internal::ApplySolverOptions(options.solver, iterations, &solver_options);
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.num_threads = 1;
    *num_iterations += optim_internal::RunSolver(solver_options, &problem).num_iterations;
  }
  // Matches dropped before stay dropped (ORB-SLAM2 removes their edges).
  int inliers = 0;
  for (size_t i = 0; i < matches.size(); ++i) {
    if ((*outlier)[i]) continue;
    (*outlier)[i] = !IsInlier(k, matches[i], terms[i], block, options.chi2_threshold);
    if (!(*outlier)[i]) ++inliers;
  }
  return inliers;
}

}  // namespace

Sim3OptimizationResult OptimizeSim3(const Camera& camera, const std::vector<double>& level_sigma2,
                                    const std::vector<Sim3Match>& matches, Sim3d* cam1_from_cam2,
                                    std::vector<bool>* outliers,
                                    const Sim3OptimizationOptions& options) {
  CHECK(cam1_from_cam2 != nullptr);
  std::string why;
  CHECK(options.Check(&why)) << why;
  const PinholeIntrinsics k = PinholeIntrinsics::FromCamera(camera);
  std::vector<MatchTerms> terms(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    const Sim3Match& m = matches[i];
    terms[i].sqrt_info1 = optim_internal::SqrtInformation(level_sigma2, m.octave1);
    terms[i].sqrt_info2 = optim_internal::SqrtInformation(level_sigma2, m.octave2);
    terms[i].forward.reset(Sim3ProjectionError::Create(k, m.pixel1, terms[i].sqrt_info1,
                                                       m.point2_in_cam2, /*inverse=*/false));
    terms[i].inverse.reset(Sim3ProjectionError::Create(k, m.pixel2, terms[i].sqrt_info2,
                                                       m.point1_in_cam1, /*inverse=*/true));
  }
  Sim3d initial = *cam1_from_cam2;
  if (options.fix_scale) initial.scale = 1.0;
  Sim3Block block = ToSim3Block(initial);
  const std::unique_ptr<ceres::Manifold> manifold = NewSim3Manifold(options.fix_scale);
  ceres::HuberLoss huber(std::sqrt(options.chi2_threshold));

  Sim3OptimizationResult result;
  std::vector<bool> outlier(matches.size(), false);
  const int first_inliers =
      SolveAndCount(k, matches, terms, manifold.get(), &huber, options, options.first_iterations,
                    block.data(), &outlier, &result.num_iterations);
  if (first_inliers < options.min_inliers) {
    if (outliers != nullptr) *outliers = std::move(outlier);
    return result;
  }
  const bool had_outliers = first_inliers < static_cast<int>(matches.size());
  const int second = had_outliers ? options.second_iterations_with_outliers
                                  : options.second_iterations_without_outliers;
  result.num_inliers = SolveAndCount(k, matches, terms, manifold.get(), &huber, options, second,
                                     block.data(), &outlier, &result.num_iterations);
  result.success = true;
  *cam1_from_cam2 = FromSim3Block(block.data());
  if (outliers != nullptr) *outliers = std::move(outlier);
  return result;
}

}  // namespace dfslam
