// Residual functors and manifolds of module optim: zero at the truth, Jacobians (autodiff)
// against numeric differentiation through ceres::GradientChecker, manifold invariants.
#include "dfslam/optim/residuals.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold_test_utils.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "dfslam/optim/manifolds.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

PinholeIntrinsics TestIntrinsics() { return {500.0, 510.0, 320.0, 240.0, 40.0}; }

Rigid3d TestPose() {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                 Eigen::Vector3d(0.1, -0.2, 0.5));
}

Sim3d TestSim3() {
  return Sim3d(1.7,
               Eigen::Quaterniond(Eigen::AngleAxisd(-0.4, Eigen::Vector3d(0, 1, 1).normalized())),
               Eigen::Vector3d(0.3, 0.1, -0.2));
}

// Evaluates `cost` and returns the residual vector.
Eigen::VectorXd Evaluate(const ceres::CostFunction& cost, std::vector<double*> blocks) {
  Eigen::VectorXd residual(cost.num_residuals());
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residual.data(), nullptr));
  return residual;
}

// Compares the autodiff Jacobians (in the tangent spaces) with central numeric differences.
// The tolerance is relative to the largest entry: GradientChecker's own per-entry relative test
// flags entries that are zero up to rounding.
void ExpectJacobiansMatchNumeric(const ceres::CostFunction& cost,
                                 const std::vector<const ceres::Manifold*>& manifolds,
                                 std::vector<double*> blocks) {
  ceres::NumericDiffOptions numeric_options;
  numeric_options.relative_step_size = 1e-7;
  ceres::GradientChecker checker(&cost, &manifolds, numeric_options);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(blocks.data(), 1e-6, &results);
  ASSERT_TRUE(results.return_value);
  ASSERT_EQ(results.local_jacobians.size(), blocks.size());
  for (size_t b = 0; b < blocks.size(); ++b) {
    const ceres::Matrix& user = results.local_jacobians[b];
    const ceres::Matrix& numeric = results.local_numeric_jacobians[b];
    ASSERT_EQ(user.rows(), numeric.rows());
    ASSERT_EQ(user.cols(), numeric.cols());
    const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
    EXPECT_LT((user - numeric).cwiseAbs().maxCoeff(), 1e-6 * scale) << "block " << b << "\n"
                                                                    << results.error_log;
  }
}

TEST(ReprojectionErrorTest, ZeroAtTruthAndWeighted) {
  const PinholeIntrinsics k = TestIntrinsics();
  const Rigid3d cam_from_world = TestPose();
  Eigen::Vector3d point(0.4, -0.3, 4.0);
  const Eigen::Vector3d x = cam_from_world * point;
  const Eigen::Vector2d uv(k.fx * x.x() / x.z() + k.cx, k.fy * x.y() / x.z() + k.cy);
  PoseBlock pose = ToPoseBlock(cam_from_world);

  std::unique_ptr<ceres::CostFunction> mono(ReprojectionError<2>::Create(k, uv, 0.5));
  EXPECT_LT(Evaluate(*mono, {pose.data(), point.data()}).norm(), 1e-9);
  std::unique_ptr<ceres::CostFunction> stereo(
      ReprojectionError<3>::Create(k, Eigen::Vector3d(uv.x(), uv.y(), uv.x() - k.bf / x.z()), 0.5));
  EXPECT_LT(Evaluate(*stereo, {pose.data(), point.data()}).norm(), 1e-9);

  // One pixel off in u, weight 0.5: residual 0.5 (and the same in u_right for stereo).
  std::unique_ptr<ceres::CostFunction> off(ReprojectionError<3>::Create(
      k, Eigen::Vector3d(uv.x() + 1, uv.y(), uv.x() + 1 - k.bf / x.z()), 0.5));
  const Eigen::VectorXd r = Evaluate(*off, {pose.data(), point.data()});
  EXPECT_NEAR(r(0), 0.5, 1e-9);
  EXPECT_NEAR(r(1), 0.0, 1e-9);
  EXPECT_NEAR(r(2), 0.5, 1e-9);
}

