// Rectified stereo correspondences (ORB-SLAM2 Frame::ComputeStereoMatches): descriptor search
// along the row band, SAD refinement on the pyramid level with a parabola fit, and rejection of
// matches whose SAD is far above the median.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/match/searches.h"
#include "match/search_utils.h"

namespace dfslam {

namespace {

using match_internal::CheckDescriptorType;
using match_internal::Row;
using match_internal::RowDistance;

// For each image row, the right keypoints whose row band (y +- tolerance * level scale) covers it.
std::vector<std::vector<int>> RowIndex(const Features& right, const std::vector<double>& scales,
                                       int rows, double tolerance) {
  std::vector<std::vector<int>> by_row(rows);
  for (int i = 0; i < static_cast<int>(right.keypoints.size()); ++i) {
    const cv::KeyPoint& kp = right.keypoints[i];
    const double r = tolerance * scales[std::min<int>(kp.octave, scales.size() - 1)];
    const int lo = std::max(0, static_cast<int>(std::floor(kp.pt.y - r)));
    const int hi = std::min(rows - 1, static_cast<int>(std::ceil(kp.pt.y + r)));
    for (int y = lo; y <= hi; ++y) by_row[y].push_back(i);
  }
  return by_row;
}

// The window of `image` centred at (x, y) with half width w, minus its centre value (ORB-SLAM2
// removes the brightness offset this way), as floats; empty if it does not fit.
cv::Mat CenteredPatch(const cv::Mat& image, int x, int y, int w) {
  if (x - w < 0 || y - w < 0 || x + w >= image.cols || y + w >= image.rows) return cv::Mat();
  cv::Mat patch;
  image(cv::Rect(x - w, y - w, 2 * w + 1, 2 * w + 1)).convertTo(patch, CV_32F);
  patch -= patch.at<float>(w, w);
  return patch;
}

struct SadResult {
  bool ok = false;
  double right_x = 0.0;  // refined right x in level-0 pixels
  double cost = 0.0;     // best SAD
};

// SAD search of the left patch along the right row around the descriptor match, at the left
// keypoint's level, and a parabola through the three costs around the minimum.
SadResult RefineBySad(const cv::KeyPoint& left_kp, double right_x0, const ImagePyramid& left_pyr,
                      const ImagePyramid& right_pyr, const StereoMatchOptions& options) {
  SadResult result;
  const int level = left_kp.octave;
  if (level >= left_pyr.num_levels() || level >= right_pyr.num_levels()) return result;
  const double scale = left_pyr.ScaleOfLevel(level);
  const int w = options.sad_half_window;
  const int range = options.sad_search_half_range;
  const int ul = static_cast<int>(std::lround(left_kp.pt.x / scale));
  const int vl = static_cast<int>(std::lround(left_kp.pt.y / scale));
  const int ur0 = static_cast<int>(std::lround(right_x0 / scale));
  const cv::Mat left_patch = CenteredPatch(left_pyr.level(level), ul, vl, w);
  const cv::Mat& right_image = right_pyr.level(level);
  if (left_patch.empty() || ur0 - range - w < 0 || ur0 + range + w >= right_image.cols) {
    return result;
  }
  std::vector<double> costs(2 * range + 1);
  int best_inc = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int inc = -range; inc <= range; ++inc) {
    const cv::Mat right_patch = CenteredPatch(right_image, ur0 + inc, vl, w);
    if (right_patch.empty()) return result;
    const double cost = cv::norm(left_patch, right_patch, cv::NORM_L1);
    costs[inc + range] = cost;
    if (cost < best_cost) best_cost = cost, best_inc = inc;
  }
  if (best_inc == -range || best_inc == range) return result;  // minimum at the border
  const double c1 = costs[best_inc + range - 1];
  const double c2 = costs[best_inc + range];
  const double c3 = costs[best_inc + range + 1];
  const double denominator = 2.0 * (c1 + c3 - 2.0 * c2);
  if (!(denominator > 0.0)) return result;
  const double delta = (c1 - c3) / denominator;
  if (delta < -1.0 || delta > 1.0) return result;
  result.ok = true;
  result.right_x = scale * (ur0 + best_inc + delta);
  result.cost = best_cost;
  return result;
}

// Index of the right keypoint with the least descriptor distance to left keypoint `il` below
// `max_distance`, among the row candidates on adjacent levels inside [min_u, max_u]; -1 if none.
template <class D>
int BestRightCandidate(const Features& left, int il, const Features& right,
                       const std::vector<int>& candidates, double min_u, double max_u,
                       double max_distance) {
  const cv::KeyPoint& kl = left.keypoints[il];
  const typename D::Element* dl = Row<D>(left.descriptors, il);
  double best = max_distance;
  int best_index = -1;
  for (int ir : candidates) {
    const cv::KeyPoint& kr = right.keypoints[ir];
    if (kr.octave < kl.octave - 1 || kr.octave > kl.octave + 1) continue;
    if (kr.pt.x < min_u || kr.pt.x > max_u) continue;
    const double d = RowDistance<D>(dl, Row<D>(right.descriptors, ir));
    if (d < best) best = d, best_index = ir;
  }
  return best_index;
}

template <class D>
StereoMatches StereoImpl(const Features& left, const ImagePyramid& left_pyramid,
                         const Features& right, const ImagePyramid& right_pyramid,
                         const Camera& camera, const SearchThresholds& thresholds,
                         const StereoMatchOptions& options) {
  const int n = static_cast<int>(left.keypoints.size());
  StereoMatches out;
  out.right_x.assign(n, -1.0);
  out.depth.assign(n, -1.0);
  if (n == 0 || right.keypoints.empty()) return out;
  const int rows = right_pyramid.level(0).rows;
  const std::vector<std::vector<int>> by_row =
      RowIndex(right, right_pyramid.scales(), rows, options.row_tolerance);
  const double max_distance = 0.5 * (thresholds.strict + thresholds.loose);
  const double min_disparity = 0.0;
  const double max_disparity = camera.bf / (options.min_depth_baselines * camera.Baseline());

  std::vector<std::pair<double, int>> cost_of_match;
  for (int il = 0; il < n; ++il) {
    const cv::KeyPoint& kl = left.keypoints[il];
    const int row = static_cast<int>(kl.pt.y);
    if (row < 0 || row >= rows || by_row[row].empty()) continue;
    const double min_u = kl.pt.x - max_disparity;
    const double max_u = kl.pt.x - min_disparity;
    if (max_u < 0.0) continue;
    const int ir = BestRightCandidate<D>(left, il, right, by_row[row], min_u, max_u, max_distance);
    if (ir < 0) continue;
    const SadResult sad =
        RefineBySad(kl, right.keypoints[ir].pt.x, left_pyramid, right_pyramid, options);
    if (!sad.ok) continue;
    double disparity = kl.pt.x - sad.right_x;
    double right_x = sad.right_x;
    if (disparity < min_disparity || disparity >= max_disparity) continue;
    if (disparity <= 0.0) {  // at infinity: keep a tiny disparity, as ORB-SLAM2
      disparity = 0.01;
      right_x = kl.pt.x - 0.01;
    }
    out.depth[il] = camera.bf / disparity;
    out.right_x[il] = right_x;
    cost_of_match.emplace_back(sad.cost, il);
  }
  if (cost_of_match.empty()) return out;
  std::sort(cost_of_match.begin(), cost_of_match.end());
  const double median = cost_of_match[cost_of_match.size() / 2].first;
  const double limit = options.outlier_factor * median;
  int kept = static_cast<int>(cost_of_match.size());
  for (int k = static_cast<int>(cost_of_match.size()) - 1; k >= 0; --k) {
    if (cost_of_match[k].first < limit) break;
    out.right_x[cost_of_match[k].second] = -1.0;
    out.depth[cost_of_match[k].second] = -1.0;
    --kept;
  }
  out.num_matches = kept;
  return out;
}

}  // namespace

