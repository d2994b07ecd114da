// SIMD parts of the patch cutter (src/feature/patch.cc): the bilinear rows and the per-patch
// normalisation. Internal to the feature layer and its tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>

namespace dfslam::internal {

// Samples the n points (xs[j], ys[j]) of one patch row of the 8-bit image `image` (row stride
// `step` bytes) bilinearly and writes the rounded bytes to out[j], for j in [0, m), and returns m
// (the largest multiple of 8 not above n; the caller does the rest). Bit-identical to the scalar
// sampler of patch.cc. Call only when CutPatchSimdAvailable() and every point satisfies
// 2 <= x < cols - 1 and 0 <= y < rows - 1, with rows * step < 2^31.
int CutPatchRowAvx512(const uint8_t* image, size_t step, const double* xs, const double* ys, int n,
                      uint8_t* out);

// The sum and the sum of squares of patch[0..n) (n <= 32768), exact.
void PatchSumsAvx512(const uint8_t* patch, int n, double* sum, double* sum_sq);

// out[k] = float((patch[k] - mean) * inv) for k in [0, m); returns m (the largest multiple of 8
// not above n). Bit-identical to the scalar expression.
int NormalizePatchAvx512(const uint8_t* patch, int n, double mean, double inv, float* out);

// True when this CPU runs the functions above (AVX-512 F, VL and BW).
bool CutPatchSimdAvailable();

// CutPatchOfSize (dfslam/feature/patch.h) with the SIMD rows allowed or not; the public function
// allows them. For the test that compares the two.
void CutPatchOfSizeWith(bool allow_simd, const cv::Mat& gray, double x, double y, double angle_deg,
                        double step, int size, uint8_t* out);

// NormalizePatch (dfslam/feature/patch.h) with the SIMD parts allowed or not (allow_simd only
// when CutPatchSimdAvailable()).
void NormalizePatchWith(bool allow_simd, const uint8_t* patch, float* out);

}  // namespace dfslam::internal
