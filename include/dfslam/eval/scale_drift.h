// Scale drift of a monocular run: the Sim3 alignment scale of the first and of the last third of
// the matched trajectory, each third aligned on its own, and their change per 100 m of
// ground-truth path (definition in docs/evaluation.md, "Scale drift").
#ifndef DFSLAM_EVAL_SCALE_DRIFT_H_
#define DFSLAM_EVAL_SCALE_DRIFT_H_

#include <limits>
#include <string>
#include <vector>

#include "dfslam/eval/association.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

struct ScaleDriftResult {
  // False when a third cannot be aligned; `reason` then says why and every number that needs
  // both thirds is NaN (null in JSON, n/a in the table).
  bool valid = false;
  std::string reason;     // empty when valid
  int first_matched = 0;  // matches whose ground-truth path length from the start is <= L/3
  int last_matched = 0;   // matches whose ground-truth path length from the start is >= 2L/3
  // Sim3 scales s of x_gt = s R x_est + t fitted to each third (same convention as the whole
  // run's alignment scale: s > 1 means the estimate is too small).
  double first_scale = std::numeric_limits<double>::quiet_NaN();
  double last_scale = std::numeric_limits<double>::quiet_NaN();
  double ratio = std::numeric_limits<double>::quiet_NaN();  // last_scale / first_scale
  // Ground-truth path length between the centres of the two thirds, 2L/3 (metres); finite
  // whenever there are matches, also when `valid` is false.
  double path_m = std::numeric_limits<double>::quiet_NaN();
  // (ratio - 1) * 100 / (path_m / 100 m): percent of scale change per 100 m of path.
  double percent_per_100m = std::numeric_limits<double>::quiet_NaN();
};

// Scale drift over `matches` (pairs of indices into `estimate` and `ground_truth`, in time
// order, as AssociateByTimestamp returns them). L is the length of the polyline through the
// matched ground-truth positions in that order. Never throws for unusable input: too few
// matches in a third, a ground truth that does not move, or coinciding estimated positions in a
// third give valid == false with the reason.
ScaleDriftResult ComputeScaleDrift(const Trajectory& ground_truth, const Trajectory& estimate,
                                   const std::vector<PoseMatch>& matches);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_SCALE_DRIFT_H_
