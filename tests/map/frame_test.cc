#include "dfslam/map/frame.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "dfslam/util/error.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::RandomFeatures;
using map_testing::TestCamera;
using map_testing::TestScales;

TEST(Frame, MonocularHasNoDepthAndKeepsPixelsWithoutDistortion) {
  const Features features = RandomFeatures(300, 1);
  const Frame frame = Frame::Monocular(7, 1.5, features, TestCamera(), TestScales());
  EXPECT_EQ(frame.index(), 7u);
  EXPECT_EQ(frame.timestamp(), 1.5);
  EXPECT_EQ(frame.sensor(), SensorType::kMonocular);
  ASSERT_EQ(frame.size(), 300);
  const FrameFeatures& f = frame.features();
  for (int i = 0; i < f.size(); ++i) {
    EXPECT_EQ(f.right_x(i), -1.0);
    EXPECT_EQ(f.depth(i), -1.0);
    EXPECT_EQ(f.undistorted(i).pt, features.keypoints[i].pt);
    EXPECT_EQ(frame.map_point(i), nullptr);
    EXPECT_FALSE(frame.IsOutlier(i));
  }
  EXPECT_EQ(f.bounds().min_x, 0.0);
  EXPECT_EQ(f.bounds().max_x, 640.0);
  EXPECT_EQ(f.bounds().max_y, 480.0);
  EXPECT_NEAR(f.scale_factor(), 1.2, 1e-12);
  EXPECT_NEAR(f.LevelSigma2(2), std::pow(1.2, 4), 1e-12);
  EXPECT_NEAR(f.InvLevelSigma2(2) * f.LevelSigma2(2), 1.0, 1e-12);
  EXPECT_FALSE(frame.HasPose());
  EXPECT_FALSE(frame.UnprojectStereo(0).has_value());  // no depth
}

TEST(Frame, UndistortsKeypointsWithTheCamera) {
  const Camera camera = TestCamera(/*distorted=*/true);
  const Features features = RandomFeatures(200, 2);
  const Frame frame = Frame::Monocular(0, 0.0, features, camera, TestScales());
  for (int i = 0; i < frame.size(); ++i) {
    const Eigen::Vector2d u =
        camera.UndistortPixel({features.keypoints[i].pt.x, features.keypoints[i].pt.y});
    EXPECT_NEAR(frame.features().undistorted(i).pt.x, u.x(), 1e-3);
    EXPECT_NEAR(frame.features().undistorted(i).pt.y, u.y(), 1e-3);
    EXPECT_EQ(frame.features().undistorted(i).octave, features.keypoints[i].octave);
  }
  const ImageBounds& b = frame.features().bounds();
  const Eigen::Vector2d tl = camera.UndistortPixel({0.0, 0.0});
  EXPECT_NEAR(b.min_x, std::min(tl.x(), camera.UndistortPixel({0.0, 480.0}).x()), 1e-9);
  EXPECT_NE(b.min_x, 0.0);
}

TEST(Frame, RgbdReadsDepthAndComputesVirtualRightCoordinate) {
  const Camera camera = TestCamera();
  cv::Mat depth(480, 640, CV_16UC1);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u)
      depth.at<uint16_t>(v, u) = static_cast<uint16_t>(4000 + 20 * u + v);
  }
  depth.at<uint16_t>(100, 200) = 0;  // a hole
  Features features = RandomFeatures(4, 3);
  features.keypoints[0].pt = {10.0f, 20.0f};
  features.keypoints[1].pt = {200.0f, 100.0f};  // the hole
  features.keypoints[2].pt = {639.0f, 479.0f};
  features.keypoints[3].pt = {300.2f, 50.4f};  // rounds to (300, 50)
  const Frame frame = Frame::Rgbd(1, 0.0, features, camera, TestScales(), depth);
  const FrameFeatures& f = frame.features();
  EXPECT_EQ(frame.sensor(), SensorType::kRgbd);
  EXPECT_DOUBLE_EQ(f.depth(0), (4000 + 200 + 20) / 5000.0);
  EXPECT_EQ(f.depth(1), -1.0);
  EXPECT_EQ(f.right_x(1), -1.0);
  EXPECT_DOUBLE_EQ(f.depth(2), (4000 + 20 * 639 + 479) / 5000.0);
  EXPECT_DOUBLE_EQ(f.depth(3), (4000 + 20 * 300 + 50) / 5000.0);
  for (int i : {0, 2, 3}) {
    EXPECT_DOUBLE_EQ(f.right_x(i), f.undistorted(i).pt.x - camera.bf / f.depth(i)) << i;
  }

  cv::Mat metric(480, 640, CV_32FC1, cv::Scalar(2.5f * 5000.0f));
  const Frame float_frame = Frame::Rgbd(2, 0.0, features, camera, TestScales(), metric);
  EXPECT_DOUBLE_EQ(float_frame.features().depth(1), 2.5);
  EXPECT_DOUBLE_EQ(float_frame.features().right_x(1), 200.0 - 40.0 / 2.5);

  EXPECT_THROW(Frame::Rgbd(3, 0.0, features, camera, TestScales(), cv::Mat(10, 10, CV_16UC1)),
               InvalidArgument);
  EXPECT_THROW(Frame::Rgbd(3, 0.0, features, camera, TestScales(), cv::Mat(480, 640, CV_8UC1)),
               InvalidArgument);
}

