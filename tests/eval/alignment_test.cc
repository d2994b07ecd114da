#include "dfslam/eval/alignment.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/util/error.h"
#include "dfslam/util/random.h"

namespace dfslam::eval {
namespace {

Eigen::Matrix3Xd RandomPoints(int n, uint64_t seed) {
  Random rng(seed);
  Eigen::Matrix3Xd points(3, n);
  // One draw per declarator, in the order GCC evaluated them as constructor arguments (right to
  // left; clang goes left to right, which made other points).
  for (int i = 0; i < n; ++i) {
    const double z = rng.Uniform(0, 8), y = rng.Uniform(-2, 2), x = rng.Uniform(-5, 5);
    points.col(i) = Eigen::Vector3d(x, y, z);
  }
  return points;
}

Eigen::Matrix3Xd Apply(const Sim3d& t, const Eigen::Matrix3Xd& points) {
  Eigen::Matrix3Xd out(3, points.cols());
  for (int i = 0; i < points.cols(); ++i) out.col(i) = t * Eigen::Vector3d(points.col(i));
  return out;
}

void ExpectSim3Near(const Sim3d& actual, const Sim3d& expected, double tol) {
  EXPECT_NEAR(actual.scale, expected.scale, tol);
  EXPECT_LT((actual.rotation.toRotationMatrix() - expected.rotation.toRotationMatrix()).norm(),
            tol);
  EXPECT_LT((actual.translation - expected.translation).norm(), tol);
}

const Sim3d kSomeSim3(
    0.37, Eigen::Quaterniond(Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -1, 0.5).normalized())),
    Eigen::Vector3d(4.0, -2.5, 1.25));

TEST(UmeyamaTest, RecoversKnownSE3Exactly) {
  const Sim3d dst_from_src(1.0, kSomeSim3.rotation, kSomeSim3.translation);
  const Eigen::Matrix3Xd src = RandomPoints(50, 1);
  const Sim3d estimated = UmeyamaAlignment(src, Apply(dst_from_src, src), /*with_scale=*/false);
  ExpectSim3Near(estimated, dst_from_src, 1e-9);
}

TEST(UmeyamaTest, RecoversKnownSim3Exactly) {
  const Eigen::Matrix3Xd src = RandomPoints(50, 2);
  const Sim3d estimated = UmeyamaAlignment(src, Apply(kSomeSim3, src), /*with_scale=*/true);
  ExpectSim3Near(estimated, kSomeSim3, 1e-9);
}

TEST(UmeyamaTest, SE3FitIgnoresScaleWhenNotAsked) {
  const Eigen::Matrix3Xd src = RandomPoints(30, 3);
  const Sim3d estimated = UmeyamaAlignment(src, Apply(kSomeSim3, src), /*with_scale=*/false);
  EXPECT_EQ(estimated.scale, 1.0);
  // The rotation of a scaled copy is still the true rotation.
  EXPECT_LT((estimated.rotation.toRotationMatrix() - kSomeSim3.rotation.toRotationMatrix()).norm(),
            1e-9);
}

// Planar points (all z = 0) give a rank-2 covariance, where U V^T of the plain SVD can be a
// reflection. The test first checks that the configuration really does trigger that case, then
// that the alignment still returns the exact proper rotation.
TEST(UmeyamaTest, PlanarPointsThatMakeTheNaiveSolutionAReflection) {
  const int n = 12;
  Eigen::Matrix3Xd src(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    src.col(i) = Eigen::Vector3d(3.0 * std::cos(a), 1.5 * std::sin(a) + 0.1 * i, 0.0);
  }
  int reflections_seen = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Random rng(100 + trial);
    // Draws in the order GCC evaluated them as arguments (see RandomPoints).
    const double az = rng.Uniform(-1, 1), ay = rng.Uniform(-1, 1), ax = rng.Uniform(-1, 1);
    const Eigen::Vector3d axis = Eigen::Vector3d(ax, ay, az).normalized();
    const double tz = rng.Uniform(-3, 3), ty = rng.Uniform(-3, 3), tx = rng.Uniform(-3, 3);
    const double angle = rng.Uniform(0, M_PI), scale = rng.Uniform(0.2, 3.0);
    const Sim3d truth(scale, Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)),
                      Eigen::Vector3d(tx, ty, tz));
    const Eigen::Matrix3Xd dst = Apply(truth, src);
    const Eigen::Matrix3Xd sc = src.colwise() - src.rowwise().mean();
    const Eigen::Matrix3Xd dc = dst.colwise() - dst.rowwise().mean();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(dc * sc.transpose(),
                                          Eigen::ComputeFullU | Eigen::ComputeFullV);
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) ++reflections_seen;
    ExpectSim3Near(UmeyamaAlignment(src, dst, true), truth, 1e-9);
    const Sim3d rigid_truth(1.0, truth.rotation, truth.translation);
    ExpectSim3Near(UmeyamaAlignment(src, Apply(rigid_truth, src), false), rigid_truth, 1e-9);
  }
  EXPECT_GT(reflections_seen, 0) << "the planar configuration never hit the reflection case";
}

