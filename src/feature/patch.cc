#include "dfslam/feature/patch.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <string>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "feature/patch_kernels.h"

namespace dfslam {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

void RequireGray(const cv::Mat& gray, const char* what) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw InvalidArgument(std::string(what) + ": expected a non-empty CV_8UC1 image");
  }
}

// Bilinear sample with replicated borders (coordinates in pixels, pixel centres at integers).
inline double SampleClamped(const cv::Mat& img, double x, double y) {
  const int max_x = img.cols - 1;
  const int max_y = img.rows - 1;
  x = std::clamp(x, 0.0, static_cast<double>(max_x));
  y = std::clamp(y, 0.0, static_cast<double>(max_y));
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, max_x);
  const int y1 = std::min(y0 + 1, max_y);
  const double fx = x - x0;
  const double fy = y - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0);
  const uint8_t* r1 = img.ptr<uint8_t>(y1);
  const double top = r0[x0] + fx * (r0[x1] - r0[x0]);
  const double bottom = r1[x0] + fx * (r1[x1] - r1[x0]);
  return top + fy * (bottom - top);
}

// Same without clamping; the caller guarantees 0 <= x < cols - 1 and 0 <= y < rows - 1.
inline double SampleInside(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const double fx = x - x0;
  const double fy = y - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = r0 + img.step[0];
  const double top = r0[0] + fx * (r0[1] - r0[0]);
  const double bottom = r1[0] + fx * (r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

// Calls f(i) for i in [0, n), on OpenCV's worker threads for large n. Every patch is computed
// independently, so the result does not depend on the split.
template <class F>
void ForEachPatch(int n, const F& f) {
  constexpr int kMinParallel = 128;
#if defined(__SANITIZE_THREAD__)
  // ThreadSanitizer builds (docs/sanitizers.md): OpenCV's parallel_for_ runs on TBB, whose
  // hand-off to its workers TSan cannot see, so every patch loop was reported as a race. Serial
  // here; the result does not depend on the split.
  constexpr bool kSerial = true;
#else
  constexpr bool kSerial = false;
#endif
  if (kSerial || n < kMinParallel) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, n),
      [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) f(i);
      },
      n / 64.0);
}

inline uint8_t RoundToByte(double v) {
  return static_cast<uint8_t>(std::clamp(v + 0.5, 0.0, 255.0));
}

}  // namespace

void CutPatch(const cv::Mat& gray, double x, double y, double angle_deg, double step,
              uint8_t* out) {
  CutPatchOfSize(gray, x, y, angle_deg, step, kPatchSize, out);
}

void CutPatchOfSize(const cv::Mat& gray, double x, double y, double angle_deg, double step,
                    int size, uint8_t* out) {
  internal::CutPatchOfSizeWith(true, gray, x, y, angle_deg, step, size, out);
}

namespace internal {

bool CutPatchSimdAvailable() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool available = __builtin_cpu_supports("avx512f") &&
                                __builtin_cpu_supports("avx512vl") &&
                                __builtin_cpu_supports("avx512bw");
  return available;
#else
  return false;
#endif
}

