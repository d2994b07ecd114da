#include "dfslam/geometry/rigid3.h"

#include <cmath>

#include <gtest/gtest.h>

namespace dfslam {
namespace {

Rigid3d SomePose() {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                 Eigen::Vector3d(0.5, -1.0, 2.0));
}

TEST(Rigid3Test, InverseComposesToIdentity) {
  const Rigid3d b_from_a = SomePose();
  const Rigid3d identity = b_from_a * b_from_a.Inverse();
  EXPECT_LT(identity.translation.norm(), 1e-12);
  EXPECT_LT(RotationAngle(identity.rotation), 1e-7);
}

TEST(Rigid3Test, MatrixRoundTrip) {
  const Rigid3d pose = SomePose();
  const Rigid3d back = Rigid3d::FromMatrix(pose.ToMatrix());
  EXPECT_LT((back.ToMatrix() - pose.ToMatrix()).norm(), 1e-12);
  const Eigen::Vector3d x(1, 2, 3);
  EXPECT_LT(((pose.ToMatrix() * x.homogeneous()).head<3>() - pose * x).norm(), 1e-12);
}

TEST(Rigid3Test, FromMatrixOrthonormalisesNoisyRotation) {
  Eigen::Matrix4d m = SomePose().ToMatrix();
  m(0, 0) += 1e-4;
  const Rigid3d pose = Rigid3d::FromMatrix(m);
  const Eigen::Matrix3d r = pose.rotation.toRotationMatrix();
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Sim3Test, InverseAndAction) {
  const Sim3d s(2.5, SomePose().rotation, Eigen::Vector3d(1, 0, -1));
  const Eigen::Vector3d x(0.3, 0.4, 0.5);
  EXPECT_LT((s.Inverse() * (s * x) - x).norm(), 1e-12);
  EXPECT_LT(((s.ToMatrix() * x.homogeneous()).head<3>() - s * x).norm(), 1e-12);
  const Sim3d ss = s * s.Inverse();
  EXPECT_NEAR(ss.scale, 1.0, 1e-12);
  EXPECT_LT(ss.translation.norm(), 1e-12);
}

TEST(Rigid3Test, RotationAngle) {
  EXPECT_NEAR(RotationAngle(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()))), 0.3,
              1e-12);
}

}  // namespace
}  // namespace dfslam
