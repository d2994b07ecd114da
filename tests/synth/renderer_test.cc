#include "dfslam/synth/renderer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/synth/sequence.h"
#include "dfslam/util/error.h"
#include "tests/synth/synth_test_util.h"

namespace dfslam::synth {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

Rigid3d Pose(double yaw_deg, double pitch_deg, double roll_deg, const Vector3d& position) {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Vector3d::UnitY()) *
                               Eigen::AngleAxisd(pitch_deg * M_PI / 180, Vector3d::UnitX()) *
                               Eigen::AngleAxisd(roll_deg * M_PI / 180, Vector3d::UnitZ());
  return Rigid3d(q, position);
}

// Intensity-weighted centroid of the values above `background` in a window around the maximum.
Vector2d BrightCentroid(const cv::Mat& radiance, float background) {
  cv::Point max_loc;
  cv::minMaxLoc(radiance, nullptr, nullptr, nullptr, &max_loc);
  double sw = 0, sx = 0, sy = 0;
  for (int y = max_loc.y - 6; y <= max_loc.y + 6; ++y) {
    for (int x = max_loc.x - 6; x <= max_loc.x + 6; ++x) {
      const double w = std::max(0.0f, radiance.at<float>(y, x) - background);
      sw += w, sx += w * x, sy += w * y;
    }
  }
  return {sx / sw, sy / sw};
}

// A 2 cm bright square on a dark quad 3 m away: its image centroid must be the camera model's
// projection of the square's centre, for frontal and oblique views.
TEST(Renderer, MarkerAppearsAtTheProjectionOfItsPoint) {
  const int size = 400, centre = 150;
  const double texel = 0.005;
  const Scene scene =
      testing::SingleQuadScene(testing::MarkerTexture(size, 20, centre, 2, 230), texel, 3.0);
  const Vector3d marker_in_world(-1.0 + centre * texel, -1.0 + centre * texel, 3.0);
  RenderOptions options;
  const Renderer renderer(scene, options);
  const Camera camera = TumCamera();
  // Cameras at several positions looking near the marker (it lands off the image centre), rolled.
  std::vector<Rigid3d> poses;
  const Vector3d positions[] = {
      {-0.2, -0.2, 0.0}, {0.3, -0.5, 0.4}, {0.8, 0.3, 1.0}, {-1.5, -0.1, 1.2}};
  for (int k = 0; k < 4; ++k) {
    const Vector3d forward =
        (marker_in_world + Vector3d(0.15 * k - 0.2, 0.1, 0.0) - positions[k]).normalized();
    const Vector3d right = Vector3d::UnitY().cross(forward).normalized();  // world y is "down"
    Eigen::Matrix3d r;
    r << right, forward.cross(right), forward;
    poses.emplace_back(
        Eigen::Quaterniond(r * Eigen::AngleAxisd(0.3 * k, Vector3d::UnitZ()).toRotationMatrix()),
        positions[k]);
  }
  for (const Rigid3d& world_from_cam : poses) {
    const Vector2d expected = camera.Project(world_from_cam.Inverse() * marker_in_world);
    ASSERT_TRUE(camera.InImage(expected, 10.0));
    const RenderedView view = renderer.Render(camera, world_from_cam);
    const Vector2d found = BrightCentroid(view.radiance, 20.0f / 255.0f);
    EXPECT_NEAR(found.x(), expected.x(), 0.05)
        << "pose t=" << world_from_cam.translation.transpose();
    EXPECT_NEAR(found.y(), expected.y(), 0.05)
        << "pose t=" << world_from_cam.translation.transpose();
  }
}

// The surface point hit by a (sub-)pixel projects back onto that pixel, and its depth is its z.
TEST(Renderer, CastRayHitProjectsBackToThePixel) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  const Camera& camera = seq.spec().camera;
  for (int i : {0, 29}) {
    const Rigid3d world_from_cam = seq.WorldFromCam(i);
    for (double v = 0.3; v < camera.height; v += 47.7) {
      for (double u = 0.1; u < camera.width; u += 53.3) {
        const RayHit hit = seq.renderer().CastRay(camera, world_from_cam, Vector2d(u, v));
        ASSERT_TRUE(hit.valid);
        const Vector3d in_cam = world_from_cam.Inverse() * hit.point_in_world;
        EXPECT_NEAR(in_cam.z(), hit.depth, 1e-9);
        const Vector2d back = camera.Project(in_cam);
        EXPECT_NEAR(back.x(), u, 1e-6);
        EXPECT_NEAR(back.y(), v, 1e-6);
      }
    }
  }
}

