// Closed-form Sim3 and its RANSAC on synthetic correspondences with exact answers.
#include "dfslam/loop/sim3_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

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

// A ground-truth cam1_from_cam2 and points in front of both cameras.
struct Sim3Scene {
  Sim3d cam1_from_cam2;
  std::vector<Sim3Correspondence> matches;
};

Sim3Scene MakeScene(int n, double scale, double outlier_fraction, double pixel_noise,
                    uint64_t seed) {
  const Camera camera = TestCamera();
  Random random(seed);
  Sim3Scene scene;
  scene.cam1_from_cam2 =
      Sim3d(scale,
            Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.1).normalized())),
            Eigen::Vector3d(0.4, -0.1, 0.2));
  const Sim3d cam2_from_cam1 = scene.cam1_from_cam2.Inverse();
  for (int i = 0; i < n; ++i) {
    Sim3Correspondence m;
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another scene).
    const double z1 = random.Uniform(3.0, 6.0), y1 = random.Uniform(-1.0, 1.0),
                 x1 = random.Uniform(-1.5, 1.5);
    const Eigen::Vector3d p1(x1, y1, z1);
    Eigen::Vector3d p2 = cam2_from_cam1 * p1;
    const bool outlier = random.Uniform() < outlier_fraction;
    if (outlier) {  // a wrong association: some other point in front of camera 2
      const double z2 = random.Uniform(2.0, 6.0), y2 = random.Uniform(-1.0, 1.0),
                   x2 = random.Uniform(-1.5, 1.5);
      p2 = Eigen::Vector3d(x2, y2, z2) / scale;
    }
    m.point1_in_cam1 = p1;
    m.point2_in_cam2 = p2;
    const double n1y = random.Gaussian(0, pixel_noise), n1x = random.Gaussian(0, pixel_noise);
    m.pixel1 = camera.Project(p1) + Eigen::Vector2d(n1x, n1y);
    const double n2y = random.Gaussian(0, pixel_noise), n2x = random.Gaussian(0, pixel_noise);
    m.pixel2 = camera.Project(p2) + Eigen::Vector2d(n2x, n2y);
    if (outlier) m.pixel1 = camera.Project(p1);  // keypoint 1 belongs to point 1
    scene.matches.push_back(m);
  }
  return scene;
}

double TranslationError(const Sim3d& a, const Sim3d& b) {
  return (a.translation - b.translation).norm();
}

TEST(AlignPoints, RecoversExactSimilarityNoiseFree) {
  const Sim3Scene scene = MakeScene(10, 1.7, 0.0, 0.0, 1);
  std::vector<Eigen::Vector3d> p1, p2;
  for (const auto& m : scene.matches) p1.push_back(m.point1_in_cam1), p2.push_back(m.point2_in_cam2);
  const std::optional<Sim3d> s = AlignPoints(p1, p2, /*fix_scale=*/false);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->scale, 1.7, 1e-10);
  EXPECT_LT(RotationAngle(s->rotation * scene.cam1_from_cam2.rotation.conjugate()), 1e-10);
  EXPECT_LT(TranslationError(*s, scene.cam1_from_cam2), 1e-9);
  // Three points suffice.
  p1.resize(3);
  p2.resize(3);
  const std::optional<Sim3d> s3 = AlignPoints(p1, p2, false);
  ASSERT_TRUE(s3.has_value());
  EXPECT_NEAR(s3->scale, 1.7, 1e-9);
  EXPECT_LT(TranslationError(*s3, scene.cam1_from_cam2), 1e-8);
}

TEST(AlignPoints, FixedScaleRecoversRigidTransform) {
  const Sim3Scene scene = MakeScene(8, 1.0, 0.0, 0.0, 2);
  std::vector<Eigen::Vector3d> p1, p2;
  for (const auto& m : scene.matches) p1.push_back(m.point1_in_cam1), p2.push_back(m.point2_in_cam2);
  const std::optional<Sim3d> s = AlignPoints(p1, p2, /*fix_scale=*/true);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->scale, 1.0);
  EXPECT_LT(RotationAngle(s->rotation * scene.cam1_from_cam2.rotation.conjugate()), 1e-10);
  EXPECT_LT(TranslationError(*s, scene.cam1_from_cam2), 1e-9);
}

