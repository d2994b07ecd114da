#include "dfslam/synth/photometric.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "synth/seed.h"

namespace dfslam::synth {
namespace {

// Approximately standard-normal value from a 64-bit hash: Irwin-Hall sum of four 16-bit
// uniforms, rescaled to unit variance (tails end at +-3.46 sigma, enough for sensor noise).
inline float HashGaussian(uint64_t h) {
  const float u =
      static_cast<float>((h & 0xFFFF) + ((h >> 16) & 0xFFFF) + ((h >> 32) & 0xFFFF) + (h >> 48));
  return (u * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
}

}  // namespace

bool PhotometricOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(gain > 0.0 && gain < 100.0)) return fail("gain must be in (0, 100)");
  if (!(illumination_strength >= 0.0 && illumination_strength <= 5.0))
    return fail("illumination strength must be in [0, 5]");
  if (!(ramp_amplitude >= 0.0) || !(ramp_period > 0.0))
    return fail("ramp_amplitude must be >= 0 and ramp_period > 0");
  if (!(step_interval > 0.0) || !(step_amplitude >= 0.0) || !(offset_step_amplitude >= 0.0)) {
    return fail("step_interval must be > 0 and step amplitudes >= 0");
  }
  if (!(gradient_strength >= 0.0 && gradient_strength <= 2.0))
    return fail("gradient strength must be in [0, 2]");
  if (!(vignetting >= 0.0 && vignetting <= 0.9)) return fail("vignetting must be in [0, 0.9]");
  if (!(optics_blur_sigma >= 0.0 && optics_blur_sigma <= 10.0))
    return fail("optics blur sigma must be in [0, 10] px");
  if (!(noise_strength >= 0.0 && noise_strength <= 20.0))
    return fail("noise strength must be in [0, 20]");
  if (!(read_noise >= 0.0) || !(shot_noise >= 0.0)) return fail("noise levels must be >= 0");
  if (!(motion_blur >= 0.0 && motion_blur <= 1.0))
    return fail("motion blur (exposure fraction) must be in [0, 1]");
  if (max_blur_samples < 1 || max_blur_samples > 64)
    return fail("max_blur_samples must be in [1, 64]");
  return true;
}

PhotometricModel::PhotometricModel(const PhotometricOptions& options, double duration,
                                   uint64_t seed)
    : options_(options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("PhotometricOptions: " + why);
  Random rng(seed);
  for (int k = 0; k < 2; ++k) {
    ramp_omega_.push_back(2.0 * M_PI / (options.ramp_period * rng.Uniform(0.7, 1.4)));
    ramp_phase_.push_back(rng.Uniform(0.0, 2.0 * M_PI));
  }
  gradient_phase_ = rng.Uniform(0.0, 2.0 * M_PI);
  const double s = options.illumination_strength;
  if (s <= 0.0) return;
  double log_gain = 0.0, offset = 0.0;
  for (double t = options.step_interval * rng.Uniform(0.5, 1.5); t < duration;
       t += options.step_interval * rng.Uniform(0.5, 1.5)) {
    const double size = s * options.step_amplitude;
    // Random sign, but steer back once the steps have wandered far (keeps images usable).
    double sign = rng.Uniform() < 0.5 ? -1.0 : 1.0;
    if (std::abs(log_gain) > 0.5 * size) sign = log_gain > 0.0 ? -1.0 : 1.0;
    log_gain += sign * size;
    offset = std::clamp(offset + s * options.offset_step_amplitude * rng.Uniform(-1.0, 1.0),
                        -2.0 * s * options.offset_step_amplitude,
                        2.0 * s * options.offset_step_amplitude);
    step_times_.push_back(t);
    step_log_gain_.push_back(log_gain);
    step_offset_.push_back(offset);
  }
}

Exposure PhotometricModel::At(double t) const {
  const PhotometricOptions& o = options_;
  const double s = o.illumination_strength;
  double log_gain = 0.0;
  for (size_t k = 0; k < ramp_omega_.size(); ++k) {
    log_gain += 0.5 * s * o.ramp_amplitude * std::sin(ramp_omega_[k] * t + ramp_phase_[k]);
  }
  Exposure e;
  const auto it = std::upper_bound(step_times_.begin(), step_times_.end(), t);
  if (it != step_times_.begin()) {
    const size_t k = static_cast<size_t>(it - step_times_.begin()) - 1;
    log_gain += step_log_gain_[k];
    e.offset = step_offset_[k];
  }
  e.gain = o.gain * std::exp(log_gain);
  const double amp = o.gradient_strength * (0.6 + 0.4 * std::sin(0.31 * t + gradient_phase_));
  const double angle = 0.2 * t + gradient_phase_;
  e.gradient = amp * Eigen::Vector2d(std::cos(angle), std::sin(angle));
  return e;
}

cv::Mat PhotometricModel::Apply(const cv::Mat& radiance, double t, double cx, double cy,
                                uint64_t noise_seed, int num_threads) const {
  CHECK(radiance.depth() == CV_32F && (radiance.channels() == 1 || radiance.channels() == 3));
  const PhotometricOptions& o = options_;
  cv::Mat blurred = radiance;
  if (o.optics_blur_sigma > 0.0) {
    cv::GaussianBlur(radiance, blurred, cv::Size(0, 0), o.optics_blur_sigma, o.optics_blur_sigma,
                     cv::BORDER_REFLECT);
  }
  const Exposure e = At(t);
  const int w = radiance.cols, h = radiance.rows, channels = radiance.channels();
  const double half_diag2 =
      std::pow(std::max(cx, w - 1 - cx), 2) + std::pow(std::max(cy, h - 1 - cy), 2);
  const float read2 = static_cast<float>(o.read_noise * o.read_noise);
  const float shot2 = static_cast<float>(o.shot_noise * o.shot_noise);
  const float ns = static_cast<float>(o.noise_strength);
  cv::Mat out(h, w, CV_MAKETYPE(CV_8U, channels));
  internal::ParallelFor(h, num_threads, [&](int y) {
    const float* in = blurred.ptr<float>(y);
    uint8_t* dst = out.ptr<uint8_t>(y);
    const double dy = y - cy;
    for (int x = 0; x < w; ++x) {
      const double dx = x - cx;
      const double vig = 1.0 - o.vignetting * (dx * dx + dy * dy) / half_diag2;
      const double grad = std::max(0.0, 1.0 + (e.gradient.x() * dx + e.gradient.y() * dy) / w);
      const float factor = static_cast<float>(255.0 * e.gain * vig * grad);
      for (int c = 0; c < channels; ++c) {
        float v = factor * in[x * channels + c] + static_cast<float>(e.offset);
        if (ns > 0.0f) {
          const uint64_t index = (static_cast<uint64_t>(y) * w + x) * channels + c;
          const float sigma = ns * std::sqrt(read2 + shot2 * std::max(v, 0.0f));
          v += sigma * HashGaussian(internal::MixSeed(noise_seed, index));
        }
        dst[x * channels + c] = cv::saturate_cast<uint8_t>(v);
      }
    }
  });
  return out;
}

}  // namespace dfslam::synth
