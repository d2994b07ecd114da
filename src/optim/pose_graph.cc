#include "dfslam/optim/pose_graph.h"

#include <ceres/problem.h>
#include <ceres/solver.h>
#include <glog/logging.h>

#include <memory>

#include "ceres_util.h"
#include "dfslam/optim/manifolds.h"
#include "dfslam/optim/residuals.h"

namespace dfslam {

bool PoseGraphOptions::Check(std::string* why) const {
  if (num_iterations < 1) {
    if (why != nullptr) *why = "PoseGraphOptions.num_iterations must be >= 1";
    return false;
  }
  return solver.Check(why);
}

PoseGraphResult OptimizeEssentialGraph(std::vector<Sim3d>* kf_from_world,
                                       const std::vector<bool>& fixed,
                                       const std::vector<PoseGraphEdge>& edges,
                                       const PoseGraphOptions& options) {
  CHECK(kf_from_world != nullptr);
  CHECK_EQ(fixed.size(), kf_from_world->size());
  std::string why;
  CHECK(options.Check(&why)) << why;
  const size_t n = kf_from_world->size();
  std::vector<Sim3Block> blocks(n);
  for (size_t v = 0; v < n; ++v) blocks[v] = ToSim3Block((*kf_from_world)[v]);

  // Declared before the problem, which borrows it (and owns the cost functions).
  const std::unique_ptr<ceres::Manifold> manifold_owner = NewSim3Manifold(options.fix_scale);
  ceres::Manifold* manifold = manifold_owner.get();
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::vector<char> used(n, 0);
  for (const PoseGraphEdge& edge : edges) {
    CHECK(edge.i >= 0 && static_cast<size_t>(edge.i) < n) << "edge vertex " << edge.i;
    CHECK(edge.j >= 0 && static_cast<size_t>(edge.j) < n) << "edge vertex " << edge.j;
    CHECK_NE(edge.i, edge.j);
    CHECK_GT(edge.j_from_i.scale, 0.0);
    problem.AddResidualBlock(Sim3EdgeError::Create(edge.j_from_i, edge.weight), nullptr,
                             blocks[edge.i].data(), blocks[edge.j].data());
    used[edge.i] = used[edge.j] = 1;
  }
  PoseGraphResult result;
  result.num_edges = static_cast<int>(edges.size());
  for (size_t v = 0; v < n; ++v) {
    if (!used[v]) continue;
    problem.SetManifold(blocks[v].data(), manifold);
    if (fixed[v]) {
      problem.SetParameterBlockConstant(blocks[v].data());
    } else {
      ++result.num_free_vertices;
    }
  }
  if (result.num_free_vertices == 0) return result;
  if (optim_internal::IsAborted(options.abort)) {
    result.summary.aborted = true;
    return result;
  }

  ceres::Solver::Options solver_options;
  optim_internal::ApplySolverOptions(options.solver, options.num_iterations, &solver_options);
  solver_options.linear_solver_type =
      ChoosePoseGraphSolver(result.num_free_vertices, options.solver);
  optim_internal::AbortCallback callback(options.abort, nullptr, 0);
  solver_options.callbacks.push_back(&callback);
  result.summary = optim_internal::RunSolver(solver_options, &problem);
  result.summary.aborted = callback.aborted();
  for (size_t v = 0; v < n; ++v) {
    if (used[v] && !fixed[v]) (*kf_from_world)[v] = FromSim3Block(blocks[v].data());
  }
  return result;
}

Eigen::Vector3d CorrectPointBySim3(const Sim3d& old_kf_from_world, const Sim3d& new_kf_from_world,
                                   const Eigen::Vector3d& point_in_world) {
  return new_kf_from_world.Inverse() * (old_kf_from_world * point_in_world);
}

Rigid3d RigidFromSim3(const Sim3d& kf_from_world) {
  return Rigid3d(kf_from_world.rotation, kf_from_world.translation / kf_from_world.scale);
}

}  // namespace dfslam
