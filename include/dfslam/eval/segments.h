// ATE of a trajectory whose poses belong to several maps (a multi-map run that started a new map
// after tracking was lost for good). Each map has its own world frame and, for monocular runs,
// its own scale, so each map's poses (its segment) are aligned to the ground truth separately
// and the errors of all aligned segments are pooled (definitions in docs/evaluation.md,
// "Per-map segments").
#ifndef DFSLAM_EVAL_SEGMENTS_H_
#define DFSLAM_EVAL_SEGMENTS_H_

#include <optional>
#include <string>
#include <vector>

#include "dfslam/eval/alignment.h"
#include "dfslam/eval/association.h"
#include "dfslam/eval/ate.h"
#include "dfslam/eval/scale_drift.h"
#include "dfslam/eval/statistics.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

// The poses of one map.
struct SegmentResult {
  int map_id = 0;
  int num_poses = 0;    // estimated poses with this map id
  int num_matched = 0;  // of them associated with a ground-truth pose
  // num_matched / matches of the whole estimate (all maps): this map's share of the estimated
  // frames that the ground truth covers.
  double share_of_matched = 0.0;
  // num_matched >= kMinAssociatedPoses; a segment with fewer is reported but left out of the
  // pooled ATE, and `reason` says so.
  bool evaluated = false;
  std::string reason;
  // This map's own alignment (identity when not evaluated); the scale is 1 unless Sim3.
  Sim3d gt_world_from_est_world;
  // ATE of this segment after its own alignment (count 0 and NaN when not evaluated).
  ErrorStatistics errors;
  // Sim3 runs, evaluated segments only.
  std::optional<ScaleDriftResult> scale_drift;
};

struct SegmentedAteResult {
  std::vector<SegmentResult> segments;  // by increasing map id
  int num_evaluated = 0;                // segments with evaluated == true
  // Matched poses of the evaluated segments (= pooled.count).
  int num_pooled = 0;
  // Statistics of the errors of every evaluated segment, each after its own alignment.
  ErrorStatistics pooled;
  int num_estimated = 0;  // poses in the estimate (all maps)
  // Ground-truth poses with t in [first estimated t + offset - max_difference, last estimated t
  // + offset + max_difference]: the frames the run should have covered.
  int num_ground_truth_in_span = 0;
  double coverage_of_estimated = 0.0;     // num_pooled / num_estimated
  double coverage_of_ground_truth = 0.0;  // num_pooled / num_ground_truth_in_span (NaN if 0)
  // The pooled errors, one per pose of the evaluated segments, in time order.
  std::vector<PoseError> per_pose;
  // Every estimated pose mapped by its segment's alignment (poses of segments left out are
  // mapped by the identity), and the map id of each (the map_ids given).
  Trajectory aligned_estimate;
  std::vector<int> map_ids;
};

// Splits `association` (from AssociateByTimestamp(estimate, ground_truth, ...)) by the map id
// of each estimated pose (`map_ids[i]` for estimate[i]) and aligns each segment with
// `options.alignment`. Throws InvalidArgument when map_ids and the estimate differ in size or
// an id is negative; segments with too few matches are not an error.
SegmentedAteResult ComputeSegmentedAte(const Trajectory& ground_truth, const Trajectory& estimate,
                                       const std::vector<int>& map_ids,
                                       const Association& association, const AteOptions& options);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_SEGMENTS_H_