void CutPatchOfSizeWith(bool allow_simd, const cv::Mat& gray, double x, double y,
                        double angle_deg, double step, int size, uint8_t* out) {
  DCHECK(!gray.empty() && gray.type() == CV_8UC1);
  DCHECK(size >= 1);
  const double kPatchCentre = 0.5 * (size - 1);
  const double a = angle_deg < 0.0 ? 0.0 : angle_deg * kDegToRad;
  // Image displacement per patch column (du) and per patch row (dv).
  const double du_x = std::cos(a) * step, du_y = std::sin(a) * step;
  const double dv_x = -du_y, dv_y = du_x;
  const double origin_x = x - kPatchCentre * (du_x + dv_x);
  const double origin_y = y - kPatchCentre * (du_y + dv_y);

  // The sampled area is the parallelogram spanned by the four corner samples.
  const double span = (size - 1);
  double min_x = origin_x, max_x = origin_x, min_y = origin_y, max_y = origin_y;
  for (const auto& [cx, cy] : {std::pair{span, 0.0}, {0.0, span}, {span, span}}) {
    const double px = origin_x + cx * du_x + cy * dv_x;
    const double py = origin_y + cx * du_y + cy * dv_y;
    min_x = std::min(min_x, px), max_x = std::max(max_x, px);
    min_y = std::min(min_y, py), max_y = std::max(max_y, py);
  }
  const bool inside =
      min_x >= 0.0 && min_y >= 0.0 && max_x < gray.cols - 1 && max_y < gray.rows - 1;
  // The SIMD rows (patch_kernels_avx512.cc) read the 32-bit word that ends at each sample's
  // right neighbour, so they need two pixels to the left of every sample. They take the sample
  // positions that the scalar loop below would reach by the same additions.
  constexpr int kMaxSimdSize = 256;
  const bool simd = allow_simd && inside && min_x >= 2.0 && size <= kMaxSimdSize &&
                    static_cast<double>(gray.rows) * gray.step[0] < 2147483647.0 &&
                    CutPatchSimdAvailable();
  double xs[kMaxSimdSize], ys[kMaxSimdSize];
  for (int i = 0; i < size; ++i) {
    double px = origin_x + i * dv_x;
    double py = origin_y + i * dv_y;
    uint8_t* row = out + static_cast<ptrdiff_t>(i) * size;
    if (simd) {
      for (int j = 0; j < size; ++j, px += du_x, py += du_y) xs[j] = px, ys[j] = py;
      int j = CutPatchRowAvx512(gray.data, gray.step[0], xs, ys, size, row);
      for (; j < size; ++j) row[j] = RoundToByte(SampleInside(gray, xs[j], ys[j]));
    } else if (inside) {
      for (int j = 0; j < size; ++j, px += du_x, py += du_y) {
        row[j] = RoundToByte(SampleInside(gray, px, py));
      }
    } else {
      for (int j = 0; j < size; ++j, px += du_x, py += du_y) {
        row[j] = RoundToByte(SampleClamped(gray, px, py));
      }
    }
  }
}

}  // namespace internal

namespace {

// InvalidArgument unless every keypoint's octave is a level of the pyramid.
void CheckOctaves(const ImagePyramid& pyramid, const std::vector<cv::KeyPoint>& keypoints) {
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const int octave = keypoints[i].octave;
    if (octave < 0 || octave >= pyramid.num_levels()) {
      throw InvalidArgument("CutPatches: keypoint " + std::to_string(i) + " has octave " +
                            std::to_string(octave) + ", the pyramid has " +
                            std::to_string(pyramid.num_levels()) + " levels");
    }
  }
}

}  // namespace

cv::Mat CutPatches(const ImagePyramid& pyramid, const std::vector<cv::KeyPoint>& keypoints) {
  CheckOctaves(pyramid, keypoints);
  cv::Mat patches(static_cast<int>(keypoints.size()), kPatchPixels, CV_8UC1);
  const double step = kPatchSupport / kPatchSize;
  ForEachPatch(patches.rows, [&](int i) {
    const cv::KeyPoint& kp = keypoints[i];
    const double inv_scale = 1.0 / pyramid.ScaleOfLevel(kp.octave);
    CutPatch(pyramid.level(kp.octave), kp.pt.x * inv_scale, kp.pt.y * inv_scale, kp.angle, step,
             patches.ptr<uint8_t>(i));
  });
  return patches;
}

cv::Mat CutPatches(const ImagePyramid& pyramid, const std::vector<cv::KeyPoint>& keypoints,
                   const PatchGeometry& geometry) {
  if (geometry.size < 1 || !(geometry.support > 0.0)) {
    throw InvalidArgument("CutPatches: patch size " + std::to_string(geometry.size) +
                          " and support " + std::to_string(geometry.support) + " must be positive");
  }
  CheckOctaves(pyramid, keypoints);
  const int pixels = geometry.size * geometry.size;
  cv::Mat patches(static_cast<int>(keypoints.size()), pixels, CV_8UC1);
  const double step = geometry.support / geometry.size;
  ForEachPatch(patches.rows, [&](int i) {
    const cv::KeyPoint& kp = keypoints[i];
    const double inv_scale = 1.0 / pyramid.ScaleOfLevel(kp.octave);
    CutPatchOfSize(pyramid.level(kp.octave), kp.pt.x * inv_scale, kp.pt.y * inv_scale,
                   geometry.rotate ? kp.angle : 0.0, step, geometry.size, patches.ptr<uint8_t>(i));
  });
  return patches;
}