// Reference depth by an independent ray / rectangle intersection in world coordinates; pixels
// whose ray passes within 0.1 mm of a rectangle's border are ambiguous and skipped.
double ReferenceDepth(const Scene& scene, const Camera& camera, const Rigid3d& world_from_cam,
                      int u, int v, bool* ambiguous) {
  const Vector3d ray_in_cam((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
  const Vector3d dir = world_from_cam.rotation * ray_in_cam;
  const Vector3d origin = world_from_cam.translation;
  double best = std::numeric_limits<double>::infinity();
  *ambiguous = false;
  for (const Quad& q : scene.quads) {
    const Vector3d n = q.Normal();
    const double denom = n.dot(dir);
    if (std::abs(denom) < 1e-12) continue;
    const double t = n.dot(q.origin - origin) / denom;  // = depth, since ray_in_cam.z() == 1
    if (t <= 0.02) continue;
    const Vector3d p = origin + t * dir - q.origin;
    const double a = p.dot(q.axis_s), b = p.dot(q.axis_t);
    const double margin = std::min({a, q.size_s - a, b, q.size_t - b});
    if (margin < -1e-4) continue;
    if (std::abs(margin) < 1e-4 && t < best + 1e-3) *ambiguous = true;
    if (t < best) best = t;
  }
  return best;
}

TEST(Renderer, DepthImageEqualsRayPlaneDistance) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  const Camera& camera = seq.spec().camera;
  for (int i : {0, 17}) {
    const Rigid3d world_from_cam = seq.WorldFromCam(i);
    const RenderedView view = seq.renderer().Render(camera, world_from_cam);
    ASSERT_EQ(view.depth.type(), CV_32FC1);
    double max_error = 0.0;
    int checked = 0;
    for (int v = 0; v < camera.height; v += 3) {
      for (int u = 0; u < camera.width; u += 3) {
        bool ambiguous = false;
        const double expected =
            ReferenceDepth(seq.scene(), camera, world_from_cam, u, v, &ambiguous);
        if (ambiguous) continue;
        ASSERT_TRUE(std::isfinite(expected));
        max_error = std::max(max_error, std::abs(view.depth.at<float>(v, u) - expected));
        ++checked;
      }
    }
    EXPECT_GT(checked, 30000);
    EXPECT_LT(max_error, 1e-3) << "frame " << i;
  }
}

TEST(Renderer, ResultDoesNotDependOnTheNumberOfThreads) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  RenderOptions one = seq.spec().render, four = seq.spec().render;
  one.num_threads = 1;
  four.num_threads = 4;
  const Rigid3d pose = seq.WorldFromCam(5);
  const RenderedView a = Renderer(seq.scene(), one).Render(seq.spec().camera, pose);
  const RenderedView b = Renderer(seq.scene(), four).Render(seq.spec().camera, pose);
  EXPECT_EQ(cv::norm(a.radiance, b.radiance, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
}

// A checkerboard of 2 mm checks seen from 5 m (about 5 texels per pixel) must come out as a
// uniform gray, frontally and at a grazing angle: mip-mapping and anisotropic filtering prevent
// aliasing. Plain point sampling would give a standard deviation near 0.5.
TEST(Renderer, FilteringRemovesAliasingOfFineTexture) {
  cv::Mat checks(1024, 1024, CV_8UC1);
  for (int y = 0; y < checks.rows; ++y) {
    for (int x = 0; x < checks.cols; ++x) checks.at<uint8_t>(y, x) = ((x + y) & 1) ? 255 : 0;
  }
  const double texel = 0.002;
  const Scene scene = testing::SingleQuadScene(std::make_shared<const Texture>(checks), texel, 5.0);
  const Camera camera = TumCamera();
  for (const double yaw : {0.0, 60.0}) {
    RenderOptions options;
    const Renderer renderer(scene, options);
    // Frontal from 5 m, or 60 degrees off the normal from 4 m.
    const Vector3d position =
        yaw > 0 ? Vector3d(-4.0 * std::sin(M_PI / 3), 0, 5.0 - 4.0 * std::cos(M_PI / 3))
                : Vector3d::Zero();
    const RenderedView view = renderer.Render(camera, Pose(yaw, 0, 0, position));
    cv::Mat valid;
    cv::erode(view.depth > 0, valid, cv::Mat::ones(5, 5, CV_8U));  // away from the quad's border
    ASSERT_GT(cv::countNonZero(valid), 1000);
    cv::Scalar mean, stddev;
    cv::meanStdDev(view.radiance, mean, stddev, valid);
    EXPECT_NEAR(mean[0], 127.5 / 255.0, 0.02) << "yaw " << yaw;
    EXPECT_LT(stddev[0], 0.03) << "yaw " << yaw;
  }
}

TEST(Renderer, RejectsDistortedCamerasAndBadOptions) {
  const Scene scene = testing::SingleQuadScene(testing::MarkerTexture(16, 100, 0, 0, 0), 0.01, 1.0);
  Camera camera = TumCamera();
  camera.distortion[0] = 0.1;
  const Renderer renderer(scene, RenderOptions());
  EXPECT_THROW(renderer.Render(camera, Rigid3d()), InvalidArgument);
  RenderOptions bad;
  bad.supersample = 0;
  EXPECT_THROW(Renderer(scene, bad), InvalidArgument);
}

TEST(Renderer, SupersamplingAgreesWithSingleSampling) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  RenderOptions ss = seq.spec().render;
  ss.supersample = 2;
  const Rigid3d pose = seq.WorldFromCam(3);
  const RenderedView a = seq.renderer().Render(seq.spec().camera, pose);
  const RenderedView b = Renderer(seq.scene(), ss).Render(seq.spec().camera, pose);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);  // depth at the same pixel centres
  // Same image up to filtering differences: mean absolute difference under 2% of the range.
  EXPECT_LT(
      cv::norm(a.radiance, b.radiance, cv::NORM_L1) / (a.radiance.total() * a.radiance.channels()),
      0.02);
}

}  // namespace
}  // namespace dfslam::synth

namespace dfslam::synth {
namespace {

// The precomputed irradiance maps reproduce the per-pixel light evaluation closely.
TEST(Renderer, LightmapsMatchExactLighting) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  RenderOptions exact = seq.spec().render;
  exact.lightmap_spacing = 0.0;
  const Rigid3d pose = seq.WorldFromCam(11);
  const RenderedView a = seq.renderer().Render(seq.spec().camera, pose);
  const RenderedView b = Renderer(seq.scene(), exact).Render(seq.spec().camera, pose);
  const double mean = cv::mean(b.radiance)[0];
  const double diff = cv::norm(a.radiance, b.radiance, cv::NORM_L1) / (a.radiance.total() * 3);
  EXPECT_LT(diff, 0.003 * mean);
  EXPECT_LT(cv::norm(a.radiance, b.radiance, cv::NORM_INF), 0.02 * mean + 0.01);
}

}  // namespace
}  // namespace dfslam::synth
