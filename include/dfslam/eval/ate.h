// Absolute trajectory error: associate by timestamp, align (SE3 / Sim3 / none), then the
// statistics of the distances between ground-truth and aligned estimated camera positions.
#ifndef DFSLAM_EVAL_ATE_H_
#define DFSLAM_EVAL_ATE_H_

#include <string>
#include <vector>

#include "dfslam/eval/alignment.h"
#include "dfslam/eval/association.h"
#include "dfslam/eval/statistics.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

// Evaluations need at least this many associated poses (Umeyama needs 3).
inline constexpr int kMinAssociatedPoses = 3;

struct AteOptions {
  // How estimated and ground-truth poses are paired.
  AssociationOptions association;
  // How the estimate's world frame is mapped onto the ground truth's.
  AlignmentType alignment = AlignmentType::kSE3;

  bool Check(std::string* why) const;
};

// The error of one associated pose.
struct PoseError {
  double timestamp = 0.0;  // ground-truth timestamp of the pair (s)
  int est_index = -1;
  int gt_index = -1;
  double error = 0.0;  // |gt position - aligned estimated position| (m)
};

struct AteResult {
  // Position errors after alignment (metres, in the ground truth's units).
  ErrorStatistics errors;
  int num_estimated = 0;            // poses in the estimate
  int num_ground_truth = 0;         // poses in the ground truth
  int num_matched = 0;              // associated pairs (= errors.count)
  int num_unmatched_estimates = 0;  // estimated poses without a ground-truth partner
  AlignmentType alignment = AlignmentType::kSE3;
  // x_gt = s R x_est + t; scale is 1 unless alignment is kSim3.
  Sim3d gt_world_from_est_world;
  Association association;
  // One entry per match, in time order (for error-over-time plots).
  std::vector<PoseError> per_pose;
};

// `ground_truth` must already describe the same frame as the estimate (camera, not body:
// see ApplyBodyFromCam). Throws InvalidArgument for invalid options, or when fewer than
// kMinAssociatedPoses poses associate (the message names the max difference, the offset and
// the time ranges of both trajectories, since wrong time units or offsets are the usual cause).
AteResult ComputeAte(const Trajectory& ground_truth, const Trajectory& estimate,
                     const AteOptions& options);

// The error of every match (in the order given) after mapping the estimate's positions by
// `gt_world_from_est_world`. ComputeAte's per_pose; also used per map by ComputeSegmentedAte.
std::vector<PoseError> ComputePoseErrors(const Trajectory& ground_truth, const Trajectory& estimate,
                                         const std::vector<PoseMatch>& matches,
                                         const Sim3d& gt_world_from_est_world);

// The message used for the error above; exposed so that callers can reuse the wording.
std::string DescribeAssociationFailure(const Trajectory& ground_truth, const Trajectory& estimate,
                                       const AssociationOptions& options, int num_matched);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_ATE_H_
