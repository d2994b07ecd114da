#include "dfslam/synth/realism.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"

namespace dfslam::synth {
namespace {

double Percentile(std::vector<float>& values, double p) {
  if (values.empty()) return 0.0;
  // Linear interpolation between order statistics (numpy's default).
  const double pos = p / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  std::nth_element(values.begin(), values.begin() + lo, values.end());
  const double a = values[lo];
  if (lo + 1 >= values.size()) return a;
  const double b = *std::min_element(values.begin() + lo + 1, values.end());
  return a + (pos - static_cast<double>(lo)) * (b - a);
}

}  // namespace

ImageStatistics ComputeImageStatistics(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U) {
    throw InvalidArgument("ComputeImageStatistics: expected a non-empty 8-bit image");
  }
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  ImageStatistics s;
  std::vector<cv::KeyPoint> corners;
  cv::FAST(gray, corners, 20, true);
  s.fast20 = static_cast<int>(corners.size());
  cv::FAST(gray, corners, 7, true);
  s.fast7 = static_cast<int>(corners.size());
  cv::Mat gx, gy, magnitude;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, magnitude);
  std::vector<float> values(magnitude.begin<float>(), magnitude.end<float>());
  s.gradient_p50 = Percentile(values, 50.0);
  s.gradient_p90 = Percentile(values, 90.0);
  s.gradient_p99 = Percentile(values, 99.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  s.mean = mean[0];
  s.stddev = stddev[0];
  return s;
}

ImageStatistics MeanStatistics(const std::vector<ImageStatistics>& stats) {
  ImageStatistics m;
  if (stats.empty()) return m;
  double f20 = 0, f7 = 0;
  for (const ImageStatistics& s : stats) {
    f20 += s.fast20;
    f7 += s.fast7;
    m.gradient_p50 += s.gradient_p50;
    m.gradient_p90 += s.gradient_p90;
    m.gradient_p99 += s.gradient_p99;
    m.mean += s.mean;
    m.stddev += s.stddev;
  }
  const double n = static_cast<double>(stats.size());
  m.fast20 = static_cast<int>(std::lround(f20 / n));
  m.fast7 = static_cast<int>(std::lround(f7 / n));
  m.gradient_p50 /= n;
  m.gradient_p90 /= n;
  m.gradient_p99 /= n;
  m.mean /= n;
  m.stddev /= n;
  return m;
}

std::string FormatStatistics(const ImageStatistics& s) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer),
                "fast20 %d fast7 %d grad_p50 %.2f grad_p90 %.2f grad_p99 %.2f mean %.1f std %.1f",
                s.fast20, s.fast7, s.gradient_p50, s.gradient_p90, s.gradient_p99, s.mean,
                s.stddev);
  return buffer;
}

}  // namespace dfslam::synth
