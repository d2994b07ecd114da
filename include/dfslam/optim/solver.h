// Solver settings shared by the optimisers of module `optim`, and the choice of Ceres linear
// solver by problem size.
#ifndef DFSLAM_OPTIM_SOLVER_H_
#define DFSLAM_OPTIM_SOLVER_H_

#include <ceres/types.h>

#include <string>

namespace dfslam {

// Which linear solver a Levenberg-Marquardt step uses. For bundle adjustment (points eliminated
// by the Schur complement) kDense / kSparse / kIterative mean DENSE_SCHUR / SPARSE_SCHUR /
// ITERATIVE_SCHUR (Schur-Jacobi preconditioner); for a pose graph (no points) they mean
// DENSE_NORMAL_CHOLESKY / SPARSE_NORMAL_CHOLESKY / CGNR.
enum class LinearSolverChoice { kAuto, kDense, kSparse, kIterative };

struct SolverOptions {
  // kAuto picks kDense up to `dense_max_poses` free poses and kSparse beyond (kIterative when no
  // sparse library is compiled into Ceres).
  LinearSolverChoice linear_solver = LinearSolverChoice::kAuto;
  // kAuto: largest number of free poses solved with a dense (reduced) system.
  int dense_max_poses = 50;
  // Threads for Jacobian evaluation and the linear solver (Ceres num_threads).
  int num_threads = 1;
  // Ceres stopping tolerances (relative cost decrease, max-norm gradient, relative step).
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;

  bool Check(std::string* why) const;
};

// Ceres linear solver for a bundle adjustment with `num_free_poses` poses being optimised.
ceres::LinearSolverType ChooseBundleAdjustmentSolver(int num_free_poses,
                                                     const SolverOptions& options);
// Ceres linear solver for a pose graph with `num_free_poses` vertices being optimised.
ceres::LinearSolverType ChoosePoseGraphSolver(int num_free_poses, const SolverOptions& options);
// SuiteSparse when Ceres was built with it, else Eigen's sparse Cholesky.
ceres::SparseLinearAlgebraLibraryType PreferredSparseLibrary();
// Whether Ceres has any sparse direct solver (SuiteSparse, CXSparse or Eigen sparse).
bool HasSparseSolver();

// What one Ceres solve did (one pass / round of an optimiser).
struct SolveSummary {
  int num_iterations = 0;     // LM iterations run (successful and unsuccessful)
  double initial_cost = 0.0;  // 0.5 * sum of (robustified) squared residuals before
  double final_cost = 0.0;    // ... and after
  double seconds = 0.0;       // wall time of ceres::Solve
  bool aborted = false;       // stopped by the abort flag
  ceres::LinearSolverType linear_solver = ceres::DENSE_SCHUR;  // the solver used
};

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_SOLVER_H_
