// The evaluation behind dfslam_descbench (tool-only code, header-only so that the feature
// tests can check it): image pairs with a ground-truth homography, mutual nearest-neighbour
// matching, and the metrics. See docs/features.md ("dfslam_descbench") for the definitions.
#ifndef DFSLAM_TOOLS_DFSLAM_DESCBENCH_H_
#define DFSLAM_TOOLS_DFSLAM_DESCBENCH_H_

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "hpatches_homography.h"

namespace dfslam::descbench {

constexpr double kCorrectThresholdPx = 3.0;       // reprojection error of a correct match
constexpr double kHomographyCornerErrorPx = 5.0;  // mean corner error of a good estimate
constexpr double kRansacThresholdPx = 3.0;        // cv::findHomography inlier threshold
// Additional HPatches-style homography accuracy thresholds (mean corner error, px), reported
// next to the 5-px "H ok" rate (as in the SuperPoint paper's HPatches evaluation: 1, 3, 5 px).
constexpr double kHomographyAccuracyThresholdsPx[] = {1.0, 3.0, 5.0, 10.0};
constexpr int kNumHomographyAccuracyThresholds = 4;

// Two grey images and the homography that maps image-1 pixels to image-2 pixels.
struct ImagePair {
  std::string name;  // e.g. "v_churchill 1-3"
  cv::Mat gray1, gray2;
  cv::Matx33d h_2_from_1;
};

inline cv::Mat ReadGray(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw DatasetError(DescribeProblem(path, "", "cannot read the image"));
  return img;
}

// A 3x3 matrix stored by cv::FileStorage under `key` (OpenCV's H1to3p.xml uses "H13").
inline cv::Matx33d ReadHomographyXml(const std::string& path, const std::string& key) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw DatasetError(DescribeProblem(path, "", std::string("cannot parse: ") + e.what()));
  }
  if (!fs.isOpened()) throw DatasetError(DescribeProblem(path, "", "cannot open"));
  cv::Mat m;
  fs[key] >> m;
  if (m.rows != 3 || m.cols != 3) {
    throw DatasetError(DescribeProblem(path, key, "expected a 3x3 matrix"));
  }
  m.convertTo(m, CV_64F);
  return cv::Matx33d(m.ptr<double>());
}

// An HPatches sequence folder: 1.ppm .. 6.ppm and H_1_2 .. H_1_6 -> the pairs (1, k).
inline std::vector<ImagePair> LoadHPatchesSequence(const std::string& dir) {
  namespace fs = std::filesystem;
  fs::path normal = fs::path(dir).lexically_normal();
  if (normal.filename().empty()) normal = normal.parent_path();  // "seq/" -> "seq"
  const std::string name = normal.filename().string();
  const std::string first = (fs::path(dir) / "1.ppm").string();
  if (!fs::exists(first)) {
    throw DatasetError(DescribeProblem(first, "",
                                       "missing: not an HPatches sequence folder "
                                       "(1.ppm .. 6.ppm, H_1_2 .. H_1_6)"));
  }
  const cv::Mat gray1 = ReadGray(first);
  std::vector<ImagePair> pairs;
  for (int k = 2; k <= 6; ++k) {
    const std::string image = (fs::path(dir) / (std::to_string(k) + ".ppm")).string();
    const std::string homography = (fs::path(dir) / ("H_1_" + std::to_string(k))).string();
    if (!fs::exists(image) && !fs::exists(homography)) continue;
    pairs.push_back(ImagePair{name + " 1-" + std::to_string(k), gray1, ReadGray(image),
                              ReadHPatchesHomography(homography)});
  }
  if (pairs.empty()) {
    throw DatasetError(DescribeProblem(dir, "", "no image k.ppm with homography H_1_k"));
  }
  return pairs;
}

// A folder that is an HPatches sequence, or whose subfolders are (sorted by name).
inline std::vector<ImagePair> LoadHPatches(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw DatasetError(DescribeProblem(dir, "", "not a directory"));
  if (fs::exists(fs::path(dir) / "1.ppm")) return LoadHPatchesSequence(dir);
  std::vector<std::string> sequences;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_directory() && fs::exists(entry.path() / "1.ppm")) {
      sequences.push_back(entry.path().string());
    }
  }
  std::sort(sequences.begin(), sequences.end());
  if (sequences.empty()) {
    throw DatasetError(DescribeProblem(dir, "", "no HPatches sequence (folder with 1.ppm) in it"));
  }
  std::vector<ImagePair> pairs;
  for (const std::string& s : sequences) {
    for (ImagePair& p : LoadHPatchesSequence(s)) pairs.push_back(std::move(p));
  }
  return pairs;
}

