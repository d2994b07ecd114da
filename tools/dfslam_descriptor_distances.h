// The statistics behind dfslam_descriptor_distances (tool-only code, header-only so that the
// feature tests can use it): random known homographies with photometric change applied to
// training photographs, true correspondences of two keypoint sets under that homography, and
// the distance / ratio distributions that justify the Matcher.<descriptor>.* defaults.
// See docs/features.md ("Matching thresholds").
#ifndef DFSLAM_TOOLS_DFSLAM_DESCRIPTOR_DISTANCES_H_
#define DFSLAM_TOOLS_DFSLAM_DESCRIPTOR_DISTANCES_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dfslam/util/random.h"

namespace dfslam::descdist {

constexpr double kTrueMatchPx = 3.0;  // reprojection error of a true correspondence
constexpr int kMaxOctaveGap = 1;      // same or adjacent pyramid level

// Ranges of the random warps (documented in --help and docs/features.md).
struct WarpOptions {
  double max_rotation_deg = 25.0;  // in-plane rotation, uniform in [-max, max]
  double max_log_scale = 0.22;     // scale = exp(uniform(-max, max)): about 0.8 .. 1.25
  double max_perspective = 0.15;   // projective terms, times 1 / image size
  double max_shift = 0.08;         // translation, fraction of the image size
  double max_gain = 0.3;           // intensity gain in [1 - max, 1 + max]
  double max_bias = 20.0;          // grey levels
  double max_log_gamma = 0.25;     // gamma = exp(uniform(-max, max))
  double noise_sigma = 3.0;        // additive Gaussian noise, grey levels
  double max_blur_sigma = 1.0;     // Gaussian blur sigma in [0, max] (none below 0.3)
};

// A random homography about the image centre (image-2 pixels from image-1 pixels).
inline cv::Matx33d RandomHomography(cv::Size size, const WarpOptions& o, Random* random) {
  const double cx = 0.5 * (size.width - 1), cy = 0.5 * (size.height - 1);
  const double t = random->Uniform(-o.max_rotation_deg, o.max_rotation_deg) * CV_PI / 180.0;
  const double s = std::exp(random->Uniform(-o.max_log_scale, o.max_log_scale));
  const double extent = std::max(size.width, size.height);
  const cv::Matx33d to_centre(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  const cv::Matx33d similarity(s * std::cos(t), -s * std::sin(t), 0, s * std::sin(t),
                               s * std::cos(t), 0, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0,
                                random->Uniform(-o.max_perspective, o.max_perspective) / extent,
                                random->Uniform(-o.max_perspective, o.max_perspective) / extent, 1);
  const cv::Matx33d back(1, 0, cx + random->Uniform(-o.max_shift, o.max_shift) * size.width, 0, 1,
                         cy + random->Uniform(-o.max_shift, o.max_shift) * size.height, 0, 0, 1);
  cv::Matx33d h = back * perspective * similarity * to_centre;
  return h * (1.0 / h(2, 2));
}

// `gray` warped by `h_2_from_1` (same size, black outside) with gain, bias, gamma, blur, noise.
inline cv::Mat WarpAndDegrade(const cv::Mat& gray, const cv::Matx33d& h_2_from_1,
                              const WarpOptions& o, Random* random) {
  cv::Mat warped;
  cv::warpPerspective(gray, warped, cv::Mat(h_2_from_1), gray.size(), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0));
  const double blur = random->Uniform(0.0, o.max_blur_sigma);
  if (blur >= 0.3) cv::GaussianBlur(warped, warped, cv::Size(0, 0), blur);
  const double gain = random->Uniform(1.0 - o.max_gain, 1.0 + o.max_gain);
  const double bias = random->Uniform(-o.max_bias, o.max_bias);
  const double gamma = std::exp(random->Uniform(-o.max_log_gamma, o.max_log_gamma));
  cv::Mat out(warped.size(), CV_8UC1);
  for (int y = 0; y < warped.rows; ++y) {
    for (int x = 0; x < warped.cols; ++x) {
      const double v = 255.0 * std::pow(warped.at<uint8_t>(y, x) / 255.0, gamma) * gain + bias +
                       random->Gaussian(0.0, o.noise_sigma);
      out.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(v);
    }
  }
  return out;
}

// Distances gathered over many pairs (all in the descriptor's own unit: Hamming bits or L2).
struct DistanceSamples {
  std::vector<double> true_distance;  // query to its true correspondence
  std::vector<double> nearest_false;  // query (with a true partner) to its nearest non-match
  std::vector<double> random_false;   // query (with a true partner) to an arbitrary non-match
  std::vector<double> false_nn;       // nearest neighbour distance when the NN is wrong
  std::vector<double> correct_nn;     // nearest neighbour distance when the NN is correct
  std::vector<double> ratio_correct;  // best / second-best when the NN is correct
  std::vector<double> ratio_wrong;    // best / second-best when the NN is wrong
  int queries = 0;                    // image-1 keypoints mapping inside image 2
  int with_true_partner = 0;          // ... that have a true correspondence
};

inline cv::Point2d ApplyH(const cv::Matx33d& h, const cv::Point2f& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return cv::Point2d(q[0] / q[2], q[1] / q[2]);
}

// Adds the samples of one pair. `distance` is the (rows1 x rows2, CV_32F) distance matrix of the
// two descriptor sets, from cv::batchDistance. Keypoint j of image 2 is a true partner of i
// when |H p_i - p_j| < true_px and their octaves differ by at most kMaxOctaveGap; the
// nearest such j (in pixels) is i's true correspondence. Every other j is a non-match.
inline void CollectPair(const std::vector<cv::KeyPoint>& k1, const std::vector<cv::KeyPoint>& k2,
                        const cv::Mat& distance, const cv::Matx33d& h_2_from_1, cv::Size size2,
                        DistanceSamples* out, double true_px = kTrueMatchPx) {
  CV_Assert(distance.type() == CV_32F && distance.rows == static_cast<int>(k1.size()) &&
            distance.cols == static_cast<int>(k2.size()));
  if (k2.size() < 2) return;
  for (size_t i = 0; i < k1.size(); ++i) {
    const cv::Point2d p = ApplyH(h_2_from_1, k1[i].pt);
    if (p.x < 0 || p.y < 0 || p.x > size2.width - 1 || p.y > size2.height - 1) continue;
    ++out->queries;
    const float* d = distance.ptr<float>(static_cast<int>(i));
    int partner = -1;
    double partner_px = true_px;
    double best = std::numeric_limits<double>::infinity(), second = best, nearest_false = best;
    int best_j = -1;
    for (size_t j = 0; j < k2.size(); ++j) {
      const double px = cv::norm(p - cv::Point2d(k2[j].pt));
      if (px < true_px) {
        if (std::abs(k1[i].octave - k2[j].octave) <= kMaxOctaveGap && px < partner_px) {
          partner = static_cast<int>(j);
          partner_px = px;
        }
      } else {
        nearest_false = std::min(nearest_false, static_cast<double>(d[j]));
      }
      if (d[j] < best) {
        second = best;
        best = d[j];
        best_j = static_cast<int>(j);
      } else if (d[j] < second) {
        second = d[j];
      }
    }
    const bool nn_correct = cv::norm(p - cv::Point2d(k2[static_cast<size_t>(best_j)].pt)) < true_px;
    (nn_correct ? out->correct_nn : out->false_nn).push_back(best);
    if (partner < 0) continue;
    ++out->with_true_partner;
    out->true_distance.push_back(d[partner]);
    out->nearest_false.push_back(nearest_false);
    // An arbitrary non-match (deterministic: the keypoint half the list away, skipping partners).
    for (size_t step = 0; step < k2.size(); ++step) {
      const size_t j = (i + k2.size() / 2 + step) % k2.size();
      if (cv::norm(p - cv::Point2d(k2[j].pt)) >= true_px) {
        out->random_false.push_back(d[j]);
        break;
      }
    }
    if (second > 0 && std::isfinite(second)) {
      (nn_correct ? out->ratio_correct : out->ratio_wrong).push_back(best / second);
    }
  }
}

// Linear-interpolated percentile (q in [0, 100]); NaN for an empty set.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

// Fraction of `v` with value <= t (ORB-SLAM2 accepts dist <= TH_LOW); NaN for an empty set.
inline double FractionAtMost(const std::vector<double>& v, double t) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(std::count_if(v.begin(), v.end(), [t](double x) { return x <= t; })) /
         v.size();
}

// Fraction of `v` strictly below t (the ratio test: best < ratio * second).
inline double FractionBelow(const std::vector<double>& v, double t) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(std::count_if(v.begin(), v.end(), [t](double x) { return x < t; })) /
         v.size();
}

}  // namespace dfslam::descdist

#endif  // DFSLAM_TOOLS_DFSLAM_DESCRIPTOR_DISTANCES_H_
