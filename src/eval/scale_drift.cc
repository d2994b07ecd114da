#include "dfslam/eval/scale_drift.h"

#include <limits>

#include "dfslam/eval/alignment.h"
#include "dfslam/eval/ate.h"
#include "dfslam/util/error.h"

namespace dfslam::eval {
namespace {

// Cumulative ground-truth path length at each match (0 at the first).
std::vector<double> PathLengths(const Trajectory& ground_truth,
                                const std::vector<PoseMatch>& matches) {
  std::vector<double> lengths;
  lengths.reserve(matches.size());
  for (size_t k = 0; k < matches.size(); ++k) {
    const double step = k == 0 ? 0.0
                               : (ground_truth[matches[k].gt_index].world_from_cam.translation -
                                  ground_truth[matches[k - 1].gt_index].world_from_cam.translation)
                                     .norm();
    lengths.push_back(k == 0 ? 0.0 : lengths.back() + step);
  }
  return lengths;
}

// The Sim3 scale fitted to the matches whose path length is in [lo, hi]; sets `reason` and
// returns NaN when that third cannot be aligned.
double ThirdScale(const Trajectory& ground_truth, const Trajectory& estimate,
                  const std::vector<PoseMatch>& matches, const std::vector<double>& lengths,
                  double lo, double hi, const std::string& name, int* count, std::string* reason) {
  Association third;
  for (size_t k = 0; k < matches.size(); ++k) {
    if (lengths[k] >= lo && lengths[k] <= hi) third.matches.push_back(matches[k]);
  }
  *count = static_cast<int>(third.matches.size());
  if (*count < kMinAssociatedPoses) {
    *reason = "the " + name + " third has " + std::to_string(*count) + " matched pose(s), need " +
              std::to_string(kMinAssociatedPoses);
    return std::numeric_limits<double>::quiet_NaN();
  }
  try {
    return AlignTrajectories(ground_truth, estimate, third, AlignmentType::kSim3).scale;
  } catch (const InvalidArgument& e) {
    *reason = "the " + name + " third cannot be aligned: " + e.what();
    return std::numeric_limits<double>::quiet_NaN();
  }
}

}  // namespace

ScaleDriftResult ComputeScaleDrift(const Trajectory& ground_truth, const Trajectory& estimate,
                                   const std::vector<PoseMatch>& matches) {
  ScaleDriftResult result;
  if (matches.empty()) {
    result.reason = "no matched poses";
    return result;
  }
  const std::vector<double> lengths = PathLengths(ground_truth, matches);
  const double total = lengths.back();
  result.path_m = 2.0 * total / 3.0;
  if (!(total > 0.0)) {
    result.reason = "the matched ground truth does not move (path length 0)";
    return result;
  }
  std::string first_reason, last_reason;
  result.first_scale = ThirdScale(ground_truth, estimate, matches, lengths, 0.0, total / 3.0,
                                  "first", &result.first_matched, &first_reason);
  result.last_scale = ThirdScale(ground_truth, estimate, matches, lengths, 2.0 * total / 3.0, total,
                                 "last", &result.last_matched, &last_reason);
  result.reason = first_reason.empty()  ? last_reason
                  : last_reason.empty() ? first_reason
                                        : first_reason + "; " + last_reason;
  if (!result.reason.empty()) return result;
  result.valid = true;
  result.ratio = result.last_scale / result.first_scale;
  result.percent_per_100m = (result.ratio - 1.0) * 100.0 / (result.path_m / 100.0);
  return result;
}

}  // namespace dfslam::eval