// OpenCV's sample layout: graf1.png, graf3.png and H1to3p.xml (key H13) in `dir`.
inline ImagePair LoadGrafPair(const std::string& dir) {
  namespace fs = std::filesystem;
  return ImagePair{"opencv graf 1-3", ReadGray((fs::path(dir) / "graf1.png").string()),
                   ReadGray((fs::path(dir) / "graf3.png").string()),
                   ReadHomographyXml((fs::path(dir) / "H1to3p.xml").string(), "H13")};
}

// Keypoints with one descriptor row each; `norm` is cv::NORM_HAMMING or cv::NORM_L2.
struct DescribedImage {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  int norm = cv::NORM_L2;
};

struct PairMetrics {
  int keypoints1 = 0;
  int keypoints2 = 0;
  int overlap = 0;  // min(keypoints of 1 that H maps into 2, keypoints of 2 that H^-1 maps into 1)
  int matches = 0;  // mutual nearest neighbours
  int correct = 0;  // matches with |H p1 - p2| < kCorrectThresholdPx
  double precision = 0.0;       // correct / matches
  double matching_score = 0.0;  // correct / overlap
  bool homography_ok = false;   // RANSAC estimate with mean corner error < kHomographyCornerErrorPx
  int inliers = 0;              // RANSAC inliers of the estimate
  int wrong_inliers = 0;        // of them, matches that are not correct (error >= threshold)
  double corner_error = std::numeric_limits<double>::infinity();  // px; inf if no estimate
  // Diagnostics of the correct matches (NaN when there is none): mean |H p1 - p2| in image-2
  // pixels, and the mean keypoint size (cv::KeyPoint::size: 31 x the pyramid scale for dfslam's
  // FAST keypoints, the blob diameter for SIFT) in image 1 and in image 2.
  double correct_error = std::numeric_limits<double>::quiet_NaN();
  double correct_size1 = std::numeric_limits<double>::quiet_NaN();
  double correct_size2 = std::numeric_limits<double>::quiet_NaN();
  // Mean corner error of the least-squares homography (cv::findHomography, method 0) fitted to
  // the correct matches only: how well the descriptor's correct matches pin the homography down,
  // without RANSAC's choice of inliers. NaN with fewer than 4 correct matches. An oracle (it uses
  // the true H to pick the matches): a diagnostic, not an achievable estimate.
  double oracle_corner_error = std::numeric_limits<double>::quiet_NaN();
};

// One mutual-nearest-neighbour match as Evaluate saw it (for --matches exports).
struct MatchRecord {
  cv::Point2f p1, p2;    // keypoint positions in image 1 and image 2
  int octave1 = 0, octave2 = 0;  // cv::KeyPoint::octave of the two keypoints
  float distance = 0.f;          // descriptor distance (Hamming or L2)
  double error = 0.0;    // |H p1 - p2| in image-2 pixels under the true homography
  bool inlier = false;   // RANSAC inlier of the estimate
};

inline cv::Point2d Apply(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return cv::Point2d(q[0] / q[2], q[1] / q[2]);
}

inline bool Inside(const cv::Point2d& p, const cv::Size& size) {
  return p.x >= 0 && p.y >= 0 && p.x <= size.width - 1 && p.y <= size.height - 1;
}

// Pairs (i, j) where j is i's nearest neighbour in `d2` and i is j's nearest in `d1`.
inline std::vector<cv::DMatch> MutualNearestNeighbours(const cv::Mat& d1, const cv::Mat& d2,
                                                       int norm) {
  std::vector<cv::DMatch> matches;
  if (d1.empty() || d2.empty()) return matches;
  cv::BFMatcher(norm, /*crossCheck=*/true).match(d1, d2, matches);
  return matches;
}

