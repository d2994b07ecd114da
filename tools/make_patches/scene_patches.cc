#include "make_patches/scene_patches.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/patch.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kGridCell = 8;  // bucket size for the keypoint search, level-0 pixels

struct Jacobian {
  double a, b, c, d;  // [a b; c d]
};

Jacobian HomographyJacobian(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  const double w2 = q[2] * q[2];
  return {(h(0, 0) * q[2] - q[0] * h(2, 0)) / w2, (h(0, 1) * q[2] - q[0] * h(2, 1)) / w2,
          (h(1, 0) * q[2] - q[1] * h(2, 0)) / w2, (h(1, 1) * q[2] - q[1] * h(2, 1)) / w2};
}

double AngleDifference(double a, double b) {
  double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

// Whether the rotated patch of `kp` (in view pixels) maps back inside the reference image.
bool PatchInsideReference(const cv::KeyPoint& kp, double level_scale,
                          const cv::Matx33d& ref_from_view, cv::Size ref_size) {
  const double half = 0.5 * kPatchSupport * level_scale;
  const double angle = (kp.angle < 0 ? 0.0 : kp.angle) * kPi / 180.0;
  const double c = std::cos(angle) * half, s = std::sin(angle) * half;
  for (const auto& [u, v] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    const cv::Vec3d q = ref_from_view * cv::Vec3d(kp.pt.x + c * u - s * v,
                                                   kp.pt.y + s * u + c * v, 1.0);
    if (q[2] <= 0) return false;
    const double x = q[0] / q[2], y = q[1] / q[2];
    if (x < 0 || y < 0 || x > ref_size.width || y > ref_size.height) return false;
  }
  return true;
}

// Keypoints of one view bucketed by position, for the radius search.
class KeypointGrid {
 public:
  KeypointGrid(const std::vector<cv::KeyPoint>& kps, const std::vector<bool>& usable,
               cv::Size size)
      : cols_(size.width / kGridCell + 1), rows_(size.height / kGridCell + 1),
        cells_(static_cast<size_t>(cols_) * rows_) {
    for (size_t j = 0; j < kps.size(); ++j) {
      if (!usable[j]) continue;
      const int cx = std::clamp(static_cast<int>(kps[j].pt.x) / kGridCell, 0, cols_ - 1);
      const int cy = std::clamp(static_cast<int>(kps[j].pt.y) / kGridCell, 0, rows_ - 1);
      cells_[static_cast<size_t>(cy) * cols_ + cx].push_back(static_cast<int>(j));
    }
  }
  // Indices of keypoints in the cells within `radius` of p.
  template <typename F>
  void ForNear(const cv::Point2d& p, double radius, F f) const {
    const int x0 = std::max(0, static_cast<int>((p.x - radius) / kGridCell));
    const int x1 = std::min(cols_ - 1, static_cast<int>((p.x + radius) / kGridCell));
    const int y0 = std::max(0, static_cast<int>((p.y - radius) / kGridCell));
    const int y1 = std::min(rows_ - 1, static_cast<int>((p.y + radius) / kGridCell));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        for (int j : cells_[static_cast<size_t>(y) * cols_ + x]) f(j);
      }
    }
  }

 private:
  int cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

// Matches of reference keypoints into view k: match[i] = index of the view keypoint or -1.
std::vector<int> MatchIntoView(const std::vector<cv::KeyPoint>& ref,
                               const std::vector<bool>& ref_usable,
                               const std::vector<cv::KeyPoint>& view,
                               const std::vector<bool>& view_usable, cv::Size view_size,
                               const cv::Matx33d& view_from_ref, const ImagePyramid& pyramid,
                               const PatchMiningOptions& options) {
  const KeypointGrid grid(view, view_usable, view_size);
  const double log_factor = std::log(pyramid.scale_factor());
  const double max_radius = options.match_radius * pyramid.ScaleOfLevel(pyramid.num_levels() - 1);
  std::vector<std::tuple<double, int, int>> candidates;  // (distance, ref, view)
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!ref_usable[i]) continue;
    const cv::Point2d pt(ref[i].pt.x, ref[i].pt.y);
    const cv::Vec3d q = view_from_ref * cv::Vec3d(pt.x, pt.y, 1.0);
    if (q[2] <= 0) continue;
    const cv::Point2d p(q[0] / q[2], q[1] / q[2]);
    const Jacobian j = HomographyJacobian(view_from_ref, pt);
    const double predicted_octave =
        ref[i].octave + 0.5 * std::log(std::abs(j.a * j.d - j.b * j.c)) / log_factor;
    const double a = ref[i].angle * kPi / 180.0;
    double predicted_angle =
        std::atan2(j.c * std::cos(a) + j.d * std::sin(a), j.a * std::cos(a) + j.b * std::sin(a)) *
        180.0 / kPi;
    if (predicted_angle < 0) predicted_angle += 360.0;
    int best = -1;
    double best_distance = 0.0;
    grid.ForNear(p, max_radius, [&](int k) {
      const cv::KeyPoint& kp = view[k];
      const double distance = std::hypot(kp.pt.x - p.x, kp.pt.y - p.y);
      if (distance > options.match_radius * pyramid.ScaleOfLevel(kp.octave)) return;
      if (std::abs(kp.octave - std::lround(predicted_octave)) > options.max_octave_difference) {
        return;
      }
      if (AngleDifference(kp.angle, predicted_angle) > options.max_angle_difference_deg) return;
      if (best < 0 || distance < best_distance) {
        best = k;
        best_distance = distance;
      }
    });
    if (best >= 0) candidates.emplace_back(best_distance, static_cast<int>(i), best);
  }
  // One-to-one: the closest pairs win.
  std::sort(candidates.begin(), candidates.end());
  std::vector<int> match(ref.size(), -1);
  std::vector<bool> taken(view.size(), false);
  for (const auto& [distance, i, k] : candidates) {
    if (match[i] >= 0 || taken[k]) continue;
    match[i] = k;
    taken[k] = true;
  }
  return match;
}

}  // namespace