StereoMatches ComputeStereoMatches(const Features& left, const ImagePyramid& left_pyramid,
                                   const Features& right, const ImagePyramid& right_pyramid,
                                   const Camera& camera, const SearchThresholds& thresholds,
                                   const StereoMatchOptions& options) {
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(options.Check(&why)) << "StereoMatchOptions: " << why;
  CHECK(camera.bf > 0.0 && camera.fx > 0.0) << "ComputeStereoMatches needs a stereo camera";
  CHECK_GT(left_pyramid.num_levels(), 0) << "ComputeStereoMatches: empty left pyramid";
  CHECK_GT(right_pyramid.num_levels(), 0) << "ComputeStereoMatches: empty right pyramid";
  CHECK_EQ(left.keypoints.size(), static_cast<size_t>(left.descriptors.size()));
  CHECK_EQ(right.keypoints.size(), static_cast<size_t>(right.descriptors.size()));
  CheckDescriptorType(left.descriptors, thresholds.type, "left");
  CheckDescriptorType(right.descriptors, thresholds.type, "right");
  if (thresholds.type == DescriptorType::kOrb) {
    return StereoImpl<OrbDistance>(left, left_pyramid, right, right_pyramid, camera, thresholds,
                                   options);
  }
  return StereoImpl<TFeatDistance>(left, left_pyramid, right, right_pyramid, camera, thresholds,
                                   options);
}

}  // namespace dfslam