TEST(UmeyamaTest, ResultIsAlwaysAProperRotationForNoisyData) {
  Random rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Matrix3Xd src(3, 4);
    Eigen::Matrix3Xd dst(3, 4);
    for (int i = 0; i < 4; ++i) {
      // Draws in the order GCC evaluated them as arguments (see RandomPoints).
      const double sz = rng.Gaussian(), sy = rng.Gaussian(), sx = rng.Gaussian();
      src.col(i) = Eigen::Vector3d(sx, sy, sz);
      const double dz = rng.Gaussian(), dy = rng.Gaussian(), dx = rng.Gaussian();
      dst.col(i) = Eigen::Vector3d(dx, dy, dz);
    }
    const Sim3d fit = UmeyamaAlignment(src, dst, true);
    EXPECT_NEAR(fit.rotation.toRotationMatrix().determinant(), 1.0, 1e-9);
    EXPECT_GT(fit.scale, 0.0);
  }
}

TEST(UmeyamaTest, RejectsTooFewOrDegeneratePoints) {
  EXPECT_THROW(UmeyamaAlignment(Eigen::Matrix3Xd::Zero(3, 2), Eigen::Matrix3Xd::Zero(3, 2), false),
               InvalidArgument);
  EXPECT_THROW(UmeyamaAlignment(Eigen::Matrix3Xd::Zero(3, 4), Eigen::Matrix3Xd::Zero(3, 5), false),
               InvalidArgument);
  const Eigen::Matrix3Xd same = Eigen::Vector3d(1, 2, 3).replicate(1, 5);
  EXPECT_THROW(UmeyamaAlignment(same, RandomPoints(5, 4), true), InvalidArgument);
  // Without scale, coincident points still give the translation between the centroids.
  const Sim3d fit = UmeyamaAlignment(same, same.colwise() + Eigen::Vector3d(1, 0, 0), false);
  EXPECT_LT((fit * Eigen::Vector3d(1, 2, 3) - Eigen::Vector3d(2, 2, 3)).norm(), 1e-12);
}

TEST(AlignmentTest, NamesRoundTrip) {
  for (AlignmentType t : {AlignmentType::kNone, AlignmentType::kSE3, AlignmentType::kSim3}) {
    EXPECT_EQ(ParseAlignmentType(AlignmentTypeName(t)), t);
  }
  EXPECT_EQ(ParseAlignmentType("SIM3"), AlignmentType::kSim3);
  EXPECT_FALSE(ParseAlignmentType("se(3)").has_value());
}

TEST(AlignmentTest, ApplyBodyFromCamComposesOnTheRight) {
  const Rigid3d world_from_body(
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(1, 0, 0));
  const Rigid3d body_from_cam(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0));
  const Trajectory cam = ApplyBodyFromCam({{5.0, world_from_body}}, body_from_cam);
  ASSERT_EQ(cam.size(), 1u);
  EXPECT_EQ(cam[0].timestamp, 5.0);
  // The camera sits 0.1 m along the body's x axis, which the body's yaw turns to world y.
  EXPECT_LT((cam[0].world_from_cam.translation - Eigen::Vector3d(1, 0.1, 0)).norm(), 1e-12);
}

}  // namespace
}  // namespace dfslam::eval
