// Essential-graph optimisation closes a synthetic loop with accumulated drift.
#include "dfslam/optim/pose_graph.h"

#include <gtest/gtest.h>

#include <cstring>

#include "dfslam/util/random.h"

namespace dfslam {
namespace {

// Keyframes on a circle of radius 10 m, looking along the tangent.
std::vector<Sim3d> CircleTruth(int n) {
  std::vector<Sim3d> kf_from_world;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * M_PI * k / n;
    const Eigen::Vector3d position(10.0 * std::cos(a), 0.0, 10.0 * std::sin(a));
    const Eigen::Quaterniond world_from_kf(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()));
    const Rigid3d pose = Rigid3d(world_from_kf, position).Inverse();
    kf_from_world.emplace_back(pose);
  }
  return kf_from_world;
}

// A drifting odometry measurement of the true j_from_i: a constant rotation bias (about an axis
// near the vertical) and, optionally, a constant scale bias per step, as a visual odometry
// accumulates them, plus small translation noise. (A constant forward translation bias would
// only change the loop's size, which a loop closure cannot observe.)
// Draws are never arguments of one call: their order would be unspecified (GCC evaluates a
// call's arguments right to left, clang left to right), and the same seed gave each compiler
// another scene. One draw per declarator, in GCC's former order, keeps the tuned scenes.
Sim3d DriftedMeasurement(const Sim3d& true_j_from_i, bool scale_drift, Random* random) {
  const double axis_z = random->Gaussian(0, 0.2), axis_x = random->Gaussian(0, 0.2);
  const Eigen::Vector3d axis(axis_x, 1.0, axis_z);
  const double z = random->Gaussian(0, 0.005), y = random->Gaussian(0, 0.005),
               x = random->Gaussian(0, 0.005);
  const Sim3d drift(scale_drift ? std::exp(0.01) : 1.0,
                    Eigen::Quaterniond(Eigen::AngleAxisd(0.01, axis.normalized())),
                    Eigen::Vector3d(x, y, z));
  return drift * true_j_from_i;
}

double CenterRms(const std::vector<Sim3d>& a, const std::vector<Sim3d>& b) {
  double sum = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    sum += (a[k].Inverse().translation - b[k].Inverse().translation).squaredNorm();
  }
  return std::sqrt(sum / a.size());
}

struct LoopCase {
  std::vector<Sim3d> truth, estimate;
  std::vector<PoseGraphEdge> edges;
};

LoopCase MakeLoop(int n, bool scale_drift, uint64_t seed) {
  Random random(seed);
  LoopCase c;
  c.truth = CircleTruth(n);
  c.estimate.push_back(c.truth[0]);
  for (int k = 0; k + 1 < n; ++k) {
    const Sim3d measured =
        DriftedMeasurement(c.truth[k + 1] * c.truth[k].Inverse(), scale_drift, &random);
    c.edges.push_back({k, k + 1, measured, 1.0});
    c.estimate.push_back(measured * c.estimate[k]);  // dead reckoning accumulates the drift
  }
  for (int k = 0; k + 2 < n; k += 2) {  // covisibility edges, measured from the drifted poses
    c.edges.push_back({k, k + 2, c.estimate[k + 2] * c.estimate[k].Inverse(), 1.0});
  }
  // The loop edge, measured exactly (as the Sim3 refinement would give it).
  c.edges.push_back({n - 1, 0, c.truth[0] * c.truth[n - 1].Inverse(), 1.0});
  return c;
}

TEST(PoseGraphTest, ClosesALoopWithScaleDrift) {
  LoopCase c = MakeLoop(40, true, 51);
  const double before = CenterRms(c.estimate, c.truth);
  ASSERT_GT(before, 1.0);
  std::vector<bool> fixed(c.estimate.size(), false);
  fixed[0] = true;
  const Sim3d fixed_before = c.estimate[0];
  const PoseGraphResult result = OptimizeEssentialGraph(&c.estimate, fixed, c.edges);
  const double after = CenterRms(c.estimate, c.truth);
  EXPECT_LT(after, 0.2 * before) << "before " << before << " after " << after;
  EXPECT_EQ(result.num_free_vertices, 39);
  EXPECT_EQ(result.summary.linear_solver, ceres::DENSE_NORMAL_CHOLESKY);
  EXPECT_EQ(std::memcmp(&c.estimate[0].scale, &fixed_before.scale, sizeof(double)), 0);
  EXPECT_EQ(c.estimate[0].translation, fixed_before.translation);
  // The scale drift is spread: the last keyframe's scale comes back towards 1.
  EXPECT_LT(std::abs(std::log(c.estimate[39].scale)), 0.1);
}

TEST(PoseGraphTest, FixedScaleForStereoAndSparseSolverForLargeGraphs) {
  LoopCase c = MakeLoop(120, false, 52);
  const double before = CenterRms(c.estimate, c.truth);
  std::vector<bool> fixed(c.estimate.size(), false);
  fixed[0] = true;
  PoseGraphOptions options;
  options.fix_scale = true;
  const PoseGraphResult result = OptimizeEssentialGraph(&c.estimate, fixed, c.edges, options);
  EXPECT_LT(CenterRms(c.estimate, c.truth), 0.2 * before);
  EXPECT_EQ(result.summary.linear_solver, ceres::SPARSE_NORMAL_CHOLESKY);
  for (const Sim3d& s : c.estimate) EXPECT_EQ(s.scale, 1.0);
}

TEST(PoseGraphTest, CorrectPointMovesWithItsKeyframe) {
  const Sim3d old_kf(2.0, Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d(1, 2, 3));
  const Sim3d new_kf(0.5, Eigen::Quaterniond(Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitX())),
                     Eigen::Vector3d(-1, 0, 4));
  const Eigen::Vector3d point(0.3, -0.7, 5.0);
  const Eigen::Vector3d corrected = CorrectPointBySim3(old_kf, new_kf, point);
  // Same coordinates in the keyframe before and after the correction.
  EXPECT_LT((new_kf * corrected - old_kf * point).norm(), 1e-12);
  const Rigid3d rigid = RigidFromSim3(new_kf);
  EXPECT_LT((rigid * corrected - (new_kf * corrected) / new_kf.scale).norm(), 1e-12);
}

}  // namespace
}  // namespace dfslam
