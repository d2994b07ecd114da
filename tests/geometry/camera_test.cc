#include "dfslam/geometry/camera.h"

#include <gtest/gtest.h>

namespace dfslam {
namespace {

Camera EurocCam0() {
  Camera cam;
  cam.width = 752;
  cam.height = 480;
  cam.fx = 458.654;
  cam.fy = 457.296;
  cam.cx = 367.215;
  cam.cy = 248.375;
  cam.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0};
  return cam;
}

TEST(CameraTest, ProjectUnprojectRoundTrip) {
  const Camera cam = EurocCam0();
  const Eigen::Vector3d point(0.3, -0.2, 2.5);
  const Eigen::Vector2d pixel = cam.Project(point);
  EXPECT_NEAR(pixel.x(), 458.654 * 0.3 / 2.5 + 367.215, 1e-12);
  EXPECT_NEAR(pixel.y(), 457.296 * -0.2 / 2.5 + 248.375, 1e-12);
  EXPECT_LT((cam.Unproject(pixel, 2.5) - point).norm(), 1e-12);
}

TEST(CameraTest, DistortUndistortRoundTripOverImage) {
  const Camera cam = EurocCam0();
  double worst = 0.0;
  for (int v = 0; v < cam.height; v += 16) {
    for (int u = 0; u < cam.width; u += 16) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector2d undistorted = cam.UndistortPixel(pixel);
      worst = std::max(worst, (cam.DistortPixel(undistorted) - pixel).norm());
    }
  }
  EXPECT_LT(worst, 1e-8);
}

TEST(CameraTest, DistortionMovesCornersInward) {
  // Barrel distortion (k1 < 0): an undistorted corner lies farther from the centre.
  const Camera cam = EurocCam0();
  const Eigen::Vector2d corner(0.0, 0.0);
  const Eigen::Vector2d undistorted = cam.UndistortPixel(corner);
  EXPECT_LT(undistorted.x(), -20.0);
  EXPECT_LT(undistorted.y(), -10.0);
  const Eigen::Vector2d centre(cam.cx, cam.cy);
  EXPECT_LT((cam.UndistortPixel(centre) - centre).norm(), 1e-9);
}

TEST(CameraTest, ProjectDistortedMatchesDistortPixel) {
  const Camera cam = EurocCam0();
  const Eigen::Vector3d point(-0.4, 0.25, 1.7);
  EXPECT_LT((cam.ProjectDistorted(point) - cam.DistortPixel(cam.Project(point))).norm(), 1e-10);
}

TEST(CameraTest, StereoRightCoordinateFromBf) {
  Camera cam = EurocCam0();
  cam.bf = 47.90639384423901;  // EuRoC: fx * 0.11 m
  EXPECT_NEAR(cam.Baseline(), cam.bf / cam.fx, 1e-15);
  EXPECT_NEAR(cam.RightX(400.0, 2.0), 400.0 - cam.bf / 2.0, 1e-12);
  EXPECT_TRUE(cam.IsStereo());
}

TEST(CameraTest, CheckRejectsBadIntrinsics) {
  Camera cam = EurocCam0();
  std::string why;
  EXPECT_TRUE(cam.Check(&why));
  cam.fx = -1.0;
  EXPECT_FALSE(cam.Check(&why));
  EXPECT_NE(why.find("fx"), std::string::npos);
  cam = EurocCam0();
  cam.width = 0;
  EXPECT_FALSE(cam.Check(&why));
}

}  // namespace
}  // namespace dfslam