bool PatchMiningOptions::Check(std::string* why) const {
  if (!detector.Check(why)) return false;
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(match_radius > 0 && match_radius <= 10)) return fail("match_radius must be in (0, 10]");
  if (max_octave_difference < 0) return fail("max_octave_difference must be >= 0");
  if (!(max_angle_difference_deg > 0 && max_angle_difference_deg <= 180)) {
    return fail("max_angle_difference_deg must be in (0, 180]");
  }
  if (min_views < 2) return fail("min_views must be >= 2");
  return true;
}

std::vector<MinedPoint> MineScenePoints(const std::vector<cv::Mat>& images,
                                        const std::vector<cv::Matx33d>& view_from_ref,
                                        const PatchMiningOptions& options,
                                        SceneMiningStats* stats) {
  CHECK_EQ(images.size(), view_from_ref.size());
  CHECK_GE(images.size(), 1u);
  const KeypointDetector detector(options.detector);
  const size_t num_views = images.size();
  const cv::Size ref_size = images[0].size();
  std::vector<ImagePyramid> pyramids;
  std::vector<std::vector<cv::KeyPoint>> keypoints(num_views);
  std::vector<std::vector<bool>> usable(num_views);
  for (size_t k = 0; k < num_views; ++k) {
    pyramids.emplace_back(images[k], options.detector.pyramid);
    keypoints[k] = detector.Detect(pyramids[k]);
    const cv::Matx33d ref_from_view = view_from_ref[k].inv();
    for (const cv::KeyPoint& kp : keypoints[k]) {
      usable[k].push_back(PatchInsideReference(kp, pyramids[k].ScaleOfLevel(kp.octave),
                                               ref_from_view, ref_size));
    }
  }
  const std::vector<cv::KeyPoint>& ref = keypoints[0];
  std::vector<std::vector<int>> matches(num_views);  // matches[k][i]
  if (stats != nullptr) {
    *stats = SceneMiningStats();
    stats->reference_keypoints = static_cast<int>(ref.size());
    stats->matches_per_view.assign(num_views, 0);
    stats->matches_per_view[0] = static_cast<int>(ref.size());
  }
  for (size_t k = 1; k < num_views; ++k) {
    matches[k] = MatchIntoView(ref, usable[0], keypoints[k], usable[k], images[k].size(),
                               view_from_ref[k], pyramids[k], options);
    if (stats != nullptr) {
      stats->matches_per_view[k] =
          static_cast<int>(std::count_if(matches[k].begin(), matches[k].end(),
                                         [](int m) { return m >= 0; }));
    }
  }
  // Points and, per view, the keypoints to cut (with their owner and slot).
  std::vector<MinedPoint> points;
  std::vector<std::vector<cv::KeyPoint>> to_cut(num_views);
  std::vector<std::vector<std::pair<int, int>>> owner(num_views);  // (point, observation)
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!usable[0][i]) continue;
    MinedPoint point;
    point.observations.push_back({0, ref[i]});
    for (size_t k = 1; k < num_views; ++k) {
      if (matches[k][i] >= 0) point.observations.push_back({int(k), keypoints[k][matches[k][i]]});
    }
    if (static_cast<int>(point.observations.size()) < options.min_views) continue;
    const int id = static_cast<int>(points.size());
    for (size_t o = 0; o < point.observations.size(); ++o) {
      const Observation& obs = point.observations[o];
      to_cut[obs.view].push_back(obs.keypoint);
      owner[obs.view].emplace_back(id, static_cast<int>(o));
    }
    point.patches.resize(point.observations.size() * kPatchPixels);
    points.push_back(std::move(point));
  }
  for (size_t k = 0; k < num_views; ++k) {
    if (to_cut[k].empty()) continue;
    const cv::Mat cut = CutPatches(pyramids[k], to_cut[k]);
    for (size_t r = 0; r < to_cut[k].size(); ++r) {
      const auto [id, o] = owner[k][r];
      std::memcpy(points[id].patches.data() + static_cast<size_t>(o) * kPatchPixels, cut.ptr(r),
                  kPatchPixels);
    }
  }
  if (stats != nullptr) {
    stats->points = static_cast<int>(points.size());
    for (const MinedPoint& p : points) stats->patches += static_cast<int>(p.observations.size());
  }
  return points;
}

}  // namespace dfslam
