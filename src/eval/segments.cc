#include "dfslam/eval/segments.h"

#include <algorithm>
#include <limits>
#include <map>

#include "dfslam/util/error.h"

namespace dfslam::eval {
namespace {

void CheckMapIds(const Trajectory& estimate, const std::vector<int>& map_ids) {
  if (map_ids.size() != estimate.size()) {
    throw InvalidArgument("map ids: " + std::to_string(map_ids.size()) + " ids for " +
                          std::to_string(estimate.size()) + " estimated poses");
  }
  for (size_t i = 0; i < map_ids.size(); ++i) {
    if (map_ids[i] < 0) {
      throw InvalidArgument("map ids: pose " + std::to_string(i) + " has the negative id " +
                            std::to_string(map_ids[i]));
    }
  }
}

// Ground-truth poses within the estimate's time span (widened by the association tolerance).
int GroundTruthInSpan(const Trajectory& ground_truth, const Trajectory& estimate,
                      const AssociationOptions& options) {
  if (estimate.empty()) return 0;
  auto [lo, hi] = std::minmax_element(
      estimate.begin(), estimate.end(),
      [](const TimedPose& a, const TimedPose& b) { return a.timestamp < b.timestamp; });
  const double t_begin = lo->timestamp + options.time_offset - options.max_difference;
  const double t_end = hi->timestamp + options.time_offset + options.max_difference;
  return static_cast<int>(std::count_if(
      ground_truth.begin(), ground_truth.end(),
      [&](const TimedPose& p) { return p.timestamp >= t_begin && p.timestamp <= t_end; }));
}

// Aligns one map's matches and fills its errors; appends them to `per_pose`.
void EvaluateSegment(const Trajectory& ground_truth, const Trajectory& estimate,
                     const std::vector<PoseMatch>& matches, AlignmentType alignment,
                     SegmentResult* segment, std::vector<PoseError>* per_pose) {
  segment->num_matched = static_cast<int>(matches.size());
  if (segment->num_matched < kMinAssociatedPoses) {
    segment->reason = std::to_string(segment->num_matched) + " matched pose(s), need " +
                      std::to_string(kMinAssociatedPoses) + "; left out of the pooled ATE";
    segment->errors = ComputeErrorStatistics({});
    return;
  }
  Association subset;
  subset.matches = matches;
  segment->evaluated = true;
  segment->gt_world_from_est_world = AlignTrajectories(ground_truth, estimate, subset, alignment);
  const std::vector<PoseError> segment_errors =
      ComputePoseErrors(ground_truth, estimate, matches, segment->gt_world_from_est_world);
  std::vector<double> errors;
  for (const PoseError& e : segment_errors) errors.push_back(e.error);
  per_pose->insert(per_pose->end(), segment_errors.begin(), segment_errors.end());
  segment->errors = ComputeErrorStatistics(errors);
  if (alignment == AlignmentType::kSim3) {
    segment->scale_drift = ComputeScaleDrift(ground_truth, estimate, matches);
  }
}

// num / den, NaN when den is 0.
double Ratio(int num, int den) {
  return den > 0 ? num / static_cast<double>(den) : std::numeric_limits<double>::quiet_NaN();
}

// Every estimated pose mapped by the alignment of its map's segment.
Trajectory AlignEachSegment(const Trajectory& estimate, const std::vector<int>& map_ids,
                            const std::vector<SegmentResult>& segments) {
  std::map<int, Sim3d> alignment_of_map;
  for (const SegmentResult& s : segments) alignment_of_map[s.map_id] = s.gt_world_from_est_world;
  Trajectory aligned;
  aligned.reserve(estimate.size());
  for (size_t i = 0; i < estimate.size(); ++i) {
    aligned.push_back(TransformTrajectory({estimate[i]}, alignment_of_map.at(map_ids[i])).front());
  }
  return aligned;
}

}  // namespace

SegmentedAteResult ComputeSegmentedAte(const Trajectory& ground_truth, const Trajectory& estimate,
                                       const std::vector<int>& map_ids,
                                       const Association& association, const AteOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("ATE options: " + why);
  CheckMapIds(estimate, map_ids);
  std::map<int, int> poses_per_map;
  for (const int id : map_ids) ++poses_per_map[id];
  std::map<int, std::vector<PoseMatch>> matches_per_map;
  for (const PoseMatch& m : association.matches) matches_per_map[map_ids[m.est_index]].push_back(m);

  SegmentedAteResult result;
  result.num_estimated = static_cast<int>(estimate.size());
  const int total_matched = static_cast<int>(association.matches.size());
  for (const auto& [map_id, num_poses] : poses_per_map) {
    SegmentResult segment;
    segment.map_id = map_id;
    segment.num_poses = num_poses;
    EvaluateSegment(ground_truth, estimate, matches_per_map[map_id], options.alignment, &segment,
                    &result.per_pose);
    segment.share_of_matched = Ratio(segment.num_matched, total_matched);
    if (segment.evaluated) ++result.num_evaluated;
    result.segments.push_back(segment);
  }
  result.aligned_estimate = AlignEachSegment(estimate, map_ids, result.segments);
  result.map_ids = map_ids;
  // Readers keep trajectories in time order, so estimate index order is time order.
  std::sort(result.per_pose.begin(), result.per_pose.end(),
            [](const PoseError& a, const PoseError& b) { return a.est_index < b.est_index; });
  std::vector<double> pooled;
  for (const PoseError& e : result.per_pose) pooled.push_back(e.error);
  result.pooled = ComputeErrorStatistics(pooled);
  result.num_pooled = result.pooled.count;
  result.num_ground_truth_in_span = GroundTruthInSpan(ground_truth, estimate, options.association);
  result.coverage_of_estimated = Ratio(result.num_pooled, result.num_estimated);
  result.coverage_of_ground_truth = Ratio(result.num_pooled, result.num_ground_truth_in_span);
  return result;
}

}  // namespace dfslam::eval
