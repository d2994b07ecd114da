// Timestamp association between an estimated and a ground-truth trajectory, as TUM's
// associate.py does it: every pair within the tolerance is a candidate, and pairs are taken
// greedily by increasing |dt| so that each pose is used at most once.
#ifndef DFSLAM_EVAL_ASSOCIATION_H_
#define DFSLAM_EVAL_ASSOCIATION_H_

#include <string>
#include <vector>

#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

struct AssociationOptions {
  // Largest accepted |t_gt - (t_est + time_offset)| in seconds (20 ms suits 30 Hz cameras).
  double max_difference = 0.02;
  // Added to every estimated timestamp before matching (seconds).
  double time_offset = 0.0;

  bool Check(std::string* why) const;
};

// One matched pair: indices into the estimate and into the ground truth.
struct PoseMatch {
  int est_index = -1;
  int gt_index = -1;
};

struct Association {
  // Sorted by increasing estimated timestamp; one-to-one.
  std::vector<PoseMatch> matches;
  // Estimated poses that found no ground truth within max_difference.
  int num_unmatched_estimates = 0;
  // Ground-truth poses used by no match (usually many: ground truth is often sampled faster).
  int num_unmatched_ground_truth = 0;
};

// Associates the two trajectories (in any timestamp order). Never throws: an empty result is a
// valid answer here; the evaluation functions decide how few matches are too few.
Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 const AssociationOptions& options);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_ASSOCIATION_H_
