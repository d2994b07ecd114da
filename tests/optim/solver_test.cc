// Linear solver choice by problem size, option checks and MakeLevelSigma2.
#include "dfslam/optim/solver.h"

#include <gtest/gtest.h>

#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/optim/pose_graph.h"
#include "dfslam/optim/pose_optimization.h"
#include "dfslam/optim/sim3_optimization.h"
#include "dfslam/optim/types.h"

namespace dfslam {
namespace {

TEST(SolverTest, ChoosesDenseSchurForSmallAndSparseSchurForLargeProblems) {
  SolverOptions options;
  ASSERT_TRUE(HasSparseSolver());  // Debian's Ceres has SuiteSparse
  EXPECT_EQ(PreferredSparseLibrary(), ceres::SUITE_SPARSE);
  EXPECT_EQ(ChooseBundleAdjustmentSolver(1, options), ceres::DENSE_SCHUR);
  EXPECT_EQ(ChooseBundleAdjustmentSolver(options.dense_max_poses, options), ceres::DENSE_SCHUR);
  EXPECT_EQ(ChooseBundleAdjustmentSolver(options.dense_max_poses + 1, options),
            ceres::SPARSE_SCHUR);
  EXPECT_EQ(ChooseBundleAdjustmentSolver(5000, options), ceres::SPARSE_SCHUR);
  EXPECT_EQ(ChoosePoseGraphSolver(10, options), ceres::DENSE_NORMAL_CHOLESKY);
  EXPECT_EQ(ChoosePoseGraphSolver(500, options), ceres::SPARSE_NORMAL_CHOLESKY);

  options.linear_solver = LinearSolverChoice::kIterative;
  EXPECT_EQ(ChooseBundleAdjustmentSolver(3, options), ceres::ITERATIVE_SCHUR);
  EXPECT_EQ(ChoosePoseGraphSolver(3, options), ceres::CGNR);
  options.linear_solver = LinearSolverChoice::kSparse;
  EXPECT_EQ(ChooseBundleAdjustmentSolver(3, options), ceres::SPARSE_SCHUR);
  options.linear_solver = LinearSolverChoice::kDense;
  EXPECT_EQ(ChooseBundleAdjustmentSolver(3000, options), ceres::DENSE_SCHUR);
}

TEST(SolverTest, OptionChecksNameTheField) {
  std::string why;
  SolverOptions solver;
  EXPECT_TRUE(solver.Check(&why));
  solver.num_threads = 0;
  EXPECT_FALSE(solver.Check(&why));
  EXPECT_NE(why.find("num_threads"), std::string::npos);

  BundleAdjustmentOptions ba;
  EXPECT_TRUE(ba.Check(&why));
  ba.second_pass_iterations = -1;
  EXPECT_FALSE(ba.Check(&why));
  EXPECT_NE(why.find("second_pass_iterations"), std::string::npos);
  ba = BundleAdjustmentOptions();
  ba.solver.num_threads = 0;
  EXPECT_FALSE(ba.Check(&why));

  PoseOptimizationOptions pose;
  EXPECT_TRUE(pose.Check(&why));
  pose.num_rounds = 0;
  EXPECT_FALSE(pose.Check(&why));
  EXPECT_NE(why.find("num_rounds"), std::string::npos);

  Sim3OptimizationOptions sim3;
  EXPECT_TRUE(sim3.Check(&why));
  sim3.chi2_threshold = 0.0;
  EXPECT_FALSE(sim3.Check(&why));

  PoseGraphOptions graph;
  EXPECT_TRUE(graph.Check(&why));
  graph.num_iterations = 0;
  EXPECT_FALSE(graph.Check(&why));
}

TEST(SolverTest, PresetsFollowOrbSlam2) {
  const BundleAdjustmentOptions local = LocalBundleAdjustmentOptions();
  EXPECT_EQ(local.num_iterations, 5);
  EXPECT_EQ(local.second_pass_iterations, 10);
  EXPECT_TRUE(local.robust);
  const BundleAdjustmentOptions global = GlobalBundleAdjustmentOptions(10);
  EXPECT_EQ(global.num_iterations, 10);
  EXPECT_EQ(global.second_pass_iterations, 0);
  EXPECT_EQ(TwoViewBundleAdjustmentOptions().num_iterations, 20);
}

TEST(LevelSigma2Test, PowersOfTheSquaredScaleFactor) {
  const std::vector<double> sigma2 = MakeLevelSigma2(1.2, 8);
  ASSERT_EQ(sigma2.size(), 8u);
  EXPECT_DOUBLE_EQ(sigma2[0], 1.0);
  EXPECT_NEAR(sigma2[1], 1.44, 1e-12);
  EXPECT_NEAR(sigma2[7], std::pow(1.2, 14), 1e-9);
}

}  // namespace
}  // namespace dfslam
