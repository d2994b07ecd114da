// Patch cutter geometry (position, orientation convention, rotation invariance, pyramid level)
// and the network-input normalisation.
#include "dfslam/feature/patch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dfslam/feature/pyramid.h"
#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "feature/patch_kernels.h"

namespace dfslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

// I(x, y) = 20 + 0.8 x + 0.9 y: bilinear interpolation reproduces it exactly.
cv::Mat Ramp() {
  cv::Mat img(120, 120, CV_8UC1);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      img.at<uint8_t>(y, x) = static_cast<uint8_t>(std::lround(20 + 0.8 * x + 0.9 * y));
    }
  }
  return img;
}
double RampValue(double x, double y) { return 20 + 0.8 * x + 0.9 * y; }

// A smooth random texture (blurred noise), so that double interpolation stays close.
cv::Mat SmoothTexture(int size, uint64_t seed, double sigma = 2.5) {
  Random random(seed);
  cv::Mat noise(size, size, CV_8UC1);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), sigma);
  cv::normalize(smooth, smooth, 0, 255, cv::NORM_MINMAX);
  return smooth;
}

struct Diff {
  double mean = 0.0;
  double max = 0.0;
};
Diff PatchDiff(const uint8_t* a, const uint8_t* b) {
  Diff d;
  for (int k = 0; k < kPatchPixels; ++k) {
    const double e = std::abs(static_cast<double>(a[k]) - b[k]);
    d.mean += e / kPatchPixels;
    d.max = std::max(d.max, e);
  }
  return d;
}

TEST(PatchTest, AxisAlignedPatchSamplesAroundTheCentre) {
  const cv::Mat img = Ramp();
  uint8_t patch[kPatchPixels];
  const double cx = 50.3, cy = 47.6;
  CutPatch(img, cx, cy, 0.0, 1.0, patch);
  for (int i = 0; i < kPatchSize; ++i) {
    for (int j = 0; j < kPatchSize; ++j) {
      const double expected = RampValue(cx + j - 15.5, cy + i - 15.5);
      // The image holds the ramp rounded to integers: interpolation is off by < 0.5, the
      // patch's own rounding by 0.5 more.
      ASSERT_NEAR(patch[i * kPatchSize + j], expected, 1.0) << i << "," << j;
    }
  }
}

TEST(PatchTest, AngleTurnsThePatchXAxisTowardsTheKeypointDirection) {
  const cv::Mat img = Ramp();
  uint8_t patch[kPatchPixels];
  // 90 degrees: patch +x (columns) runs along image +y, patch +y (rows) along image -x.
  CutPatch(img, 60.0, 60.0, 90.0, 1.0, patch);
  const double along_columns = (patch[16 * 32 + 31] - patch[16 * 32 + 0]) / 31.0;
  const double along_rows = (patch[31 * 32 + 16] - patch[0 * 32 + 16]) / 31.0;
  EXPECT_NEAR(along_columns, 0.9, 0.05);
  EXPECT_NEAR(along_rows, -0.8, 0.05);
  // Step 2: twice the gradient per patch pixel.
  CutPatch(img, 60.0, 60.0, 0.0, 2.0, patch);
  EXPECT_NEAR((patch[16 * 32 + 31] - patch[16 * 32 + 0]) / 31.0, 1.6, 0.05);
  // Negative angles (OpenCV's "none") mean 0.
  uint8_t unset[kPatchPixels], zero[kPatchPixels];
  CutPatch(img, 60.0, 60.0, -1.0, 1.0, unset);
  CutPatch(img, 60.0, 60.0, 0.0, 1.0, zero);
  EXPECT_EQ(0, std::memcmp(unset, zero, kPatchPixels));
}

