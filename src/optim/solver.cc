#include "dfslam/optim/solver.h"

#include <ceres/solver.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dfslam/optim/types.h"

namespace dfslam {

std::vector<double> MakeLevelSigma2(double scale_factor, int num_levels) {
  std::vector<double> sigma2(static_cast<size_t>(std::max(num_levels, 0)), 1.0);
  for (size_t level = 1; level < sigma2.size(); ++level) {
    sigma2[level] = sigma2[level - 1] * scale_factor * scale_factor;
  }
  return sigma2;
}

bool SolverOptions::Check(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (dense_max_poses < 0) return fail("SolverOptions.dense_max_poses must be >= 0");
  if (num_threads < 1) return fail("SolverOptions.num_threads must be >= 1");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return fail("SolverOptions tolerances must be >= 0");
  }
  return true;
}

ceres::SparseLinearAlgebraLibraryType PreferredSparseLibrary() {
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    return ceres::SUITE_SPARSE;
  }
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    return ceres::EIGEN_SPARSE;
  }
  return ceres::CX_SPARSE;
}

bool HasSparseSolver() {
  return ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
         ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE) ||
         ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::CX_SPARSE);
}

namespace {

LinearSolverChoice Resolve(int num_free_poses, const SolverOptions& options) {
  if (options.linear_solver != LinearSolverChoice::kAuto) return options.linear_solver;
  if (num_free_poses <= options.dense_max_poses) return LinearSolverChoice::kDense;
  return HasSparseSolver() ? LinearSolverChoice::kSparse : LinearSolverChoice::kIterative;
}

}  // namespace

ceres::LinearSolverType ChooseBundleAdjustmentSolver(int num_free_poses,
                                                     const SolverOptions& options) {
  switch (Resolve(num_free_poses, options)) {
    case LinearSolverChoice::kSparse:
      return HasSparseSolver() ? ceres::SPARSE_SCHUR : ceres::ITERATIVE_SCHUR;
    case LinearSolverChoice::kIterative:
      return ceres::ITERATIVE_SCHUR;
    default:
      return ceres::DENSE_SCHUR;
  }
}

ceres::LinearSolverType ChoosePoseGraphSolver(int num_free_poses, const SolverOptions& options) {
  switch (Resolve(num_free_poses, options)) {
    case LinearSolverChoice::kSparse:
      return HasSparseSolver() ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::CGNR;
    case LinearSolverChoice::kIterative:
      return ceres::CGNR;
    default:
      return ceres::DENSE_NORMAL_CHOLESKY;
  }
}

}  // namespace dfslam
