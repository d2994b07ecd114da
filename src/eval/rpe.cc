#include "dfslam/eval/rpe.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace {
constexpr double kDegreesPerRadian = 57.29577951308232;
}  // namespace

namespace dfslam::eval {

std::string RpeUnitName(RpeUnit unit) {
  switch (unit) {
    case RpeUnit::kFrames:
      return "frames";
    case RpeUnit::kMeters:
      return "m";
  }
  return "unknown";
}

std::optional<RpeUnit> ParseRpeUnit(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "frames" || lower == "frame" || lower == "f") return RpeUnit::kFrames;
  if (lower == "m" || lower == "meters" || lower == "metres") return RpeUnit::kMeters;
  return std::nullopt;
}

bool RpeOptions::Check(std::string* why) const {
  std::ostringstream problem;
  if (!std::isfinite(delta) || delta <= 0.0) {
    problem << "delta must be positive, got " << delta;
  } else if (unit == RpeUnit::kFrames && (delta != std::floor(delta) || delta > 1e9)) {
    problem << "delta in frames must be a whole number, got " << delta;
  }
  if (problem.str().empty()) return true;
  if (why != nullptr) *why = problem.str();
  return false;
}

namespace {

// Indices k < l into association.matches forming the RPE pairs.
std::vector<std::pair<int, int>> SelectPairs(const Trajectory& ground_truth,
                                             const Association& association,
                                             const RpeOptions& options) {
  const std::vector<PoseMatch>& matches = association.matches;
  std::vector<std::pair<int, int>> pairs;
  if (options.unit == RpeUnit::kFrames) {
    const int delta = static_cast<int>(options.delta);
    std::unordered_map<int, int> match_of_est;
    for (int k = 0; k < static_cast<int>(matches.size()); ++k)
      match_of_est[matches[k].est_index] = k;
    for (int k = 0; k < static_cast<int>(matches.size()); ++k) {
      auto it = match_of_est.find(matches[k].est_index + delta);
      if (it != match_of_est.end()) pairs.emplace_back(k, it->second);
    }
    return pairs;
  }
  // Path length along the associated ground-truth positions.
  std::vector<double> distance(matches.size(), 0.0);
  for (size_t k = 1; k < matches.size(); ++k) {
    distance[k] =
        distance[k - 1] + (ground_truth[matches[k].gt_index].world_from_cam.translation -
                           ground_truth[matches[k - 1].gt_index].world_from_cam.translation)
                              .norm();
  }
  for (size_t k = 0; k < matches.size(); ++k) {
    auto it = std::lower_bound(distance.begin() + static_cast<long>(k), distance.end(),
                               distance[k] + options.delta);
    if (it != distance.end())
      pairs.emplace_back(static_cast<int>(k), static_cast<int>(it - distance.begin()));
  }
  return pairs;
}

}  // namespace

RpeResult ComputeRpe(const Trajectory& ground_truth, const Trajectory& estimate,
                     const Association& association, const RpeOptions& options,
                     double estimate_scale) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("RPE options: " + why);
  if (!std::isfinite(estimate_scale) || estimate_scale <= 0.0) {
    throw InvalidArgument("RPE: estimate scale must be positive, got " +
                          std::to_string(estimate_scale));
  }
  RpeResult result;
  result.options = options;
  std::vector<double> translation_errors;
  std::vector<double> rotation_errors;
  for (const auto& [k, l] : SelectPairs(ground_truth, association, options)) {
    const PoseMatch& a = association.matches[k];
    const PoseMatch& b = association.matches[l];
    // gt motion Q_i^-1 Q_j and estimated motion P_i^-1 P_j, both cam_i_from_cam_j.
    const Rigid3d gt_motion =
        ground_truth[a.gt_index].world_from_cam.Inverse() * ground_truth[b.gt_index].world_from_cam;
    Rigid3d est_motion =
        estimate[a.est_index].world_from_cam.Inverse() * estimate[b.est_index].world_from_cam;
    est_motion.translation *= estimate_scale;
    const Rigid3d error = gt_motion.Inverse() * est_motion;
    translation_errors.push_back(error.translation.norm());
    rotation_errors.push_back(RotationAngle(error.rotation) * kDegreesPerRadian);
  }
  result.num_pairs = static_cast<int>(translation_errors.size());
  if (result.num_pairs == 0) {
    LOG(WARNING) << "RPE: no pose pairs " << options.delta << " " << RpeUnitName(options.unit)
                 << " apart among the " << association.matches.size() << " associated poses";
  }
  result.translation = ComputeErrorStatistics(translation_errors);
  result.rotation_deg = ComputeErrorStatistics(rotation_errors);
  return result;
}

}  // namespace dfslam::eval
