// The camera's photometric model: what turns rendered radiance into 8-bit pixel values.
//
//   DN(x, y, t) = 255 * gain(t) * vignetting(x, y) * gradient(x, y, t) * blur(radiance)(x, y)
//                 + offset(t) + noise,   clipped to [0, 255] and rounded
//
// - gain(t), offset(t): exposure / illumination changes, slow ramps (smooth log-gain wander) and
//   sudden steps (piecewise-constant jumps between frames), scaled by illumination_strength.
// - gradient: a spatial illumination gradient across the image, 1 + g(t) . (x - cx, y - cy) / w,
//   whose direction and amplitude drift smoothly (gradient_strength).
// - vignetting: 1 - vignetting * r^2, r = distance from the principal point over the half-diagonal.
// - blur: the optics' point spread function, a Gaussian of optics_blur_sigma pixels.
// - noise: shot + read noise, variance read_noise^2 + shot_noise^2 * DN, times noise_strength.
// Motion blur (averaging sub-frame renders over the exposure time) is done by the sequence
// renderer, which owns the trajectory; its strength (exposure time) is an option here.
#ifndef DFSLAM_SYNTH_PHOTOMETRIC_H_
#define DFSLAM_SYNTH_PHOTOMETRIC_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dfslam::synth {

struct PhotometricOptions {
  double gain = 1.2;                   // nominal exposure: DN = 255 * gain * radiance
  double illumination_strength = 0.0;  // 0: constant exposure; 1: the default ramps and steps
  double ramp_amplitude = 0.35;        // log-gain amplitude of the slow ramps (at strength 1)
  double ramp_period = 6.0;            // seconds, typical period of the ramps
  double step_interval = 3.0;          // seconds between sudden steps (on average, at strength > 0)
  double step_amplitude = 0.3;         // log-gain size of a step (at strength 1), random sign
  double offset_step_amplitude = 8.0;  // DN size of an offset step (at strength 1)
  double gradient_strength = 0.0;      // amplitude of the spatial gradient across the image width
  double vignetting = 0.0;             // relative darkening at the image corners, in [0, 0.9]
  double optics_blur_sigma = 0.45;     // Gaussian PSF sigma in pixels (0: none)
  double noise_strength = 1.0;         // multiplies both noise terms (0: noise-free)
  double read_noise = 0.8;             // DN (standard deviation)
  double shot_noise = 0.08;            // DN^(1/2): shot-noise std = shot_noise * sqrt(DN)
  double motion_blur = 0.0;            // exposure time as a fraction of the frame interval (0: off)
  int max_blur_samples = 12;           // cap on the sub-frame renders averaged for motion blur
  bool Check(std::string* why) const;
};

// Exposure state at one instant.
struct Exposure {
  double gain = 1.0;                                   // multiplies 255 * radiance
  double offset = 0.0;                                 // DN added
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();  // per image width, along x and y
};

// The exposure schedule of one sequence and the sensor model. Immutable; thread-safe.
class PhotometricModel {
 public:
  // `duration` in seconds; the step times are drawn once from `seed`.
  PhotometricModel(const PhotometricOptions& options, double duration, uint64_t seed);

  Exposure At(double t) const;
  // Times of the sudden exposure steps (seconds from the start).
  const std::vector<double>& step_times() const { return step_times_; }
  const PhotometricOptions& options() const { return options_; }

  // Radiance (CV_32FC1 or CV_32FC3) -> 8-bit image (CV_8UC1 or CV_8UC3, same channel order) of
  // the frame at time t. `noise_seed` decides the noise pattern (deterministic,
  // thread-independent).
  cv::Mat Apply(const cv::Mat& radiance, double t, double cx, double cy, uint64_t noise_seed,
                int num_threads = 2) const;

 private:
  PhotometricOptions options_;
  std::vector<double> step_times_;
  std::vector<double> step_log_gain_;  // cumulative log-gain after each step
  std::vector<double> step_offset_;    // cumulative offset after each step
  std::vector<double> ramp_omega_, ramp_phase_;
  double gradient_phase_ = 0.0;
};

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_PHOTOMETRIC_H_
