// Relative pose error as TUM's evaluate_rpe defines it: for associated pairs i and j = i + delta,
//   E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)
// with Q the ground truth and P the estimate (world_from_cam); the translation error is |t(E)|
// and the rotation error the angle of R(E). RPE does not depend on the estimate's world frame,
// only on its scale, which Sim3 evaluation applies to the estimated relative translations.
#ifndef DFSLAM_EVAL_RPE_H_
#define DFSLAM_EVAL_RPE_H_

#include <optional>
#include <string>

#include "dfslam/eval/association.h"
#include "dfslam/eval/statistics.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

enum class RpeUnit {
  kFrames,  // j is the estimated frame `delta` frames after i (skipped when it has no match)
  kMeters,  // j is the first match after i whose ground-truth path length from i is >= delta
};

// "frames", "m".
std::string RpeUnitName(RpeUnit unit);
// Accepts "frames"/"frame"/"f" and "m"/"meters"/"metres"; nullopt otherwise.
std::optional<RpeUnit> ParseRpeUnit(const std::string& name);

struct RpeOptions {
  // Step between the two poses of a pair: a whole number of frames (>= 1) or metres (> 0).
  double delta = 1.0;
  // Unit of `delta`.
  RpeUnit unit = RpeUnit::kFrames;

  bool Check(std::string* why) const;
};

struct RpeResult {
  RpeOptions options;
  int num_pairs = 0;             // pose pairs that contributed (= both counts below)
  ErrorStatistics translation;   // metres
  ErrorStatistics rotation_deg;  // degrees
};

// RPE over the matches of `association` (from AssociateByTimestamp(estimate, ground_truth)).
// `estimate_scale` multiplies the estimated relative translations (the Sim3 alignment scale;
// 1 otherwise). Zero pairs (delta longer than the trajectory) is not an error: num_pairs == 0 and
// the statistics are NaN. Throws InvalidArgument for invalid options.
RpeResult ComputeRpe(const Trajectory& ground_truth, const Trajectory& estimate,
                     const Association& association, const RpeOptions& options,
                     double estimate_scale = 1.0);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_RPE_H_
