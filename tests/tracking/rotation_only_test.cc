// EstimateRotationOnly / FitRotation (src/tracking/rotation_only.h): the rotation between two
// frames from keypoint matches, accepted for a camera that turns in place and refused when the
// camera translates much or the frames show different things.
#include "tracking/rotation_only.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tracking/tracking_test_support.h"

namespace dfslam::tracking {
namespace {

using tracking_testing::CameraPose;
using tracking_testing::SyntheticWorld;
using tracking_testing::Thresholds;
using tracking_testing::ViewOptions;
using tracking_testing::WorldOptions;

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.conjugate() * b).angle() * 180.0 / M_PI;
}

// cam2_from_cam1 of two poses.
Eigen::Quaterniond Relative(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world) {
  return (cam2_from_world * cam1_from_world.Inverse()).rotation;
}

TEST(FitRotation, RecoversAnExactRotationFromBearings) {
  const Eigen::Quaterniond truth(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  Random random(3);
  std::vector<Eigen::Vector3d> b1, b2;
  for (int i = 0; i < 20; ++i) {
    const double z = random.Uniform(1, 2), y = random.Uniform(-1, 1), x = random.Uniform(-1, 1);
    b1.push_back(Eigen::Vector3d(x, y, z).normalized());
    b2.push_back(truth * b1.back());
  }
  EXPECT_LT(AngleDeg(FitRotation(b1, b2), truth), 1e-9);
  // Two pairs suffice.
  EXPECT_LT(AngleDeg(FitRotation({b1[0], b1[1]}, {b2[0], b2[1]}), truth), 1e-9);
}

class RotationOnlyTest : public ::testing::TestWithParam<DescriptorType> {
 protected:
  RotationOnlyTest() : world_(MakeWorld(GetParam())) {}
  static WorldOptions MakeWorld(DescriptorType type) {
    WorldOptions options;
    options.type = type;
    return options;
  }
  RotationOnlyResult Estimate(const Rigid3d& pose1, const Rigid3d& pose2,
                              const Eigen::Quaterniond& predicted, uint64_t seed2 = 2) const {
    const ViewOptions view;
    const Frame f1 = world_.MonocularFrame(1, pose1, view, 1);
    const Frame f2 = world_.MonocularFrame(2, pose2, view, seed2);
    Random random(5);
    return EstimateRotationOnly(f1.features(), f2.features(), predicted, Thresholds(GetParam()),
                                RotationOnlyOptions(), &random);
  }
  SyntheticWorld world_;
};

TEST_P(RotationOnlyTest, AcceptsATurnInPlaceAndMeasuresIt) {
  const Eigen::Vector3d center(0.2, 0.0, -1.0);
  const Rigid3d pose1 = CameraPose(center, 10.0, 2.0);
  const Rigid3d pose2 = CameraPose(center, 13.0, 0.5);  // 3 deg yaw, 1.5 deg pitch: ~30 px
  const Eigen::Quaterniond truth = Relative(pose1, pose2);
  const RotationOnlyResult r = Estimate(pose1, pose2, Eigen::Quaterniond::Identity());
  ASSERT_TRUE(r.ok) << r.matches << " matches, " << r.inliers << " inliers";
  // Pixel noise 0.4 px (times the level scale) over hundreds of matches: well under 0.05 deg.
  EXPECT_LT(AngleDeg(r.cam2_from_cam1, truth), 0.05);
  EXPECT_GE(r.inliers, 300);
  EXPECT_GE(r.inliers, 0.8 * r.matches);
  EXPECT_LT(r.rms_px, 1.5);
  std::printf("[%s] turn in place: %d matches, %d inliers, rms %.2f px, error %.4f deg\n",
              DescriptorTypeName(GetParam()), r.matches, r.inliers, r.rms_px,
              AngleDeg(r.cam2_from_cam1, truth));
}

TEST_P(RotationOnlyTest, UsesThePredictionForAFastTurn) {
  // 8 degrees between the frames: about 70 px, beyond the 40 px window without the prediction.
  const Eigen::Vector3d center(0.0, 0.0, -1.0);
  const Rigid3d pose1 = CameraPose(center, 5.0);
  const Rigid3d pose2 = CameraPose(center, 13.0);
  const Eigen::Quaterniond truth = Relative(pose1, pose2);
  EXPECT_FALSE(Estimate(pose1, pose2, Eigen::Quaterniond::Identity()).ok);
  const Eigen::Quaterniond predicted = Relative(CameraPose(center, 5.0), CameraPose(center, 12.0));
  const RotationOnlyResult r = Estimate(pose1, pose2, predicted);
  ASSERT_TRUE(r.ok) << r.matches << " matches, " << r.inliers << " inliers";
  EXPECT_LT(AngleDeg(r.cam2_from_cam1, truth), 0.05);
}

TEST_P(RotationOnlyTest, RefusesATranslationNoRotationExplains) {
  // 40 cm sideways in front of points 1.5-5.5 m away (the camera at z = -1): parallax of tens of
  // pixels that varies with depth.
  const Rigid3d pose1 = CameraPose(Eigen::Vector3d(0.0, 0.0, -1.0), 0.0);
  const Rigid3d pose2 = CameraPose(Eigen::Vector3d(0.4, 0.0, -1.0), 0.0);
  const RotationOnlyResult r = Estimate(pose1, pose2, Eigen::Quaterniond::Identity());
  EXPECT_FALSE(r.ok) << r.matches << " matches, " << r.inliers << " inliers";
  EXPECT_LT(r.inliers, 0.6 * r.matches);
}

TEST_P(RotationOnlyTest, RefusesUnrelatedViews) {
  // The second camera looks the other way: only clutter and chance matches.
  const Eigen::Vector3d center(0.0, 0.0, -1.0);
  const RotationOnlyResult r =
      Estimate(CameraPose(center, 0.0), CameraPose(center, 180.0), Eigen::Quaterniond::Identity());
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.inliers, RotationOnlyOptions().min_inliers);
}

TEST_P(RotationOnlyTest, IsReproducible) {
  const Eigen::Vector3d center(0.1, 0.0, -1.0);
  const Rigid3d pose1 = CameraPose(center, 0.0), pose2 = CameraPose(center, 2.0, 1.0);
  const RotationOnlyResult a = Estimate(pose1, pose2, Eigen::Quaterniond::Identity());
  const RotationOnlyResult b = Estimate(pose1, pose2, Eigen::Quaterniond::Identity());
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.cam2_from_cam1.coeffs(), b.cam2_from_cam1.coeffs());
}

INSTANTIATE_TEST_SUITE_P(Descriptors, RotationOnlyTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const ::testing::TestParamInfo<DescriptorType>& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking
