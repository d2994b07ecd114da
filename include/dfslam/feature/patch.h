// The patch cutter and the network-input convention of TFeat, in ONE place.
//
// Every TFeat patch in dfslam (SLAM frames, descbench, the training-data tool, the training
// script) is cut and normalised by these functions, so that a model sees at run time exactly
// what it saw in training.
//
// Geometry. A patch is kPatchSize x kPatchSize (32 x 32) grey pixels, row-major. It covers
// kPatchSupport x kPatchSupport pixels of the keypoint's pyramid level, centred on the keypoint
// and rotated by the keypoint's angle, so that the patch is canonically oriented: patch pixel
// (row i, column j) samples the level image at
//     (x, y) + R(angle) * ((j - c) * step, (i - c) * step),   c = (kPatchSize - 1) / 2 = 15.5,
//     step = kPatchSupport / kPatchSize (level pixels per patch pixel),
//     R(a) = [cos a, -sin a; sin a, cos a]   (image axes: x right, y down),
// where (x, y) = keypoint.pt / ScaleOfLevel(octave) is the keypoint in level coordinates
// (pyramid.h). The patch's +x axis therefore points along the keypoint's orientation (the
// direction atan2(dy, dx) = angle in image coordinates), and rotating the image by theta about
// any point while adding theta to the angle reproduces the same patch. An angle < 0 (OpenCV's
// "no orientation", -1) is treated as 0. keypoint.size is NOT used: the support is fixed in level
// pixels, so the patch covers kPatchSupport * ScaleOfLevel(octave) level-0 pixels.
// Sampling is bilinear with replicated borders; values are rounded to the nearest uint8.
//
// Network input. NormalizePatch maps each uint8 patch p (1024 grey levels in 0..255) to
//     x = (p - mean(p)) / (std(p) + kPatchStdEpsilon)
// with mean and the population standard deviation (divide by 1024) of that patch, in grey
// levels, computed in double and stored as float. In numpy/torch terms, for a float patch p of
// grey levels:  (p - p.mean()) / (p.std(unbiased=False) + 1.0).
// Per-patch normalisation makes the descriptor invariant to affine brightness changes; the
// epsilon (one grey level) keeps flat patches from amplifying noise.
#ifndef DFSLAM_FEATURE_PATCH_H_
#define DFSLAM_FEATURE_PATCH_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "dfslam/feature/pyramid.h"

namespace dfslam {

constexpr int kPatchSize = 32;                         // patch edge in patch pixels
constexpr int kPatchPixels = kPatchSize * kPatchSize;  // 1024 values per patch
constexpr double kPatchSupport = 32.0;    // patch edge in pixels of the keypoint's level
constexpr double kPatchStdEpsilon = 1.0;  // added to the patch std (grey levels)

// Where to cut one patch from a plain image: centre (x, y) in image pixels, orientation in
// degrees (as cv::KeyPoint::angle; < 0 means 0), and scale = image pixels per level pixel, so
// the patch covers kPatchSupport * scale image pixels. A keypoint of octave l in a pyramid built
// from this image corresponds to {pt.x, pt.y, angle, ScaleOfLevel(l)} (the pyramid variant
// samples the anti-aliased level image instead of the full-resolution one).
struct PatchSpec {
  double x = 0.0;
  double y = 0.0;
  double angle_deg = 0.0;
  double scale = 1.0;
};

// Cuts one patch into out[0..1023] from a CV_8UC1 image, sampling at `step` image pixels per
// patch pixel around (x, y) in image pixels. The primitive behind the functions below.
void CutPatch(const cv::Mat& gray, double x, double y, double angle_deg, double step, uint8_t* out);
// The same for a size x size patch (out[0 .. size*size)); centre c = (size - 1) / 2. CutPatch is
// CutPatchOfSize(..., kPatchSize, out).
void CutPatchOfSize(const cv::Mat& gray, double x, double y, double angle_deg, double step,
                    int size, uint8_t* out);

// The geometry of a generic patch network's input (the onnx descriptor, onnx_descriptor.h):
// size x size patch pixels covering `support` pixels of the keypoint's level, rotated to the
// keypoint's angle when `rotate` (else upright). TFeat's is {kPatchSize, kPatchSupport, true}.
struct PatchGeometry {
  int size = kPatchSize;
  double support = kPatchSupport;
  bool rotate = true;
};
// One patch per keypoint as CutPatches above, of `geometry`: N x size*size CV_8UC1.
cv::Mat CutPatches(const ImagePyramid& pyramid, const std::vector<cv::KeyPoint>& keypoints,
                   const PatchGeometry& geometry);
// Network inputs of N x P CV_8UC1 patches of any P: per-patch mean / std as NormalizePatch
// (TFeat's convention), or fixed: x = p * scale + offset (e.g. scale 1/255, offset 0 for x/255).
cv::Mat NormalizePatchesPerPatch(const cv::Mat& patches);
cv::Mat NormalizePatchesFixed(const cv::Mat& patches, double scale, double offset);

// Large batches are cut on OpenCV's worker threads (cv::parallel_for_); every patch is independent,
// so the result is the same for any thread count.
// One patch per keypoint, from the keypoint's level of `pyramid` (octave = level; an octave
// outside the pyramid throws InvalidArgument). Returns N x kPatchPixels CV_8UC1, continuous,
// row i = keypoint i (an empty N = 0 matrix with kPatchPixels columns for no keypoints).
cv::Mat CutPatches(const ImagePyramid& pyramid, const std::vector<cv::KeyPoint>& keypoints);

// One patch per spec from a plain CV_8UC1 image (InvalidArgument otherwise); same layout.
cv::Mat CutPatches(const cv::Mat& gray, const std::vector<PatchSpec>& specs);

// The network input of one patch (see the header comment): 1024 uint8 -> 1024 float.
void NormalizePatch(const uint8_t* patch, float* out);

// All patches (N x kPatchPixels CV_8UC1) -> N x kPatchPixels CV_32FC1 network input, i.e. the
// N x 1 x 32 x 32 tensor in row-major order.
cv::Mat NormalizePatches(const cv::Mat& patches);

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_PATCH_H_