cv::Mat NormalizePatchesFixed(const cv::Mat& patches, double scale, double offset) {
  if (patches.type() != CV_8UC1) {
    throw InvalidArgument("NormalizePatchesFixed: expected N x P CV_8UC1 patches");
  }
  cv::Mat input;
  patches.convertTo(input, CV_32FC1, scale, offset);
  return input;
}

cv::Mat NormalizePatchesPerPatch(const cv::Mat& patches) {
  if (patches.type() != CV_8UC1) {
    throw InvalidArgument("NormalizePatchesPerPatch: expected N x P CV_8UC1 patches");
  }
  const int n = patches.cols;
  cv::Mat input(patches.rows, n, CV_32FC1);
  ForEachPatch(patches.rows, [&](int i) {
    const uint8_t* patch = patches.ptr<uint8_t>(i);
    float* out = input.ptr<float>(i);
    double sum = 0.0, sum_sq = 0.0;
    for (int k = 0; k < n; ++k) {
      sum += patch[k];
      sum_sq += static_cast<double>(patch[k]) * patch[k];
    }
    const double mean = n > 0 ? sum / n : 0.0;
    const double var = n > 0 ? std::max(0.0, sum_sq / n - mean * mean) : 0.0;
    const double inv = 1.0 / (std::sqrt(var) + kPatchStdEpsilon);
    for (int k = 0; k < n; ++k) out[k] = static_cast<float>((patch[k] - mean) * inv);
  });
  return input;
}

cv::Mat CutPatches(const cv::Mat& gray, const std::vector<PatchSpec>& specs) {
  RequireGray(gray, "CutPatches");
  for (size_t i = 0; i < specs.size(); ++i) {
    if (!(specs[i].scale > 0.0)) {
      throw InvalidArgument("CutPatches: spec " + std::to_string(i) + " has scale " +
                            std::to_string(specs[i].scale) + ", expected > 0");
    }
  }
  cv::Mat patches(static_cast<int>(specs.size()), kPatchPixels, CV_8UC1);
  ForEachPatch(patches.rows, [&](int i) {
    const PatchSpec& s = specs[i];
    CutPatch(gray, s.x, s.y, s.angle_deg, s.scale * kPatchSupport / kPatchSize,
             patches.ptr<uint8_t>(i));
  });
  return patches;
}

void NormalizePatch(const uint8_t* patch, float* out) {
  internal::NormalizePatchWith(internal::CutPatchSimdAvailable(), patch, out);
}

namespace internal {

void NormalizePatchWith(bool allow_simd, const uint8_t* patch, float* out) {
  double sum = 0.0, sum_sq = 0.0;
  if (allow_simd) {
    PatchSumsAvx512(patch, kPatchPixels, &sum, &sum_sq);
  } else {
    for (int k = 0; k < kPatchPixels; ++k) {
      sum += patch[k];
      sum_sq += static_cast<double>(patch[k]) * patch[k];
    }
  }
  const double mean = sum / kPatchPixels;
  const double var = std::max(0.0, sum_sq / kPatchPixels - mean * mean);
  const double inv = 1.0 / (std::sqrt(var) + kPatchStdEpsilon);
  int k = allow_simd ? NormalizePatchAvx512(patch, kPatchPixels, mean, inv, out) : 0;
  for (; k < kPatchPixels; ++k) {
    out[k] = static_cast<float>((patch[k] - mean) * inv);
  }
}

}  // namespace internal

cv::Mat NormalizePatches(const cv::Mat& patches) {
  if (patches.type() != CV_8UC1 || (patches.rows > 0 && patches.cols != kPatchPixels)) {
    throw InvalidArgument("NormalizePatches: expected N x 1024 CV_8UC1 patches");
  }
  cv::Mat input(patches.rows, kPatchPixels, CV_32FC1);
  ForEachPatch(patches.rows,
               [&](int i) { NormalizePatch(patches.ptr<uint8_t>(i), input.ptr<float>(i)); });
  return input;
}

}  // namespace dfslam