TEST(ReprojectionErrorTest, JacobiansMatchNumericDifferentiation) {
  const PinholeIntrinsics k = TestIntrinsics();
  PoseBlock pose = ToPoseBlock(TestPose());
  Eigen::Vector3d point(0.4, -0.3, 4.0);
  const std::unique_ptr<ceres::Manifold> manifold = NewPoseManifold();
  std::unique_ptr<ceres::CostFunction> mono(
      ReprojectionError<2>::Create(k, Eigen::Vector2d(300, 200), 0.8));
  ExpectJacobiansMatchNumeric(*mono, {manifold.get(), nullptr}, {pose.data(), point.data()});
  std::unique_ptr<ceres::CostFunction> stereo(
      ReprojectionError<3>::Create(k, Eigen::Vector3d(300, 200, 290), 0.8));
  ExpectJacobiansMatchNumeric(*stereo, {manifold.get(), nullptr}, {pose.data(), point.data()});
  std::unique_ptr<ceres::CostFunction> analytic_mono(
      AnalyticReprojectionError<2>::Create(k, Eigen::Vector2d(300, 200), 0.8));
  ExpectJacobiansMatchNumeric(*analytic_mono, {manifold.get(), nullptr},
                              {pose.data(), point.data()});
  std::unique_ptr<ceres::CostFunction> analytic_stereo(
      AnalyticReprojectionError<3>::Create(k, Eigen::Vector3d(300, 200, 290), 0.8));
  ExpectJacobiansMatchNumeric(*analytic_stereo, {manifold.get(), nullptr},
                              {pose.data(), point.data()});
  std::unique_ptr<ceres::CostFunction> pose_only(
      PoseOnlyReprojectionError<3>::Create(k, Eigen::Vector3d(300, 200, 290), 0.8, point));
  ExpectJacobiansMatchNumeric(*pose_only, {manifold.get()}, {pose.data()});
}

// Tangent-space Jacobians (J_ambient * PlusJacobian) of a (pose, point) cost function.
std::vector<Eigen::MatrixXd> TangentJacobians(const ceres::CostFunction& cost, PoseBlock* pose,
                                              Eigen::Vector3d* point,
                                              const ceres::Manifold& manifold,
                                              Eigen::VectorXd* residual) {
  const int n = cost.num_residuals();
  Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor> j_pose(n, 7);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> j_point(n, 3);
  double* jacobians[2] = {j_pose.data(), j_point.data()};
  double* blocks[2] = {pose->data(), point->data()};
  residual->resize(n);
  EXPECT_TRUE(cost.Evaluate(blocks, residual->data(), jacobians));
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus;
  EXPECT_TRUE(manifold.PlusJacobian(pose->data(), plus.data()));
  return {j_pose * plus, j_point};
}

// Central differences through Manifold::Plus in the tangent space of the pose. (GradientChecker
// differentiates the quaternion's ambient coordinates, which loses accuracy for some
// orientations, e.g. |w| ~ 0.01: 0.2% error where the Plus-based difference agrees with the
// analytic and the autodiff Jacobians to 1e-9.)
void ExpectTangentJacobiansMatchCentralDifferences(const ceres::CostFunction& cost,
                                                   const PoseBlock& pose,
                                                   const Eigen::Vector3d& point,
                                                   const ceres::Manifold& manifold) {
  const int n = cost.num_residuals();
  PoseBlock pose_copy = pose;
  Eigen::Vector3d point_copy = point;
  Eigen::VectorXd residual;
  const std::vector<Eigen::MatrixXd> analytic =
      TangentJacobians(cost, &pose_copy, &point_copy, manifold, &residual);
  const double h = 1e-6;
  auto eval = [&](const PoseBlock& x, const Eigen::Vector3d& p) {
    Eigen::VectorXd r(n);
    const double* blocks[2] = {x.data(), p.data()};
    EXPECT_TRUE(cost.Evaluate(blocks, r.data(), nullptr));
    return r;
  };
  Eigen::MatrixXd numeric_pose(n, 6), numeric_point(n, 3);
  for (int d = 0; d < 6; ++d) {
    Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
    PoseBlock plus, minus;
    delta[d] = h;
    manifold.Plus(pose.data(), delta.data(), plus.data());
    delta[d] = -h;
    manifold.Plus(pose.data(), delta.data(), minus.data());
    numeric_pose.col(d) = (eval(plus, point) - eval(minus, point)) / (2 * h);
  }
  for (int d = 0; d < 3; ++d) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step[d] = h;
    numeric_point.col(d) = (eval(pose, point + step) - eval(pose, point - step)) / (2 * h);
  }
  const double scale = std::max(1.0, numeric_pose.cwiseAbs().maxCoeff());
  EXPECT_LT((analytic[0] - numeric_pose).cwiseAbs().maxCoeff(), 1e-6 * scale);
  EXPECT_LT((analytic[1] - numeric_point).cwiseAbs().maxCoeff(),
            1e-6 * std::max(1.0, numeric_point.cwiseAbs().maxCoeff()));
}

