// Image statistics used to check that rendered frames behave like photographs for a corner
// detector: FAST corner counts at ORB-SLAM's two thresholds and percentiles of the gradient
// magnitude. The committed reference numbers of real EuRoC frames are in
// tests/data/realism_reference.txt (measured with exactly this function; see that file).
#ifndef DFSLAM_SYNTH_REALISM_H_
#define DFSLAM_SYNTH_REALISM_H_

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dfslam::synth {

struct ImageStatistics {
  int fast20 = 0;             // cv::FAST corners, threshold 20, non-max suppression, whole image
  int fast7 = 0;              // the same at threshold 7
  double gradient_p50 = 0.0;  // percentiles of the 3x3 Sobel gradient magnitude (8-bit units)
  double gradient_p90 = 0.0;
  double gradient_p99 = 0.0;
  double mean = 0.0;  // intensity mean and standard deviation
  double stddev = 0.0;
};

// Statistics of one 8-bit image (colour images are converted to gray first, BGR order).
ImageStatistics ComputeImageStatistics(const cv::Mat& image);
// Mean of each field over several images (counts rounded).
ImageStatistics MeanStatistics(const std::vector<ImageStatistics>& stats);
// "fast20 885 fast7 4202 grad_p50 20.1 ..." on one line.
std::string FormatStatistics(const ImageStatistics& s);

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_REALISM_H_