TEST(AlignPoints, RejectsDegenerateInput) {
  const std::vector<Eigen::Vector3d> line = {{0, 0, 1}, {0, 0, 2}, {0, 0, 3}};
  EXPECT_FALSE(AlignPoints(line, line, false).has_value());
  const std::vector<Eigen::Vector3d> two = {{0, 0, 1}, {1, 0, 2}};
  EXPECT_FALSE(AlignPoints(two, two, false).has_value());
  const std::vector<Eigen::Vector3d> same = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  EXPECT_FALSE(AlignPoints(same, same, true).has_value());
}

TEST(EstimateSim3Ransac, RobustToFortyPercentOutliers) {
  const Sim3Scene scene = MakeScene(100, 0.8, 0.4, 0.5, 3);
  Sim3RansacOptions options;
  options.seed = 7;
  const Sim3RansacResult r = EstimateSim3Ransac(TestCamera(), scene.matches, options);
  ASSERT_TRUE(r.success);
  EXPECT_NEAR(r.cam1_from_cam2.scale, 0.8, 0.01);
  EXPECT_LT(RotationAngle(r.cam1_from_cam2.rotation * scene.cam1_from_cam2.rotation.conjugate()),
            0.01);
  EXPECT_LT(TranslationError(r.cam1_from_cam2, scene.cam1_from_cam2), 0.03);
  // The true inliers (about 60) are found, outliers are not accepted (random outliers may
  // agree by chance with probability << 10%).
  EXPECT_GE(r.num_inliers, 50);
  EXPECT_LE(r.num_inliers, 70);
  EXPECT_LE(r.num_iterations, options.max_iterations);
  ASSERT_EQ(r.inliers.size(), scene.matches.size());
}

TEST(EstimateSim3Ransac, FixedScaleStaysRigid) {
  const Sim3Scene scene = MakeScene(60, 1.0, 0.3, 0.3, 4);
  Sim3RansacOptions options;
  options.fix_scale = true;
  const Sim3RansacResult r = EstimateSim3Ransac(TestCamera(), scene.matches, options);
  ASSERT_TRUE(r.success);
  EXPECT_EQ(r.cam1_from_cam2.scale, 1.0);
  EXPECT_LT(TranslationError(r.cam1_from_cam2, scene.cam1_from_cam2), 0.03);
}

TEST(EstimateSim3Ransac, DeterministicForASeedAndFailsWithoutSupport) {
  const Sim3Scene scene = MakeScene(80, 1.2, 0.4, 0.5, 5);
  Sim3RansacOptions options;
  options.seed = 11;
  const Sim3RansacResult a = EstimateSim3Ransac(TestCamera(), scene.matches, options);
  const Sim3RansacResult b = EstimateSim3Ransac(TestCamera(), scene.matches, options);
  ASSERT_TRUE(a.success);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
  EXPECT_EQ(a.num_iterations, b.num_iterations);
  EXPECT_EQ(a.cam1_from_cam2.translation, b.cam1_from_cam2.translation);

  // Only outliers: no model gathers min_inliers.
  const Sim3Scene junk = MakeScene(80, 1.2, 1.0, 0.5, 6);
  EXPECT_FALSE(EstimateSim3Ransac(TestCamera(), junk.matches, options).success);
  // Fewer matches than min_inliers: failure without iterating.
  std::vector<Sim3Correspondence> few(scene.matches.begin(), scene.matches.begin() + 10);
  const Sim3RansacResult f = EstimateSim3Ransac(TestCamera(), few, options);
  EXPECT_FALSE(f.success);
  EXPECT_EQ(f.num_iterations, 0);
}

}  // namespace
}  // namespace dfslam