template <int kDim>
void ExpectAnalyticMatchesAutodiff(const Eigen::Matrix<double, kDim, 1>& measured) {
  const PinholeIntrinsics k = TestIntrinsics();
  Random random(5);
  const std::unique_ptr<ceres::Manifold> manifold = NewPoseManifold();
  for (int trial = 0; trial < 20; ++trial) {
    // One draw per declarator, in the order GCC evaluated them as arguments of one call (right
    // to left; clang goes left to right, which made other poses).
    const double qz = random.Gaussian(), qy = random.Gaussian(), qx = random.Gaussian(),
                 qw = random.Gaussian();
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    const double tz = random.Uniform(-1, 1), ty = random.Uniform(-1, 1), tx = random.Uniform(-1, 1);
    PoseBlock pose = ToPoseBlock(Rigid3d(q.normalized(), Eigen::Vector3d(tx, ty, tz)));
    // A point 2-6 m in front of the camera.
    const Rigid3d cam_from_world = FromPoseBlock(pose.data());
    const double pz = random.Uniform(2, 6), py = random.Uniform(-1, 1), px = random.Uniform(-1, 1);
    Eigen::Vector3d point = cam_from_world.Inverse() * Eigen::Vector3d(px, py, pz);
    std::unique_ptr<ceres::CostFunction> autodiff(
        ReprojectionError<kDim>::Create(k, measured, 0.7));
    std::unique_ptr<ceres::CostFunction> analytic(
        AnalyticReprojectionError<kDim>::Create(k, measured, 0.7));
    Eigen::VectorXd r_auto, r_analytic;
    const auto j_auto = TangentJacobians(*autodiff, &pose, &point, *manifold, &r_auto);
    const auto j_analytic = TangentJacobians(*analytic, &pose, &point, *manifold, &r_analytic);
    EXPECT_LT((r_auto - r_analytic).norm(), 1e-9);
    for (int b = 0; b < 2; ++b) {
      const double scale = std::max(1.0, j_auto[b].cwiseAbs().maxCoeff());
      EXPECT_LT((j_auto[b] - j_analytic[b]).cwiseAbs().maxCoeff(), 1e-10 * scale)
          << "block " << b << "\nautodiff\n"
          << j_auto[b] << "\nanalytic\n"
          << j_analytic[b];
    }
    SCOPED_TRACE(trial);
    ExpectTangentJacobiansMatchCentralDifferences(*analytic, pose, point, *manifold);
  }
}

TEST(AnalyticReprojectionErrorTest, MatchesAutodiffAndNumericMono) {
  ExpectAnalyticMatchesAutodiff<2>(Eigen::Vector2d(300, 200));
}

TEST(AnalyticReprojectionErrorTest, MatchesAutodiffAndNumericStereo) {
  ExpectAnalyticMatchesAutodiff<3>(Eigen::Vector3d(300, 200, 280));
}

TEST(Sim3ProjectionErrorTest, ForwardAndInverseZeroAtTruth) {
  const PinholeIntrinsics k = TestIntrinsics();
  const Sim3d cam1_from_cam2 = TestSim3();
  const Eigen::Vector3d point2(0.2, 0.1, 3.0);
  const Eigen::Vector3d point1 = cam1_from_cam2 * point2;
  auto project = [&k](const Eigen::Vector3d& x) {
    return Eigen::Vector2d(k.fx * x.x() / x.z() + k.cx, k.fy * x.y() / x.z() + k.cy);
  };
  Sim3Block block = ToSim3Block(cam1_from_cam2);
  std::unique_ptr<ceres::CostFunction> forward(
      Sim3ProjectionError::Create(k, project(point1), 1.0, point2, false));
  std::unique_ptr<ceres::CostFunction> inverse(
      Sim3ProjectionError::Create(k, project(point2), 1.0, point1, true));
  EXPECT_LT(Evaluate(*forward, {block.data()}).norm(), 1e-9);
  EXPECT_LT(Evaluate(*inverse, {block.data()}).norm(), 1e-9);
  for (bool fix_scale : {false, true}) {
    const std::unique_ptr<ceres::Manifold> manifold = NewSim3Manifold(fix_scale);
    ExpectJacobiansMatchNumeric(*forward, {manifold.get()}, {block.data()});
    ExpectJacobiansMatchNumeric(*inverse, {manifold.get()}, {block.data()});
  }
}

