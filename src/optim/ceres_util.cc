#include "ceres_util.h"

#include <glog/logging.h>

#include <cmath>

#include "dfslam/util/timer.h"

namespace dfslam::optim_internal {

ceres::CallbackReturnType AbortCallback::operator()(const ceres::IterationSummary& summary) {
  if (on_iteration_ != nullptr && *on_iteration_) {
    (*on_iteration_)(first_iteration_ + summary.iteration);
  }
  if (IsAborted(abort_)) {
    aborted_ = true;
    return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
  }
  return ceres::SOLVER_CONTINUE;
}

ceres::Problem::Options BorrowingProblemOptions() {
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return options;
}

void ApplySolverOptions(const SolverOptions& options, int max_iterations,
                        ceres::Solver::Options* solver_options) {
  solver_options->minimizer_type = ceres::TRUST_REGION;
  solver_options->trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options->max_num_iterations = max_iterations;
  solver_options->function_tolerance = options.function_tolerance;
  solver_options->gradient_tolerance = options.gradient_tolerance;
  solver_options->parameter_tolerance = options.parameter_tolerance;
  solver_options->num_threads = options.num_threads;
  solver_options->sparse_linear_algebra_library_type = PreferredSparseLibrary();
  solver_options->logging_type = ceres::SILENT;
  solver_options->minimizer_progress_to_stdout = false;
}

SolveSummary RunSolver(const ceres::Solver::Options& solver_options, ceres::Problem* problem) {
  ceres::Solver::Summary summary;
  Timer timer;
  ceres::Solve(solver_options, problem, &summary);
  SolveSummary result;
  result.seconds = timer.ElapsedSeconds();
  // summary.iterations holds iteration 0 (the initial evaluation) and one entry per LM step.
  result.num_iterations =
      summary.iterations.empty() ? 0 : static_cast<int>(summary.iterations.size()) - 1;
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.linear_solver = summary.linear_solver_type_used;
  if (summary.termination_type == ceres::FAILURE) {
    LOG(WARNING) << "Ceres solve failed: " << summary.message;
  }
  VLOG(2) << summary.BriefReport();
  VLOG(3) << summary.FullReport();
  return result;
}

double SqrtInformation(const std::vector<double>& level_sigma2, int octave) {
  CHECK_GE(octave, 0) << "negative octave";
  CHECK_LT(static_cast<size_t>(octave), level_sigma2.size())
      << "octave " << octave << " beyond level_sigma2 (" << level_sigma2.size() << " levels)";
  CHECK_GT(level_sigma2[octave], 0.0);
  return 1.0 / std::sqrt(level_sigma2[octave]);
}

}  // namespace dfslam::optim_internal