TEST(Frame, StereoTakesCallerMeasurementsAndUnprojects) {
  const Camera camera = TestCamera();
  Features features = RandomFeatures(3, 4);
  features.keypoints[0].pt = {400.0f, 300.0f};
  const std::vector<double> depth = {2.0, -1.0, 0.0};
  const std::vector<double> right = {400.0 - 20.0, -1.0, 12.0};
  Frame frame = Frame::Stereo(5, 0.0, features, camera, TestScales(), right, depth);
  EXPECT_EQ(frame.features().depth(0), 2.0);
  EXPECT_EQ(frame.features().right_x(0), 380.0);
  EXPECT_EQ(frame.features().depth(2), -1.0);
  EXPECT_EQ(frame.features().right_x(2), -1.0);

  const Rigid3d cam_from_world(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(0.5, -0.2, 1.0));
  frame.SetPose(cam_from_world);
  const auto point = frame.UnprojectStereo(0);
  ASSERT_TRUE(point.has_value());
  const Eigen::Vector3d in_cam = cam_from_world * *point;
  EXPECT_NEAR(in_cam.z(), 2.0, 1e-12);
  const Eigen::Vector2d uv = camera.Project(in_cam);
  EXPECT_NEAR(uv.x(), 400.0, 1e-9);
  EXPECT_NEAR(uv.y(), 300.0, 1e-9);
  EXPECT_FALSE(frame.UnprojectStereo(1).has_value());
  EXPECT_NEAR((frame.CameraCenter() - cam_from_world.Inverse().translation).norm(), 0.0, 1e-12);
  EXPECT_THROW(Frame::Stereo(5, 0.0, features, camera, TestScales(), {1.0}, {1.0}),
               InvalidArgument);
}

TEST(Frame, RejectsInconsistentInput) {
  Features features = RandomFeatures(5, 5);
  features.keypoints[2].octave = 8;
  EXPECT_THROW(Frame::Monocular(0, 0.0, features, TestCamera(), TestScales()), InvalidArgument);
  features = RandomFeatures(5, 5);
  features.descriptors.data = features.descriptors.data.rowRange(0, 4).clone();
  EXPECT_THROW(Frame::Monocular(0, 0.0, features, TestCamera(), TestScales()), InvalidArgument);
  FrameOptions bad;
  bad.grid_cols = 0;
  EXPECT_THROW(Frame::Monocular(0, 0.0, RandomFeatures(5, 5), TestCamera(), TestScales(), bad),
               InvalidArgument);
}

// Brute force over the keypoints inside the undistorted bounds (the grid holds only those).
std::vector<int> BruteForceArea(const FrameFeatures& f, double x, double y, double r, int min_level,
                                int max_level) {
  std::vector<int> out;
  for (int i = 0; i < f.size(); ++i) {
    const cv::KeyPoint& kp = f.undistorted(i);
    if (!f.bounds().Contains(kp.pt.x, kp.pt.y)) continue;
    if (min_level >= 0 && kp.octave < min_level) continue;
    if (max_level >= 0 && kp.octave > max_level) continue;
    if (std::abs(kp.pt.x - x) < r && std::abs(kp.pt.y - y) < r) out.push_back(i);
  }
  return out;
}

TEST(Frame, GridAreaSearchEqualsBruteForce) {
  for (bool distorted : {false, true}) {
    const Frame frame =
        Frame::Monocular(0, 0.0, RandomFeatures(3000, 6), TestCamera(distorted), TestScales());
    const FrameFeatures& f = frame.features();
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(-50.0, 690.0), uy(-50.0, 530.0), ur(0.5, 120.0);
    std::uniform_int_distribution<int> level(-1, 7);
    size_t total = 0;
    for (int q = 0; q < 400; ++q) {
      const double x = ux(rng), y = uy(rng), r = ur(rng);
      int lo = level(rng), hi = level(rng);
      if (hi >= 0 && lo > hi) std::swap(lo, hi);
      const std::vector<int> grid = f.FeaturesInArea(x, y, r, lo, hi);
      ASSERT_EQ(grid, BruteForceArea(f, x, y, r, lo, hi))
          << "query " << q << " distorted " << distorted;
      total += grid.size();
    }
    EXPECT_GT(total, 5000u);  // the queries found plenty of keypoints
  }
  // Without distortion every keypoint is in the grid.
  const Frame frame = Frame::Monocular(0, 0.0, RandomFeatures(500, 7), TestCamera(), TestScales());
  EXPECT_EQ(frame.features().FeaturesInArea(320, 240, 1000).size(), 500u);
}

// Fuzz finding (a map file asking for a 100000 x 100000 grid): the grid is bounded.
TEST(FrameOptions, GridSizeIsBounded) {
  FrameOptions options;
  EXPECT_TRUE(options.Check(nullptr));
  options.grid_cols = 1024;
  EXPECT_TRUE(options.Check(nullptr));
  options.grid_rows = 1025;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("1..1024"), std::string::npos) << why;
}

// Fuzz finding (a NaN keypoint of a map file): grid cells of NaN or huge positions were a NaN /
// out-of-range double cast to int (undefined behaviour). Such keypoints are left out of the
// grid, and area queries there find nothing.
TEST(Frame, NonFinitePositionsStayOutOfTheGrid) {
  Features features = RandomFeatures(50, 11);
  features.keypoints[3].pt.x = std::numeric_limits<float>::quiet_NaN();
  features.keypoints[4].pt.y = std::numeric_limits<float>::infinity();
  features.keypoints[5].pt.x = 3e38f;
  const Frame frame = Frame::Monocular(0, 0.0, features, TestCamera(), TestScales());
  const FrameFeatures& f = frame.features();
  EXPECT_EQ(f.FeaturesInArea(320, 240, 1000).size(), 47u);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(f.FeaturesInArea(nan, 240, 10).empty());
  EXPECT_TRUE(f.FeaturesInArea(320, nan, 10).empty());
  EXPECT_TRUE(f.FeaturesInArea(1e300, -1e300, 10).empty());
  EXPECT_TRUE(f.FeaturesInArea(320, 240, nan).empty());
}

}  // namespace
}  // namespace dfslam