TEST(Sim3EdgeErrorTest, ZeroForConsistentPosesAndSensitiveToEachPart) {
  const Sim3d i_from_world = TestSim3();
  const Sim3d j_from_world(0.6,
                           Eigen::Quaterniond(Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitY())),
                           Eigen::Vector3d(-1, 0.5, 2));
  const Sim3d j_from_i = j_from_world * i_from_world.Inverse();
  Sim3Block bi = ToSim3Block(i_from_world);
  Sim3Block bj = ToSim3Block(j_from_world);
  std::unique_ptr<ceres::CostFunction> edge(Sim3EdgeError::Create(j_from_i, 2.0));
  EXPECT_LT(Evaluate(*edge, {bi.data(), bj.data()}).norm(), 1e-12);

  // A pure scale error of measured scale x e^0.1 shows in the last residual only: 2 * 0.1.
  Sim3d scaled = j_from_i;
  scaled.scale *= std::exp(0.1);
  scaled.translation *= std::exp(0.1);
  std::unique_ptr<ceres::CostFunction> scale_edge(Sim3EdgeError::Create(scaled, 2.0));
  const Eigen::VectorXd r = Evaluate(*scale_edge, {bi.data(), bj.data()});
  EXPECT_NEAR(r(6), 0.2, 1e-12);
  EXPECT_LT(r.head<6>().norm(), 1e-12);

  const std::unique_ptr<ceres::Manifold> manifold = NewSim3Manifold(false);
  bj[4] += 0.05;  // away from the optimum
  ExpectJacobiansMatchNumeric(*edge, {manifold.get(), manifold.get()}, {bi.data(), bj.data()});
}

TEST(ManifoldsTest, BlocksRoundTrip) {
  const Rigid3d pose = TestPose();
  const Rigid3d back = FromPoseBlock(ToPoseBlock(pose).data());
  EXPECT_LT(back.rotation.angularDistance(pose.rotation), 1e-15);
  EXPECT_LT((back.translation - pose.translation).norm(), 1e-15);
  const Sim3d sim = TestSim3();
  const Sim3d sim_back = FromSim3Block(ToSim3Block(sim).data());
  EXPECT_NEAR(sim_back.scale, sim.scale, 1e-14);
  EXPECT_LT(sim_back.rotation.angularDistance(sim.rotation), 1e-15);
}

TEST(ManifoldsTest, InvariantsHold) {
  using ceres::Vector;
  using namespace ceres;  // NOLINT: the invariant macro names its matchers unqualified
  Random random(7);
  auto random_quaternion = [&random]() {  // draws in the order GCC evaluated four arguments
    const double z = random.Gaussian(), y = random.Gaussian(), x = random.Gaussian(),
                 w = random.Gaussian();
    return Eigen::Quaterniond(w, x, y, z).normalized();
  };
  {
    const std::unique_ptr<ceres::Manifold> owner = NewPoseManifold();
    const ceres::Manifold& manifold = *owner;
    EXPECT_EQ(manifold.AmbientSize(), 7);
    EXPECT_EQ(manifold.TangentSize(), 6);
    const PoseBlock xb = ToPoseBlock(Rigid3d(random_quaternion(), Eigen::Vector3d(1, 2, 3)));
    const PoseBlock yb = ToPoseBlock(Rigid3d(random_quaternion(), Eigen::Vector3d(-1, 0, 2)));
    const Vector x = Eigen::Map<const Vector>(xb.data(), 7);
    const Vector y = Eigen::Map<const Vector>(yb.data(), 7);
    Vector delta(6);
    delta << 0.1, -0.2, 0.05, 0.3, 0.4, -0.5;
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
  for (bool fix_scale : {false, true}) {
    const std::unique_ptr<ceres::Manifold> owner = NewSim3Manifold(fix_scale);
    const ceres::Manifold& manifold = *owner;
    EXPECT_EQ(manifold.AmbientSize(), 8);
    EXPECT_EQ(manifold.TangentSize(), fix_scale ? 6 : 7);
    const Sim3Block xb = ToSim3Block(Sim3d(2.0, random_quaternion(), Eigen::Vector3d(1, 2, 3)));
    // With a fixed scale, y must share x's scale to be reachable.
    const Sim3Block yb =
        ToSim3Block(Sim3d(fix_scale ? 2.0 : 0.5, random_quaternion(), Eigen::Vector3d(0, 1, 0)));
    const Vector x = Eigen::Map<const Vector>(xb.data(), 8);
    const Vector y = Eigen::Map<const Vector>(yb.data(), 8);
    Vector delta = Vector::Constant(manifold.TangentSize(), 0.1);
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
}

}  // namespace
}  // namespace dfslam