// Mean distance of the four image-1 corners mapped by `estimate` and by the truth.
inline double CornerError(const cv::Matx33d& estimate, const cv::Matx33d& truth, cv::Size size) {
  const cv::Point2d corners[4] = {
      {0, 0}, {size.width - 1.0, 0}, {size.width - 1.0, size.height - 1.0}, {0, size.height - 1.0}};
  double sum = 0.0;
  for (const cv::Point2d& c : corners) sum += cv::norm(Apply(estimate, c) - Apply(truth, c));
  return sum / 4.0;
}

// CornerError of a cv::findHomography result (3x3 CV_64F) against the pair's truth.
inline double CornerError(const cv::Mat& estimate, const ImagePair& pair) {
  return CornerError(cv::Matx33d(estimate.ptr<double>()), pair.h_2_from_1, pair.gray1.size());
}

// `records`, if given, receives every match (in cv::BFMatcher's order) with its error and
// whether the RANSAC estimate kept it.
inline PairMetrics Evaluate(const ImagePair& pair, const DescribedImage& a,
                            const DescribedImage& b, std::vector<MatchRecord>* records = nullptr) {
  PairMetrics m;
  if (records != nullptr) records->clear();
  m.keypoints1 = static_cast<int>(a.keypoints.size());
  m.keypoints2 = static_cast<int>(b.keypoints.size());
  const cv::Matx33d h_1_from_2 = pair.h_2_from_1.inv();
  int in2 = 0, in1 = 0;
  for (const cv::KeyPoint& k : a.keypoints)
    in2 += Inside(Apply(pair.h_2_from_1, k.pt), pair.gray2.size());
  for (const cv::KeyPoint& k : b.keypoints)
    in1 += Inside(Apply(h_1_from_2, k.pt), pair.gray1.size());
  m.overlap = std::min(in1, in2);

  const std::vector<cv::DMatch> matches =
      MutualNearestNeighbours(a.descriptors, b.descriptors, a.norm);
  m.matches = static_cast<int>(matches.size());
  std::vector<cv::Point2f> p1, p2, correct1, correct2;
  std::vector<bool> is_correct;
  double error_sum = 0.0, size1_sum = 0.0, size2_sum = 0.0;
  for (const cv::DMatch& match : matches) {
    const cv::KeyPoint& k1 = a.keypoints[match.queryIdx];
    const cv::KeyPoint& k2 = b.keypoints[match.trainIdx];
    const double error = cv::norm(Apply(pair.h_2_from_1, k1.pt) - cv::Point2d(k2.pt));
    is_correct.push_back(error < kCorrectThresholdPx);
    if (error < kCorrectThresholdPx) {
      ++m.correct;
      error_sum += error;
      size1_sum += k1.size;
      size2_sum += k2.size;
      correct1.push_back(k1.pt);
      correct2.push_back(k2.pt);
    }
    p1.push_back(k1.pt);
    p2.push_back(k2.pt);
    if (records != nullptr) {
      records->push_back({k1.pt, k2.pt, k1.octave, k2.octave, match.distance, error, false});
    }
  }
  if (m.correct > 0) {
    m.correct_error = error_sum / m.correct;
    m.correct_size1 = size1_sum / m.correct;
    m.correct_size2 = size2_sum / m.correct;
  }
  if (correct1.size() >= 4) {
    const cv::Mat h = cv::findHomography(correct1, correct2, 0);
    if (!h.empty()) {
      m.oracle_corner_error = CornerError(h, pair);
    }
  }
  m.precision = m.matches > 0 ? static_cast<double>(m.correct) / m.matches : 0.0;
  m.matching_score = m.overlap > 0 ? static_cast<double>(m.correct) / m.overlap : 0.0;
  if (p1.size() >= 4) {
    cv::Mat mask;
    const cv::Mat h =
        cv::findHomography(p1, p2, cv::RANSAC, kRansacThresholdPx, mask, 2000, 0.995);
    if (!h.empty()) {
      m.inliers = cv::countNonZero(mask);
      for (size_t i = 0; i < matches.size(); ++i) {
        const bool inlier = mask.at<uchar>(static_cast<int>(i)) != 0;
        m.wrong_inliers += inlier && !is_correct[i];
        if (records != nullptr) (*records)[i].inlier = inlier;
      }
      m.corner_error = CornerError(h, pair);
      m.homography_ok = m.corner_error < kHomographyCornerErrorPx;
    }
  }
  return m;
}

