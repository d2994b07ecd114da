#include "make_patches/view_synthesis.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"

namespace dfslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

double LogUniform(Random& rng, double lo, double hi) {
  return std::exp(rng.Uniform(std::log(lo), std::log(hi) + 1e-12));
}

// Gaussian pre-blur that keeps a warp by `scale` (< 1: minification) from aliasing; the sigma
// a camera would have had: 0.5 * sqrt(1 / scale^2 - 1) source pixels.
cv::Mat AntiAliased(const cv::Mat& source, double scale) {
  if (scale >= 0.95) return source;
  const double sigma = 0.5 * std::sqrt(1.0 / (scale * scale) - 1.0);
  cv::Mat blurred;
  cv::GaussianBlur(source, blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
  return blurred;
}

// Median local scale of `view_from_source` over a grid of view pixels that fall inside the
// source: the minification that the pre-blur should undo.
double MedianWarpScale(const cv::Matx33d& view_from_source, cv::Size view, cv::Size source) {
  const cv::Matx33d source_from_view = view_from_source.inv();
  std::vector<double> scales;
  for (int gy = 0; gy <= 4; ++gy) {
    for (int gx = 0; gx <= 4; ++gx) {
      const cv::Point2d v(view.width * gx / 4.0, view.height * gy / 4.0);
      const cv::Point2d s = ApplyHomography(source_from_view, v);
      if (s.x < 0 || s.y < 0 || s.x > source.width || s.y > source.height) continue;
      scales.push_back(LocalScale(view_from_source, s));
    }
  }
  if (scales.empty()) return 1.0;
  std::nth_element(scales.begin(), scales.begin() + scales.size() / 2, scales.end());
  return scales[scales.size() / 2];
}

cv::Mat Render(const cv::Mat& source, const cv::Matx33d& view_from_source, cv::Size view) {
  const cv::Mat smooth =
      AntiAliased(source, MedianWarpScale(view_from_source, view, source.size()));
  cv::Mat out;
  cv::warpPerspective(smooth, out, cv::Mat(view_from_source), view, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

}  // namespace

bool PhotometricOptions::Check(std::string* why) const {
  if (!(min_gamma > 0 && min_gamma <= max_gamma)) return Fail(why, "gamma range: 0 < min <= max");
  if (!(min_contrast > 0 && min_contrast <= max_contrast)) {
    return Fail(why, "contrast range: 0 < min <= max");
  }
  if (max_brightness < 0 || max_gradient < 0 || max_gradient >= 1) {
    return Fail(why, "brightness >= 0 and gradient in [0, 1)");
  }
  if (blur_probability < 0 || blur_probability > 1 || jpeg_probability < 0 ||
      jpeg_probability > 1) {
    return Fail(why, "probabilities in [0, 1]");
  }
  if (max_blur_sigma < 0.3 || max_noise_sigma < 0) return Fail(why, "blur sigma >= 0.3, noise >= 0");
  if (min_jpeg_quality < 1 || min_jpeg_quality > max_jpeg_quality || max_jpeg_quality > 100) {
    return Fail(why, "JPEG quality range: 1 <= min <= max <= 100");
  }
  return true;
}

bool ViewSynthesisOptions::Check(std::string* why) const {
  if (width < 64 || height < 64) return Fail(why, "view size must be at least 64 x 64");
  if (num_views < 2 || num_views > 1000) return Fail(why, "num_views must be in [2, 1000]");
  if (max_zoom <= 0) return Fail(why, "max_zoom must be > 0");
  if (max_rotation_deg < 0 || max_rotation_deg > 180) {
    return Fail(why, "max_rotation_deg must be in [0, 180]");
  }
  if (!(min_scale > 0 && min_scale <= max_scale)) return Fail(why, "scale range: 0 < min <= max");
  if (max_perspective < 0 || max_perspective > 0.3) {
    return Fail(why, "max_perspective must be in [0, 0.3]");
  }
  if (max_shift < 0 || max_shift > 0.5) return Fail(why, "max_shift must be in [0, 0.5]");
  return photometric.Check(why);
}

cv::Point2d ApplyHomography(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

double LocalScale(const cv::Matx33d& h, const cv::Point2d& p) {
  // Jacobian of the dehomogenised map: d(u/w)/dx = (h00 w - u h20) / w^2, etc.
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  const double w2 = q[2] * q[2];
  const double j00 = (h(0, 0) * q[2] - q[0] * h(2, 0)) / w2;
  const double j01 = (h(0, 1) * q[2] - q[0] * h(2, 1)) / w2;
  const double j10 = (h(1, 0) * q[2] - q[1] * h(2, 0)) / w2;
  const double j11 = (h(1, 1) * q[2] - q[1] * h(2, 1)) / w2;
  return std::sqrt(std::abs(j00 * j11 - j01 * j10));
}

cv::Matx33d RandomViewHomography(int width, int height, const ViewSynthesisOptions& options,
                                 Random& rng) {
  const double w = width, h = height, size = std::min(w, h);
  // Perspective: move the corners of the view (in reference pixels), then a similarity.
  const double p = options.max_perspective * size;
  std::vector<cv::Point2f> from = {{0, 0}, {float(w), 0}, {float(w), float(h)}, {0, float(h)}};
  std::vector<cv::Point2f> to;
  for (const cv::Point2f& c : from) {
    to.emplace_back(c.x + static_cast<float>(rng.Uniform(-p, p)),
                    c.y + static_cast<float>(rng.Uniform(-p, p)));
  }
  const cv::Matx33d perspective(cv::getPerspectiveTransform(from, to));
  const double angle = rng.Uniform(-options.max_rotation_deg, options.max_rotation_deg) * kPi / 180;
  const double scale = LogUniform(rng, options.min_scale, options.max_scale);
  const double tx = rng.Uniform(-options.max_shift, options.max_shift) * w;
  const double ty = rng.Uniform(-options.max_shift, options.max_shift) * h;
  const double c = std::cos(angle) * scale, s = std::sin(angle) * scale;
  const double cx = w / 2, cy = h / 2;
  // x' = R s (x - centre) + centre + t
  const cv::Matx33d similarity(c, -s, cx + tx - (c * cx - s * cy),  //
                               s, c, cy + ty - (s * cx + c * cy),   //
                               0, 0, 1);
  return similarity * perspective;
}

void ApplyPhotometricChanges(const PhotometricOptions& options, Random& rng, cv::Mat* image) {
  if (!options.enabled) return;
  const double gamma = LogUniform(rng, options.min_gamma, options.max_gamma);
  const double contrast = rng.Uniform(options.min_contrast, options.max_contrast);
  const double brightness = rng.Uniform(-options.max_brightness, options.max_brightness) / 255;
  const double gradient = rng.Uniform(0, options.max_gradient);
  const double direction = rng.Uniform(0, 2 * kPi);
  const double half = 0.5 * std::max(image->cols, image->rows);
  const double gx = std::cos(direction) * gradient / half, gy = std::sin(direction) * gradient / half;
  const double cx = image->cols / 2.0, cy = image->rows / 2.0;
  // Gamma, contrast and brightness depend on the grey level only: a table in grey levels.
  float table[256];
  for (int g = 0; g < 256; ++g) {
    const double v = (std::pow(g / 255.0, gamma) - 0.5) * contrast + 0.5 + brightness;
    table[g] = static_cast<float>(v * 255.0);
  }
  cv::Mat value(image->size(), CV_32F);
  for (int y = 0; y < image->rows; ++y) {
    const uint8_t* in = image->ptr<uint8_t>(y);
    float* out = value.ptr<float>(y);
    const double row = 1.0 + gy * (y - cy);
    for (int x = 0; x < image->cols; ++x) {
      out[x] = table[in[x]] * static_cast<float>(row + gx * (x - cx));
    }
  }
  if (rng.Uniform() < options.blur_probability) {
    const double sigma = rng.Uniform(0.3, options.max_blur_sigma);
    cv::GaussianBlur(value, value, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
  }
  const double noise = rng.Uniform(0, options.max_noise_sigma);
  if (noise > 0) {
    cv::Mat n(value.size(), CV_32F);
    // Seeded from our generator (cv::randn's global RNG would break reproducibility).
    cv::RNG cv_rng(static_cast<uint64_t>(rng.engine()()));
    cv_rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
    value += n;
  }
  value.convertTo(*image, CV_8U);  // saturates to [0, 255] and rounds
  if (rng.Uniform() < options.jpeg_probability) {
    const int quality = rng.UniformInt(options.min_jpeg_quality, options.max_jpeg_quality);
    std::vector<uint8_t> bytes;
    cv::imencode(".jpg", *image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
    *image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  }
}

SceneViews SynthesizeScene(const cv::Mat& source, const ViewSynthesisOptions& options,
                           Random& rng) {
  if (source.empty() || source.type() != CV_8UC1 || source.cols < 64 || source.rows < 64) {
    throw InvalidArgument("SynthesizeScene: source must be CV_8UC1 and at least 64 x 64");
  }
  const int width = std::min(options.width, source.cols);
  const int height = std::min(options.height, source.rows);
  // Reference crop: zoom z (view pixels per source pixel) such that the crop lies inside the
  // source, log-uniform between the whole-image fit and max_zoom.
  const double z_min = std::max(double(width) / source.cols, double(height) / source.rows);
  const double zoom = LogUniform(rng, z_min, std::max(z_min, options.max_zoom));
  const double crop_w = width / zoom, crop_h = height / zoom;
  const double ox = rng.Uniform(0, std::max(0.0, source.cols - crop_w));
  const double oy = rng.Uniform(0, std::max(0.0, source.rows - crop_h));
  const cv::Matx33d ref_from_source(zoom, 0, -zoom * ox, 0, zoom, -zoom * oy, 0, 0, 1);

  SceneViews scene;
  for (int k = 0; k < options.num_views; ++k) {
    const cv::Matx33d view_from_ref =
        k == 0 ? cv::Matx33d::eye() : RandomViewHomography(width, height, options, rng);
    cv::Mat view = Render(source, view_from_ref * ref_from_source, cv::Size(width, height));
    ApplyPhotometricChanges(options.photometric, rng, &view);
    scene.images.push_back(view);
    scene.view_from_ref.push_back(view_from_ref);
  }
  return scene;
}

}  // namespace dfslam
