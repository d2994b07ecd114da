#include "dfslam/synth/sequence.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/synth/realism.h"
#include "dfslam/util/error.h"
#include "tests/synth/synth_test_util.h"

namespace dfslam::synth {
namespace {

TEST(Suite, NamesAreUniqueAndEachSpecIsValid) {
  const std::vector<std::string> names = SuiteSequenceNames();
  EXPECT_GE(names.size(), 7u);
  for (const char* expected : {"tum_handheld", "tum_loop", "tum_rotation", "tum_fast",
                               "tum_illumination", "euroc_corridor", "euroc_loop"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
  for (const std::string& name : names) {
    const SequenceSpec spec = GetSuiteSequence(name);
    std::string why;
    EXPECT_TRUE(spec.Check(&why)) << name << ": " << why;
    EXPECT_EQ(spec.name, name);
    EXPECT_GE(spec.num_frames, 200) << name;
    EXPECT_FALSE(SuiteSequenceDescription(name).empty());
    if (name.rfind("tum_", 0) == 0) {
      EXPECT_EQ(spec.camera.width, 640);
      EXPECT_EQ(spec.rate_hz, 30.0);
      EXPECT_EQ(spec.camera.depth_map_factor, 5000.0);
    } else {
      EXPECT_EQ(spec.camera.width, 752);
      EXPECT_EQ(spec.rate_hz, 20.0);
      EXPECT_TRUE(spec.stereo);
      EXPECT_NEAR(spec.camera.Baseline(), 0.11, 1e-12);
    }
  }
  EXPECT_THROW(GetSuiteSequence("no_such_sequence"), InvalidArgument);
}

TEST(Suite, TimestampsFollowTheRate) {
  const SequenceSpec tum = GetSuiteSequence("tum_handheld");
  EXPECT_EQ(tum.FramePeriodNs(), 33333333);
  EXPECT_EQ(tum.TimestampNs(3) - tum.TimestampNs(0), 99999999);
  const SequenceSpec euroc = GetSuiteSequence("euroc_loop");
  EXPECT_EQ(euroc.FramePeriodNs(), 50000000);
  EXPECT_NEAR(euroc.FrameTime(20), 1.0, 1e-12);
}

// Same spec -> identical bytes (rebuilt from scratch, other thread count); another seed differs.
TEST(SyntheticSequence, DeterministicFromTheSeed) {
  SequenceSpec spec = GetSuiteSequence("tum_illumination");
  spec.num_frames = 12;
  spec.scene.room_size = Eigen::Vector3d(4.5, 4.0, 2.6);  // a smaller room keeps the test quick
  const SyntheticSequence a(spec);
  spec.render.num_threads = 3;
  const SyntheticSequence b(spec);
  spec.seed += 1;
  const SyntheticSequence c(spec);
  for (int i : {0, 11}) {
    const SyntheticFrame fa = a.RenderFrame(i), fb = b.RenderFrame(i), fc = c.RenderFrame(i);
    EXPECT_EQ(cv::norm(fa.image, fb.image, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(fa.depth_tum, fb.depth_tum, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_GT(cv::norm(fa.image, fc.image, cv::NORM_L1) / fa.image.total(), 5.0) << "frame " << i;
  }
}

TEST(SyntheticSequence, FramesCarryPoseTimestampAndConsistentDepth) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_handheld");
  const SyntheticFrame f = seq.RenderFrame(7);
  EXPECT_EQ(f.index, 7);
  EXPECT_EQ(f.timestamp_ns, seq.spec().TimestampNs(7));
  EXPECT_DOUBLE_EQ(f.timestamp, 1e-9 * f.timestamp_ns);
  EXPECT_LT((f.world_from_cam.translation - seq.WorldFromCam(7).translation).norm(), 1e-12);
  ASSERT_EQ(f.image.type(), CV_8UC3);
  ASSERT_EQ(f.image.size(), cv::Size(640, 480));
  ASSERT_EQ(f.depth_tum.type(), CV_16UC1);
  EXPECT_TRUE(f.right_image.empty());
  int mismatches = 0;
  for (int y = 0; y < f.depth.rows; ++y) {
    for (int x = 0; x < f.depth.cols; ++x) {
      const double expected = std::round(f.depth.at<float>(y, x) * 5000.0);
      mismatches += std::abs(f.depth_tum.at<uint16_t>(y, x) - expected) > 0.0;
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(cv::countNonZero(f.depth_tum == 0), 0);  // a closed room: every pixel hits a surface
}

// Normalized cross-correlation of two equally sized patches.
double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat fa, fb;
  a.convertTo(fa, CV_64F);
  b.convertTo(fb, CV_64F);
  fa -= cv::mean(fa)[0];
  fb -= cv::mean(fb)[0];
  return fa.dot(fb) / std::sqrt(fa.dot(fa) * fb.dot(fb) + 1e-12);
}

// The right image is the left camera shifted by the baseline: a left patch at (u, v) with depth z
// reappears at (u - bf / z, v), and matches there much better than anywhere else on the row.
TEST(SyntheticSequence, StereoRightImageFollowsTheBaseline) {
  const SyntheticSequence& seq = testing::CachedSequence("euroc_loop");
  const SyntheticFrame f = seq.RenderFrame(10);
  ASSERT_FALSE(f.right_image.empty());
  const Camera& cam = seq.spec().camera;
  int checked = 0, matched = 0;
  for (int v = 60; v < cam.height - 60; v += 60) {
    for (int u = 150; u < cam.width - 60; u += 60) {
      const double z = f.depth.at<float>(v, u);
      const int ur = static_cast<int>(std::lround(u - cam.bf / z));
      if (ur < 20 || ur >= cam.width - 20) continue;
      const cv::Mat left = f.image(cv::Rect(u - 7, v - 7, 15, 15));
      cv::Scalar mean, stddev;
      cv::meanStdDev(left, mean, stddev);
      if (stddev[0] < 4.0) continue;  // too little texture to tell
      ++checked;
      const double at_disparity = Ncc(left, f.right_image(cv::Rect(ur - 7, v - 7, 15, 15)));
      double best_elsewhere = -1.0;
      for (int d = -40; d <= 40; ++d) {
        const int x = ur + d;
        if (std::abs(d) < 3 || x < 7 || x >= cam.width - 7) continue;
        best_elsewhere =
            std::max(best_elsewhere, Ncc(left, f.right_image(cv::Rect(x - 7, v - 7, 15, 15))));
      }
      matched += at_disparity > 0.8 && at_disparity > best_elsewhere;
    }
  }
  ASSERT_GT(checked, 20);
  EXPECT_GE(matched, 0.9 * checked);
}

// The loop revisits its start: the frame where the ellipse closes shows the same view as frame 0
// (only the small shake differs), while the half-way frame shows something else.
TEST(SyntheticSequence, LoopRevisitsTheFirstView) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_loop");
  const int back = static_cast<int>(std::lround(seq.spec().motion.loop_fraction *
                                                seq.spec().MotionDuration() * seq.spec().rate_hz));
  ASSERT_LT(back, seq.num_frames());
  cv::Mat first, again, half;
  cv::cvtColor(seq.RenderFrame(0).image, first, cv::COLOR_BGR2GRAY);
  cv::cvtColor(seq.RenderFrame(back).image, again, cv::COLOR_BGR2GRAY);
  cv::cvtColor(seq.RenderFrame(back / 2).image, half, cv::COLOR_BGR2GRAY);
  EXPECT_GT(Ncc(first, again), 0.6);
  EXPECT_LT(Ncc(first, half), 0.3);
}

// Exposure steps change the brightness of the whole image between two consecutive frames.
TEST(SyntheticSequence, IlluminationStepsAndRamps) {
  const SyntheticSequence& seq = testing::CachedSequence("tum_illumination");
  const PhotometricModel& model = seq.photometric();
  ASSERT_GE(model.step_times().size(), 2u);
  const double rate = seq.spec().rate_hz;
  for (size_t k = 0; k < 2; ++k) {
    const double t = model.step_times()[k];
    const int after = static_cast<int>(std::ceil(t * rate));  // first frame at or after the step
    const Exposure before_e = model.At(seq.spec().FrameTime(after - 1));
    const Exposure after_e = model.At(seq.spec().FrameTime(after));
    EXPECT_GT(std::abs(std::log(after_e.gain / before_e.gain)), 0.2) << "step " << k;
    const double m0 = cv::mean(seq.RenderFrame(after - 1).image)[0];
    const double m1 = cv::mean(seq.RenderFrame(after).image)[0];
    EXPECT_GT(std::abs(m1 - m0), 10.0) << "step " << k << " at " << t << " s";
  }
  // Ramps: the gain wanders smoothly between steps.
  double lo = 1e9, hi = 0;
  for (int i = 0; i < 300; i += 5) {
    const double g = model.At(seq.spec().FrameTime(i)).gain;
    lo = std::min(lo, g), hi = std::max(hi, g);
  }
  EXPECT_GT(hi / lo, 1.3);
}

// Sensor noise on a flat, uniformly lit gray quad: std = sqrt(read^2 + shot^2 * DN) within 10%;
// vignetting darkens the corners by the requested fraction.
TEST(PhotometricModel, NoiseAndVignettingFollowTheModel) {
  PhotometricOptions o;
  o.optics_blur_sigma = 0.0;
  o.read_noise = 2.0;
  o.shot_noise = 0.3;
  const PhotometricModel noisy(o, 10.0, 1);
  const cv::Mat radiance(480, 640, CV_32FC1, cv::Scalar(0.4));
  const cv::Mat image = noisy.Apply(radiance, 0.0, 319.5, 239.5, 77);
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  const double dn = 255.0 * o.gain * 0.4;
  EXPECT_NEAR(mean[0], dn, 0.5);
  EXPECT_NEAR(stddev[0], std::sqrt(4.0 + 0.09 * dn), 0.1 * std::sqrt(4.0 + 0.09 * dn));
  // Different noise seeds give different noise; the same seed the same.
  EXPECT_EQ(cv::norm(image, noisy.Apply(radiance, 0.0, 319.5, 239.5, 77), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(image, noisy.Apply(radiance, 0.0, 319.5, 239.5, 78), cv::NORM_L1), 0.0);

  o.noise_strength = 0.0;
  o.vignetting = 0.3;
  const cv::Mat vig = PhotometricModel(o, 10.0, 1).Apply(radiance, 0.0, 319.5, 239.5, 1);
  EXPECT_NEAR(vig.at<uint8_t>(240, 320), dn, 1.0);
  EXPECT_NEAR(vig.at<uint8_t>(0, 0), 0.7 * dn, 1.0);
}

// Motion blur averages sub-frames over the exposure: the fast sequence loses fine detail (FAST
// corners) compared with an instantaneous render of the same scene, pose and exposure; the depth
// is that of the frame time.
TEST(SyntheticSequence, MotionBlurSmoothsFastMotion) {
  SequenceSpec spec = GetSuiteSequence("tum_fast");
  spec.num_frames = 60;
  spec.photometric.noise_strength = 0.0;
  ASSERT_GT(spec.photometric.motion_blur, 0.0);
  const SyntheticSequence seq(spec);
  int blurred_corners = 0, sharp_corners = 0;
  for (int i : {20, 45}) {
    const SyntheticFrame b = seq.RenderFrame(i);
    const double t = spec.FrameTime(i);
    const RenderedView sharp = seq.renderer().Render(spec.camera, seq.motion().WorldFromCam(t));
    cv::Mat s = seq.photometric().Apply(sharp.radiance, t, spec.camera.cx, spec.camera.cy, 0);
    cv::cvtColor(s, s, cv::COLOR_RGB2BGR);
    EXPECT_EQ(cv::norm(b.depth, sharp.depth, cv::NORM_INF), 0.0);
    blurred_corners += ComputeImageStatistics(b.image).fast7;
    sharp_corners += ComputeImageStatistics(s).fast7;
  }
  EXPECT_LT(blurred_corners, 0.75 * sharp_corners) << blurred_corners << " vs " << sharp_corners;
}

TEST(SequenceSpec, InvalidSpecsAreRejected) {
  SequenceSpec spec = GetSuiteSequence("tum_handheld");
  std::string why;
  spec.num_frames = 0;
  EXPECT_FALSE(spec.Check(&why));
  spec = GetSuiteSequence("tum_handheld");
  spec.camera.distortion[0] = 0.1;
  EXPECT_FALSE(spec.Check(&why));
  EXPECT_THROW(SyntheticSequence{spec}, InvalidArgument);
  spec = GetSuiteSequence("tum_handheld");
  spec.motion.type = MotionType::kCorridor;  // needs a corridor scene
  EXPECT_FALSE(spec.Check(&why));
}

}  // namespace
}  // namespace dfslam::synth