// Means over pairs (homography_ok as a rate; corner error as the median).
struct Summary {
  int pairs = 0;
  double keypoints = 0.0, matches = 0.0, correct = 0.0, precision = 0.0, matching_score = 0.0;
  double homography_rate = 0.0;
  // Share of pairs with mean corner error < kHomographyAccuracyThresholdsPx[t] (no estimate:
  // a failure at every threshold).
  double homography_accuracy[kNumHomographyAccuracyThresholds] = {};
  // The same shares for PairMetrics::oracle_corner_error (NaN: a failure).
  double oracle_homography_accuracy[kNumHomographyAccuracyThresholds] = {};
  double median_corner_error = std::numeric_limits<double>::infinity();
};

inline Summary Summarise(const std::vector<PairMetrics>& metrics) {
  Summary s;
  s.pairs = static_cast<int>(metrics.size());
  if (metrics.empty()) return s;
  std::vector<double> corner;
  for (const PairMetrics& m : metrics) {
    s.keypoints += 0.5 * (m.keypoints1 + m.keypoints2) / s.pairs;
    s.matches += static_cast<double>(m.matches) / s.pairs;
    s.correct += static_cast<double>(m.correct) / s.pairs;
    s.precision += m.precision / s.pairs;
    s.matching_score += m.matching_score / s.pairs;
    s.homography_rate += (m.homography_ok ? 1.0 : 0.0) / s.pairs;
    for (int t = 0; t < kNumHomographyAccuracyThresholds; ++t) {
      s.homography_accuracy[t] +=
          (m.corner_error < kHomographyAccuracyThresholdsPx[t] ? 1.0 : 0.0) / s.pairs;
      s.oracle_homography_accuracy[t] +=
          (m.oracle_corner_error < kHomographyAccuracyThresholdsPx[t] ? 1.0 : 0.0) / s.pairs;
    }
    corner.push_back(m.corner_error);
  }
  std::sort(corner.begin(), corner.end());
  const size_t n = corner.size();
  s.median_corner_error = n % 2 ? corner[n / 2] : 0.5 * (corner[n / 2 - 1] + corner[n / 2]);
  return s;
}

// Two-sided exact sign test (McNemar's test on the discordant pairs): the probability, under
// "A and B are equally likely to win a discordant pair", of a split at least as uneven as
// wins_a : wins_b. 1 when there are no discordant pairs. Log-space binomial terms, so any count
// is safe.
inline double SignTestPValue(int wins_a, int wins_b) {
  const int n = wins_a + wins_b;
  const int k = std::min(wins_a, wins_b);
  if (n == 0 || 2 * k == n) return 1.0;
  const double log_norm = std::lgamma(n + 1.0) - n * std::log(2.0);  // log(n! / 2^n)
  double tail = 0.0;  // P(X <= k), X ~ Binomial(n, 1/2)
  for (int i = 0; i <= k; ++i) {
    tail += std::exp(log_norm - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0));
  }
  return std::min(1.0, 2.0 * tail);
}

// Homography success of two descriptors on the same pairs, per accuracy threshold: the pairs
// only A estimates within t px, the pairs only B does, and the sign test of that split. With
// few pairs a difference of one or two pairs is not evidence; this says how much is.
struct PairedComparison {
  int only_a[kNumHomographyAccuracyThresholds] = {};
  int only_b[kNumHomographyAccuracyThresholds] = {};
  double p_value[kNumHomographyAccuracyThresholds] = {};
};

inline PairedComparison ComparePaired(const std::vector<PairMetrics>& a,
                                      const std::vector<PairMetrics>& b) {
  CHECK_EQ(a.size(), b.size()) << "paired comparison needs the same pairs";
  PairedComparison c;
  for (int t = 0; t < kNumHomographyAccuracyThresholds; ++t) {
    const double limit = kHomographyAccuracyThresholdsPx[t];
    for (size_t i = 0; i < a.size(); ++i) {
      const bool ok_a = a[i].corner_error < limit;  // the rule of Summary::homography_accuracy
      const bool ok_b = b[i].corner_error < limit;
      c.only_a[t] += ok_a && !ok_b;
      c.only_b[t] += ok_b && !ok_a;
    }
    c.p_value[t] = SignTestPValue(c.only_a[t], c.only_b[t]);
  }
  return c;
}

}  // namespace dfslam::descbench

#endif  // DFSLAM_TOOLS_DFSLAM_DESCBENCH_H_
