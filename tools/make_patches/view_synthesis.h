// Views of one planar scene with known geometry, for the TFeat patch dataset.
//
// A "scene" is a reference view cut from a source photograph (a random crop at a random zoom)
// plus num_views - 1 further views of the same plane: each is the source warped by a random
// homography (in-plane rotation, scale, perspective, shift) composed with the reference crop,
// so that every view is rendered from the full-resolution photograph (zooming in reveals real
// detail; zooming out is anti-aliased by a Gaussian pre-blur). Every view, the reference
// included, then gets independent photometric changes (gamma, contrast, brightness,
// illumination gradient, blur, Gaussian noise, JPEG compression). view_from_ref[k] maps
// reference pixels to view-k pixels (view_from_ref[0] = identity).
#ifndef DFSLAM_TOOLS_MAKE_PATCHES_VIEW_SYNTHESIS_H_
#define DFSLAM_TOOLS_MAKE_PATCHES_VIEW_SYNTHESIS_H_

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/util/random.h"

namespace dfslam {

struct PhotometricOptions {
  bool enabled = true;             // false: views are left as rendered
  double min_gamma = 0.7;          // v -> v^gamma on v in [0, 1], gamma log-uniform in range
  double max_gamma = 1.4;
  double min_contrast = 0.7;       // (v - 0.5) * contrast + 0.5
  double max_contrast = 1.3;
  double max_brightness = 30.0;    // added offset, uniform in +-max, grey levels
  double max_gradient = 0.3;       // linear illumination ramp: factor 1 +- max at the borders
  double blur_probability = 0.3;   // chance of a Gaussian blur ...
  double max_blur_sigma = 1.2;     // ... with sigma uniform in [0.3, max], pixels
  double max_noise_sigma = 4.0;    // Gaussian noise sigma uniform in [0, max], grey levels
  double jpeg_probability = 0.3;   // chance of a JPEG round trip ...
  int min_jpeg_quality = 30;       // ... with quality uniform in [min, max]
  int max_jpeg_quality = 90;
  bool Check(std::string* why) const;
};

struct ViewSynthesisOptions {
  int width = 640;                 // view size in pixels (capped by the source's size)
  int height = 480;
  int num_views = 6;               // views per scene, the reference included (>= 2)
  double max_zoom = 1.0;           // reference crop: view pixels per source pixel, at most
  double max_rotation_deg = 30.0;  // in-plane rotation uniform in +-max, degrees
  double min_scale = 0.6;          // view scale relative to the reference, log-uniform
  double max_scale = 1.6;
  double max_perspective = 0.15;   // each corner moves by up to this fraction of the view size
  double max_shift = 0.1;          // translation up to this fraction of the view size
  PhotometricOptions photometric;
  bool Check(std::string* why) const;
};

struct SceneViews {
  std::vector<cv::Mat> images;            // CV_8UC1, all of the same size
  std::vector<cv::Matx33d> view_from_ref;  // one per image; [0] = identity
};

// A random scene from a grey source photograph (CV_8UC1, at least 64 x 64).
SceneViews SynthesizeScene(const cv::Mat& source, const ViewSynthesisOptions& options,
                           Random& rng);

// A random homography of a width x height view (rotation, scale, perspective, shift about the
// centre), as used for views 1.. of a scene.
cv::Matx33d RandomViewHomography(int width, int height, const ViewSynthesisOptions& options,
                                 Random& rng);

// The photometric changes above, applied in place to a CV_8UC1 image.
void ApplyPhotometricChanges(const PhotometricOptions& options, Random& rng, cv::Mat* image);

// sqrt(|det J|) of the homography at `p`: local area scale (view pixels per reference pixel).
double LocalScale(const cv::Matx33d& h, const cv::Point2d& p);

// h applied to p (dehomogenised).
cv::Point2d ApplyHomography(const cv::Matx33d& h, const cv::Point2d& p);

}  // namespace dfslam

#endif  // DFSLAM_TOOLS_MAKE_PATCHES_VIEW_SYNTHESIS_H_