// A patch of the image rotated by theta, at the rotated keypoint with angle + theta, equals the
// original patch up to the interpolation of the rotated image.
TEST(PatchTest, RotatingTheImageAndTheAngleGivesTheSamePatch) {
  const cv::Mat img = SmoothTexture(200, 11);
  const cv::Point2d centre(100, 100), shift(7, -4);
  for (double theta_deg : {30.0, 90.0, 145.0, 270.0, 333.0}) {
    const double t = theta_deg * kPi / 180.0;
    // rotated(M p) = img(p), M p = R(theta) (p - centre) + centre + shift (image axes).
    cv::Matx23d m(std::cos(t), -std::sin(t), 0, std::sin(t), std::cos(t), 0);
    m(0, 2) = centre.x + shift.x - (m(0, 0) * centre.x + m(0, 1) * centre.y);
    m(1, 2) = centre.y + shift.y - (m(1, 0) * centre.x + m(1, 1) * centre.y);
    cv::Mat rotated;
    cv::warpAffine(img, rotated, cv::Mat(m), img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    for (const auto& [x, y, angle] :
         {std::tuple{100.0, 100.0, 0.0}, {85.3, 110.7, 40.0}, {118.2, 92.4, 300.0}}) {
      const double rx = m(0, 0) * x + m(0, 1) * y + m(0, 2);
      const double ry = m(1, 0) * x + m(1, 1) * y + m(1, 2);
      uint8_t a[kPatchPixels], b[kPatchPixels];
      CutPatch(img, x, y, angle, 1.0, a);
      CutPatch(rotated, rx, ry, std::fmod(angle + theta_deg, 360.0), 1.0, b);
      const Diff d = PatchDiff(a, b);
      EXPECT_LT(d.mean, 1.5) << "theta " << theta_deg << " at " << x << "," << y;
      EXPECT_LT(d.max, 8.0) << "theta " << theta_deg << " at " << x << "," << y;
      // Without the angle correction the patches differ a lot (the test has teeth).
      if (std::fmod(theta_deg, 360.0) != 0.0) {
        CutPatch(rotated, rx, ry, angle, 1.0, b);
        EXPECT_GT(PatchDiff(a, b).mean, 8.0) << "theta " << theta_deg;
      }
    }
  }
}

TEST(PatchTest, KeypointOctaveSelectsThePyramidLevel) {
  const cv::Mat img = SmoothTexture(320, 5, 6.0);
  PyramidOptions options;
  options.num_levels = 5;
  options.scale_factor = 1.2;
  const ImagePyramid pyramid(img, options);
  std::vector<cv::KeyPoint> keypoints;
  for (int octave = 0; octave < 5; ++octave) {
    cv::KeyPoint kp(cv::Point2f(150.5f + 3 * octave, 170.25f - 2 * octave), 31.0f, 37.0f * octave);
    kp.octave = octave;
    keypoints.push_back(kp);
  }
  const cv::Mat patches = CutPatches(pyramid, keypoints);
  ASSERT_EQ(patches.rows, 5);
  ASSERT_EQ(patches.cols, kPatchPixels);
  ASSERT_TRUE(patches.isContinuous());
  for (int octave = 0; octave < 5; ++octave) {
    const cv::KeyPoint& kp = keypoints[octave];
    const double s = pyramid.ScaleOfLevel(octave);
    // Exactly the level-l patch at pt / scale, one level pixel per patch pixel...
    uint8_t expected[kPatchPixels];
    CutPatch(pyramid.level(octave), kp.pt.x / s, kp.pt.y / s, kp.angle, 1.0, expected);
    EXPECT_EQ(0, std::memcmp(expected, patches.ptr<uint8_t>(octave), kPatchPixels));
    // ...which covers 32 * scale level-0 pixels: close to the plain-image variant with that
    // scale (which samples the full-resolution image instead of the resized level; the level
    // sizes are rounded and pt / scale ignores the half-pixel shift of resizing, hence a
    // smooth texture and a loose bound).
    const cv::Mat plain = CutPatches(img, {PatchSpec{kp.pt.x, kp.pt.y, kp.angle, s}});
    const double plain_diff = PatchDiff(plain.ptr<uint8_t>(0), patches.ptr<uint8_t>(octave)).mean;
    EXPECT_LT(plain_diff, 5.0) << "octave " << octave;
    if (octave > 0) {  // and not like the level-0 patch
      const cv::Mat level0 = CutPatches(img, {PatchSpec{kp.pt.x, kp.pt.y, kp.angle, 1.0}});
      const double level0_diff =
          PatchDiff(level0.ptr<uint8_t>(0), patches.ptr<uint8_t>(octave)).mean;
      EXPECT_GT(level0_diff, 4.0 * plain_diff) << "octave " << octave;
    }
  }
  cv::KeyPoint bad(cv::Point2f(10, 10), 31.0f);
  bad.octave = 5;
  EXPECT_THROW(CutPatches(pyramid, {bad}), InvalidArgument);
}

TEST(PatchTest, LargeBatchesEqualPatchByPatchCutting) {
  const cv::Mat img = SmoothTexture(256, 9);
  Random random(10);
  std::vector<PatchSpec> specs(700);  // large enough for the parallel path
  for (PatchSpec& s : specs) {
    s = PatchSpec{random.Uniform(-10, 266), random.Uniform(-10, 266), random.Uniform(0, 360),
                  random.Uniform(0.5, 4.0)};
  }
  const cv::Mat patches = CutPatches(img, specs);
  const cv::Mat input = NormalizePatches(patches);
  uint8_t one[kPatchPixels];
  float x[kPatchPixels];
  for (size_t i = 0; i < specs.size(); ++i) {
    const PatchSpec& s = specs[i];
    CutPatch(img, s.x, s.y, s.angle_deg, s.scale * kPatchSupport / kPatchSize, one);
    ASSERT_EQ(0, std::memcmp(one, patches.ptr<uint8_t>(static_cast<int>(i)), kPatchPixels)) << i;
    NormalizePatch(one, x);
    ASSERT_EQ(0, std::memcmp(x, input.ptr<float>(static_cast<int>(i)), sizeof(x))) << i;
  }
}

// The AVX-512 rows must give the scalar sampler's bytes exactly (fp32 TFeat results unchanged):
// random positions, angles, scales and patch sizes (a multiple of 8 and not), on a sharp noise
// image (every rounding decision matters there) that is also a view into a larger buffer (row
// stride above the width), near the borders and away from them.
TEST(PatchTest, SimdRowsAreBitIdenticalToTheScalarSampler) {
  if (!internal::CutPatchSimdAvailable()) GTEST_SKIP() << "no AVX-512 F/VL/BW on this CPU";
  Random random(77);
  cv::Mat buffer(300, 340, CV_8UC1);
  for (int y = 0; y < buffer.rows; ++y) {
    for (int x = 0; x < buffer.cols; ++x) buffer.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  const cv::Mat view = buffer(cv::Rect(13, 7, 301, 257));
  for (const int size : {32, 29, 64, 8}) {
    std::vector<uint8_t> simd(static_cast<size_t>(size) * size), scalar(simd.size());
    for (int i = 0; i < 400; ++i) {
      const double x = random.Uniform(-5, view.cols + 5), y = random.Uniform(-5, view.rows + 5);
      const double angle = i % 7 == 0 ? -1.0 : random.Uniform(0, 360);
      const double step = random.Uniform(0.3, 3.0);
      internal::CutPatchOfSizeWith(true, view, x, y, angle, step, size, simd.data());
      internal::CutPatchOfSizeWith(false, view, x, y, angle, step, size, scalar.data());
      ASSERT_EQ(0, std::memcmp(simd.data(), scalar.data(), simd.size()))
          << "size " << size << " x " << x << " y " << y << " angle " << angle << " step " << step;
    }
  }
}

// The same for the normalisation: random patches, flat ones (std 0) and extreme ones.
TEST(PatchTest, SimdNormalisationIsBitIdenticalToTheScalarOne) {
  if (!internal::CutPatchSimdAvailable()) GTEST_SKIP() << "no AVX-512 F/VL/BW on this CPU";
  Random random(78);
  std::vector<uint8_t> patch(kPatchPixels);
  std::vector<float> simd(kPatchPixels), scalar(kPatchPixels);
  for (int i = 0; i < 300; ++i) {
    const int lo = i % 3 == 0 ? 0 : random.UniformInt(0, 255);
    const int hi = i % 5 == 0 ? lo : std::max(lo, random.UniformInt(0, 255));
    for (uint8_t& p : patch) p = static_cast<uint8_t>(random.UniformInt(lo, hi));
    if (i == 1) std::fill(patch.begin(), patch.end(), 255);
    internal::NormalizePatchWith(true, patch.data(), simd.data());
    internal::NormalizePatchWith(false, patch.data(), scalar.data());
    ASSERT_EQ(0, std::memcmp(simd.data(), scalar.data(), simd.size() * sizeof(float))) << i;
  }
}

TEST(PatchTest, BordersAreReplicated) {
  cv::Mat img(40, 50, CV_8UC1, cv::Scalar(77));
  img.col(0).setTo(200);
  uint8_t patch[kPatchPixels];
  CutPatch(img, 0.0, 0.0, 33.0, 1.0, patch);  // mostly outside the image
  int count_200 = 0;
  for (int k = 0; k < kPatchPixels; ++k) {
    ASSERT_TRUE(patch[k] >= 77 && patch[k] <= 200);
    count_200 += patch[k] == 200;
  }
  EXPECT_GT(count_200, 100);  // the replicated left column fills the outside
  const cv::Mat flat(30, 30, CV_8UC1, cv::Scalar(9));
  CutPatch(flat, 29.0, 0.5, 200.0, 1.7, patch);
  for (int k = 0; k < kPatchPixels; ++k) ASSERT_EQ(patch[k], 9);
  EXPECT_THROW(CutPatches(cv::Mat(), std::vector<PatchSpec>{}), InvalidArgument);
  EXPECT_THROW(CutPatches(flat, {PatchSpec{5, 5, 0, 0.0}}), InvalidArgument);
}

TEST(PatchTest, NormalisationIsPerPatchMeanAndStd) {
  Random random(2);
  uint8_t patch[kPatchPixels];
  for (uint8_t& p : patch) p = static_cast<uint8_t>(random.UniformInt(40, 120));
  float x[kPatchPixels];
  NormalizePatch(patch, x);
  double mean = 0.0, var = 0.0, raw_mean = 0.0, raw_var = 0.0;
  for (int k = 0; k < kPatchPixels; ++k) raw_mean += patch[k] / 1024.0;
  for (int k = 0; k < kPatchPixels; ++k) raw_var += std::pow(patch[k] - raw_mean, 2) / 1024.0;
  for (int k = 0; k < kPatchPixels; ++k) mean += x[k] / 1024.0;
  for (int k = 0; k < kPatchPixels; ++k) var += std::pow(x[k] - mean, 2) / 1024.0;
  const double raw_std = std::sqrt(raw_var);
  EXPECT_NEAR(mean, 0.0, 1e-6);
  EXPECT_NEAR(std::sqrt(var), raw_std / (raw_std + kPatchStdEpsilon), 1e-6);
  EXPECT_NEAR(x[17], (patch[17] - raw_mean) / (raw_std + 1.0), 1e-5);

  // Affine brightness changes barely matter (only through the epsilon).
  uint8_t brighter[kPatchPixels];
  for (int k = 0; k < kPatchPixels; ++k) brighter[k] = static_cast<uint8_t>(2 * patch[k] + 10);
  float y[kPatchPixels];
  NormalizePatch(brighter, y);
  for (int k = 0; k < kPatchPixels; ++k) ASSERT_NEAR(x[k], y[k], 0.05);

  // A flat patch gives zeros, not noise or NaN.
  uint8_t flat[kPatchPixels];
  std::fill(flat, flat + kPatchPixels, 123);
  NormalizePatch(flat, x);
  for (int k = 0; k < kPatchPixels; ++k) ASSERT_EQ(x[k], 0.0f);

  cv::Mat patches(3, kPatchPixels, CV_8UC1);
  for (int r = 0; r < 3; ++r) std::memcpy(patches.ptr(r), r == 1 ? flat : patch, kPatchPixels);
  const cv::Mat input = NormalizePatches(patches);
  ASSERT_EQ(input.type(), CV_32FC1);
  ASSERT_EQ(input.rows, 3);
  NormalizePatch(patch, x);
  EXPECT_EQ(0, std::memcmp(input.ptr<float>(2), x, sizeof(x)));
  EXPECT_THROW(NormalizePatches(cv::Mat(2, 100, CV_8UC1)), InvalidArgument);
}

}  // namespace
}  // namespace dfslam
