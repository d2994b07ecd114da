// Ray-casting rasteriser for Scenes of textured quads.
//
// For every pixel the renderer intersects the pixel's ray with the planes of the quads whose
// projected bounding box contains it (z-buffer), then shades the nearest hit once: texture lookup
// with mip-mapped anisotropic filtering driven by the exact per-pixel texture footprint (analytic
// derivatives of the ray-plane intersection), times the Lambertian irradiance of the scene's
// lights. Pixels on quad silhouettes can be shaded with 2x2 samples (edge anti-aliasing), and the
// whole image can be supersampled N x N.
//
// Conventions: pixel (i, j) of the output is centred at image coordinate (i, j) of the Camera
// (OpenCV / ORB-SLAM convention); camera x right, y down, z forward; depth = z in the camera frame.
// Only undistorted pinhole cameras are supported (the renderer produces rectified images).
// Rendering is deterministic: the result does not depend on the number of threads.
#ifndef DFSLAM_SYNTH_RENDERER_H_
#define DFSLAM_SYNTH_RENDERER_H_

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/synth/scene.h"

namespace dfslam::synth {

struct RenderOptions {
  int num_threads = 2;            // threads over image rows
  int max_anisotropy = 8;         // trilinear taps along the footprint's major axis (1: trilinear)
  int supersample = 1;            // N x N samples per pixel (box filter); 1 = off
  bool edge_antialiasing = true;  // 2x2 samples on pixels where the visible quad changes
  double near_plane = 0.02;       // metres; nearer intersections are ignored
  // Spacing of the precomputed irradiance samples on every quad (bilinearly interpolated), metres;
  // 0 evaluates the lights at every pixel (exact, slower with many lights).
  double lightmap_spacing = 0.05;
  bool Check(std::string* why) const;
};

// One rendered view.
struct RenderedView {
  cv::Mat radiance;  // CV_32FC1 (gray scene) or CV_32FC3 (colour scene, RGB): albedo x irradiance
  cv::Mat depth;     // CV_32FC1, z in metres at the pixel centre; 0 where no surface is hit
};

// What a ray hits.
struct RayHit {
  bool valid = false;
  int quad = -1;       // index into Scene::quads
  double depth = 0.0;  // z in the camera frame, metres
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d texel = Eigen::Vector2d::Zero();  // texture coordinates on the quad (texels)
};

// Holds a reference to the scene, which must outlive the renderer. Thread-safe (const).
namespace internal {
struct Lighting;  // per-quad irradiance maps (renderer.cc)
}  // namespace internal

class Renderer {
 public:
  // Throws InvalidArgument if the options are invalid.
  Renderer(const Scene& scene, const RenderOptions& options);

  // Renders the view of `camera` at pose world_from_cam. Throws InvalidArgument for an invalid or
  // distorted camera. `with_depth` = false skips the depth image (e.g. motion-blur sub-frames).
  RenderedView Render(const Camera& camera, const Rigid3d& world_from_cam,
                      bool with_depth = true) const;

  // The nearest surface hit by the ray through an (undistorted, sub-pixel) image coordinate.
  RayHit CastRay(const Camera& camera, const Rigid3d& world_from_cam,
                 const Eigen::Vector2d& pixel) const;

  const Scene& scene() const { return scene_; }
  const RenderOptions& options() const { return options_; }

 private:
  const Scene& scene_;
  RenderOptions options_;
  std::shared_ptr<const internal::Lighting> lighting_;  // null when lightmap_spacing == 0
};

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_RENDERER_H_
