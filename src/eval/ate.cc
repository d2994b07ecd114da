#include "dfslam/eval/ate.h"

#include <algorithm>
#include <iomanip>
#include <sstream>

#include "dfslam/util/error.h"

namespace dfslam::eval {
namespace {

void DescribeTimeRange(std::ostream& out, const Trajectory& trajectory) {
  if (trajectory.empty()) {
    out << "no poses";
    return;
  }
  auto [lo, hi] = std::minmax_element(
      trajectory.begin(), trajectory.end(),
      [](const TimedPose& a, const TimedPose& b) { return a.timestamp < b.timestamp; });
  out << trajectory.size() << " poses, t in [" << lo->timestamp << ", " << hi->timestamp << "] s";
}

}  // namespace

bool AteOptions::Check(std::string* why) const { return association.Check(why); }

std::string DescribeAssociationFailure(const Trajectory& ground_truth, const Trajectory& estimate,
                                       const AssociationOptions& options, int num_matched) {
  std::ostringstream msg;
  msg << std::setprecision(15);
  msg << "only " << num_matched << " estimated pose(s) associate with the ground truth (need "
      << kMinAssociatedPoses << ") with max difference " << options.max_difference
      << " s and time offset " << options.time_offset << " s; estimate: ";
  DescribeTimeRange(msg, estimate);
  msg << "; ground truth: ";
  DescribeTimeRange(msg, ground_truth);
  msg << ". Check the time units (seconds vs nanoseconds), the time offset and that both files "
         "are of the same sequence";
  return msg.str();
}

std::vector<PoseError> ComputePoseErrors(const Trajectory& ground_truth, const Trajectory& estimate,
                                         const std::vector<PoseMatch>& matches,
                                         const Sim3d& gt_world_from_est_world) {
  std::vector<PoseError> per_pose;
  per_pose.reserve(matches.size());
  for (const PoseMatch& m : matches) {
    const Eigen::Vector3d aligned =
        gt_world_from_est_world * estimate[m.est_index].world_from_cam.translation;
    const double error = (ground_truth[m.gt_index].world_from_cam.translation - aligned).norm();
    per_pose.push_back({ground_truth[m.gt_index].timestamp, m.est_index, m.gt_index, error});
  }
  return per_pose;
}

AteResult ComputeAte(const Trajectory& ground_truth, const Trajectory& estimate,
                     const AteOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("ATE options: " + why);

  AteResult result;
  result.num_estimated = static_cast<int>(estimate.size());
  result.num_ground_truth = static_cast<int>(ground_truth.size());
  result.alignment = options.alignment;
  result.association = AssociateByTimestamp(estimate, ground_truth, options.association);
  const int n = static_cast<int>(result.association.matches.size());
  if (n < kMinAssociatedPoses) {
    throw InvalidArgument(
        DescribeAssociationFailure(ground_truth, estimate, options.association, n));
  }
  result.num_matched = n;
  result.num_unmatched_estimates = result.association.num_unmatched_estimates;
  result.gt_world_from_est_world =
      AlignTrajectories(ground_truth, estimate, result.association, options.alignment);

  result.per_pose = ComputePoseErrors(ground_truth, estimate, result.association.matches,
                                      result.gt_world_from_est_world);
  std::vector<double> errors;
  errors.reserve(n);
  for (const PoseError& e : result.per_pose) errors.push_back(e.error);
  result.errors = ComputeErrorStatistics(errors);
  return result;
}

}  // namespace dfslam::eval
