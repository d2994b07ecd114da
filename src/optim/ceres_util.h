// Private helpers of module `optim`: Ceres option set-up, the abort / progress callback, and
// the quantities every optimiser needs per observation.
#ifndef DFSLAM_SRC_OPTIM_CERES_UTIL_H_
#define DFSLAM_SRC_OPTIM_CERES_UTIL_H_

#include <ceres/iteration_callback.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <atomic>
#include <functional>
#include <vector>

#include "dfslam/optim/solver.h"

namespace dfslam::optim_internal {

// Stops the solve (keeping the best parameters so far) once *abort becomes true, and reports
// every iteration to `on_iteration` with a running count (offset by `first_iteration`).
class AbortCallback : public ceres::IterationCallback {
 public:
  AbortCallback(const std::atomic<bool>* abort, const std::function<void(int)>* on_iteration,
                int first_iteration)
      : abort_(abort), on_iteration_(on_iteration), first_iteration_(first_iteration) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override;

  bool aborted() const { return aborted_; }

 private:
  const std::atomic<bool>* abort_;
  const std::function<void(int)>* on_iteration_;
  int first_iteration_;
  bool aborted_ = false;
};

// Problem options for problems whose cost functions, losses and manifolds the caller owns
// (so that several passes can share them).
ceres::Problem::Options BorrowingProblemOptions();

// Fills the common fields of `solver_options` (tolerances, threads, quiet logging).
void ApplySolverOptions(const SolverOptions& options, int max_iterations,
                        ceres::Solver::Options* solver_options);

// Runs ceres::Solve and summarises it (aborted stays false; the caller sets it).
SolveSummary RunSolver(const ceres::Solver::Options& solver_options, ceres::Problem* problem);

// sqrt(1 / level_sigma2[octave]) with bounds checking of the octave.
double SqrtInformation(const std::vector<double>& level_sigma2, int octave);

inline bool IsAborted(const std::atomic<bool>* abort) {
  return abort != nullptr && abort->load(std::memory_order_relaxed);
}

}  // namespace dfslam::optim_internal

#endif  // DFSLAM_SRC_OPTIM_CERES_UTIL_H_
