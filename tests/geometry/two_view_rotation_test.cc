// TwoViewOptions::rotation_check_support: a camera that mostly rotates must not initialise on
// the fundamental matrix (degenerate for a rotation: any epipole fits), while a camera that
// translates enough still does. Scenes shaped like the rendered tum_rotation room (depths
// 1.5-3 m, 14 deg of rotation with 8 mm of translation, where the monocular tracker initialised
// on F with a claimed parallax of 1.2 deg).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dfslam/geometry/two_view.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

struct Pair {
  std::vector<Eigen::Vector2d> pixels1, pixels2;
};

Eigen::Matrix3d Calibration() {
  Eigen::Matrix3d K;
  K << 525, 0, 319.5, 0, 525, 239.5, 0, 0, 1;
  return K;
}

// Random points at depths [1.5, 3] m seen by both cameras, Gaussian pixel noise.
// Draws are never arguments of one call: their order would be unspecified (GCC evaluates a
// call's arguments right to left, clang left to right), and the same seed gave each compiler
// another scene. One draw per declarator, in GCC's former order, keeps the tuned scenes.
Pair MakePair(const Rigid3d& cam2_from_cam1, double noise_px, int num_points, uint64_t seed) {
  const Eigen::Matrix3d K = Calibration();
  Random random(seed);
  Pair pair;
  while (static_cast<int>(pair.pixels1.size()) < num_points) {
    const double pixel_y = random.Uniform(10, 470), pixel_x = random.Uniform(10, 630);
    const Eigen::Vector2d pixel(pixel_x, pixel_y);
    const Eigen::Vector3d point1 = random.Uniform(1.5, 3.0) * (K.inverse() * pixel.homogeneous());
    const Eigen::Vector3d point2 = cam2_from_cam1 * point1;
    const Eigen::Vector2d pixel2 = (K * point2).hnormalized();
    if (point2.z() < 0.1 || pixel2.x() < 0 || pixel2.y() < 0 || pixel2.x() > 640 ||
        pixel2.y() > 480) {
      continue;
    }
    const double noise1_y = random.Gaussian(0, noise_px), noise1_x = random.Gaussian(0, noise_px);
    pair.pixels1.push_back(pixel + Eigen::Vector2d(noise1_x, noise1_y));
    const double noise2_y = random.Gaussian(0, noise_px), noise2_x = random.Gaussian(0, noise_px);
    pair.pixels2.push_back(pixel2 + Eigen::Vector2d(noise2_x, noise2_y));
  }
  return pair;
}

// The tracker's selection (ORB-SLAM3 R_H > 0.50, no inlier-fraction rule) plus the check.
TwoViewOptions TrackerLike(bool check, uint64_t seed) {
  TwoViewOptions options;
  options.h_selection_ratio = 0.50;
  options.h_inlier_fraction = 1.01;
  options.rotation_check_support = check ? 0.8 : 1.01;
  options.seed = seed;
  options.use_threads = false;
  return options;
}

Rigid3d Motion(double angle_deg, const Eigen::Vector3d& translation) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * M_PI / 180.0,
                                                      Eigen::Vector3d(0.1, 1.0, 0.05).normalized())),
                 translation);
}

TEST(TwoViewRotationTest, RotatingCameraNeverInitialises) {
  int accepted_without_check = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Pair pair = MakePair(Motion(14.0, {0.008, 0.0, 0.0}), 1.0, 150, seed);
    const TwoViewResult with_check =
        ReconstructTwoView(Calibration(), pair.pixels1, pair.pixels2, TrackerLike(true, seed));
    EXPECT_FALSE(with_check.success) << "seed " << seed << " parallax " << with_check.parallax_deg;
    EXPECT_NE(with_check.failure.find("parallax"), std::string::npos) << with_check.failure;
    const TwoViewResult without =
        ReconstructTwoView(Calibration(), pair.pixels1, pair.pixels2, TrackerLike(false, seed));
    accepted_without_check += without.success ? 1 : 0;
  }
  std::printf("rotation (14 deg, 8 mm): accepted without the check in %d of 20 scenes\n",
              accepted_without_check);
}

TEST(TwoViewRotationTest, TranslatingCameraStillInitialises) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const Pair pair = MakePair(Motion(5.0, {0.15, 0.02, 0.03}), 1.0, 300, seed);
    const TwoViewResult r =
        ReconstructTwoView(Calibration(), pair.pixels1, pair.pixels2, TrackerLike(true, seed));
    EXPECT_TRUE(r.success) << "seed " << seed << ": " << r.failure;
    EXPECT_FALSE(r.used_homography);
  }
}

TEST(TwoViewRotationTest, OptionIsChecked) {
  TwoViewOptions options;
  options.rotation_check_support = -0.5;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("rotation_check_support"), std::string::npos) << why;
}

}  // namespace
}  // namespace dfslam
