// Sim3 refinement between two keyframes from matched points with exact answers.
#include "dfslam/optim/sim3_optimization.h"

#include <gtest/gtest.h>

#include "dfslam/optim/types.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

Camera TestCamera() {
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 500.0;
  camera.cx = 320.0;
  camera.cy = 240.0;
  return camera;
}

// Matches for points seen by both cameras, with x2 = cam2_from_cam1 * x1.
std::vector<Sim3Match> MakeMatches(const Camera& camera, const Sim3d& cam2_from_cam1, int count,
                                   double outlier_fraction, Random* random,
                                   std::vector<bool>* is_outlier) {
  std::vector<Sim3Match> matches;
  while (static_cast<int>(matches.size()) < count) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another scene).
    const double z = random->Uniform(3, 8), y = random->Uniform(-1.5, 1.5),
                 x = random->Uniform(-2, 2);
    const Eigen::Vector3d x1(x, y, z);
    const Eigen::Vector3d x2 = cam2_from_cam1 * x1;
    if (x2.z() <= 0.1) continue;
    Sim3Match m;
    m.point1_in_cam1 = x1;
    m.point2_in_cam2 = x2;
    m.pixel1 = camera.Project(x1);
    m.pixel2 = camera.Project(x2);
    if (!camera.InImage(m.pixel1) || !camera.InImage(m.pixel2)) continue;
    m.octave1 = random->UniformInt(0, 3);
    m.octave2 = random->UniformInt(0, 3);
    const bool outlier = random->Uniform() < outlier_fraction;
    if (outlier) m.pixel1 += Eigen::Vector2d(30.0, -25.0);
    matches.push_back(m);
    is_outlier->push_back(outlier);
  }
  return matches;
}

Sim3d TrueCam2FromCam1(double scale) {
  return Sim3d(
      scale, Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
      Eigen::Vector3d(0.8, -0.1, 0.4));
}

Sim3d Perturb(const Sim3d& s, bool keep_scale) {
  const Sim3d delta(
      keep_scale ? 1.0 : 1.1,
      Eigen::Quaterniond(Eigen::AngleAxisd(0.03, Eigen::Vector3d(1, 0, 1).normalized())),
      Eigen::Vector3d(0.05, 0.03, -0.04));
  return delta * s;
}

void ExpectSim3Near(const Sim3d& a, const Sim3d& b, double tolerance) {
  EXPECT_NEAR(a.scale, b.scale, tolerance);
  EXPECT_LT(a.rotation.angularDistance(b.rotation), tolerance);
  EXPECT_LT((a.translation - b.translation).norm(), tolerance);
}

TEST(Sim3OptimizationTest, RecoversKnownScaleRotationAndTranslation) {
  const Camera camera = TestCamera();
  Random random(41);
  std::vector<bool> truth;
  const Sim3d cam2_from_cam1 = TrueCam2FromCam1(0.6);
  const std::vector<Sim3Match> matches =
      MakeMatches(camera, cam2_from_cam1, 100, 0.0, &random, &truth);
  const Sim3d expected = cam2_from_cam1.Inverse();
  Sim3d estimate = Perturb(expected, false);
  std::vector<bool> outliers;
  const Sim3OptimizationResult result =
      OptimizeSim3(camera, MakeLevelSigma2(1.2, 8), matches, &estimate, &outliers);
  EXPECT_TRUE(result.success);
  EXPECT_EQ(result.num_inliers, 100);
  ExpectSim3Near(estimate, expected, 1e-6);
}

TEST(Sim3OptimizationTest, FlagsOutlierMatches) {
  const Camera camera = TestCamera();
  Random random(42);
  std::vector<bool> truth;
  const Sim3d cam2_from_cam1 = TrueCam2FromCam1(1.8);
  const std::vector<Sim3Match> matches =
      MakeMatches(camera, cam2_from_cam1, 150, 0.2, &random, &truth);
  int injected = 0;
  for (bool b : truth) injected += b;
  ASSERT_GT(injected, 15);
  Sim3d estimate = Perturb(cam2_from_cam1.Inverse(), false);
  std::vector<bool> outliers;
  const Sim3OptimizationResult result =
      OptimizeSim3(camera, MakeLevelSigma2(1.2, 8), matches, &estimate, &outliers);
  EXPECT_TRUE(result.success);
  EXPECT_EQ(outliers, truth);
  EXPECT_EQ(result.num_inliers, 150 - injected);
  ExpectSim3Near(estimate, cam2_from_cam1.Inverse(), 1e-6);
}

TEST(Sim3OptimizationTest, FixedScaleForStereoKeepsScaleOne) {
  const Camera camera = TestCamera();
  Random random(43);
  std::vector<bool> truth;
  const Sim3d cam2_from_cam1 = TrueCam2FromCam1(1.0);
  const std::vector<Sim3Match> matches =
      MakeMatches(camera, cam2_from_cam1, 80, 0.0, &random, &truth);
  Sim3d estimate = Perturb(cam2_from_cam1.Inverse(), true);
  Sim3OptimizationOptions options;
  options.fix_scale = true;
  const Sim3OptimizationResult result =
      OptimizeSim3(camera, MakeLevelSigma2(1.2, 8), matches, &estimate, nullptr, options);
  EXPECT_TRUE(result.success);
  EXPECT_EQ(estimate.scale, 1.0);
  ExpectSim3Near(estimate, cam2_from_cam1.Inverse(), 1e-6);
}

TEST(Sim3OptimizationTest, TooFewInliersFailsAndKeepsTheEstimate) {
  const Camera camera = TestCamera();
  Random random(44);
  std::vector<bool> truth;
  const std::vector<Sim3Match> matches =
      MakeMatches(camera, TrueCam2FromCam1(1.2), 8, 0.0, &random, &truth);
  const Sim3d initial = Perturb(TrueCam2FromCam1(1.2).Inverse(), false);
  Sim3d estimate = initial;
  const Sim3OptimizationResult result =
      OptimizeSim3(camera, MakeLevelSigma2(1.2, 8), matches, &estimate, nullptr);
  EXPECT_FALSE(result.success);
  EXPECT_EQ(result.num_inliers, 0);
  EXPECT_EQ(estimate.scale, initial.scale);
  EXPECT_EQ(estimate.translation, initial.translation);
}

}  // namespace
}  // namespace dfslam
