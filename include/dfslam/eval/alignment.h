// Aligning an estimated trajectory to the ground truth: Umeyama's closed-form least squares
// (SE3, or Sim3 with scale for monocular runs), or no alignment at all.
#ifndef DFSLAM_EVAL_ALIGNMENT_H_
#define DFSLAM_EVAL_ALIGNMENT_H_

#include <Eigen/Core>
#include <optional>
#include <string>

#include "dfslam/eval/association.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

enum class AlignmentType {
  kNone,  // compare in the estimate's own world frame (it must already be the ground truth's)
  kSE3,   // rotation + translation: stereo, RGB-D, or anything with metric scale
  kSim3,  // rotation + translation + scale: monocular runs
};

// "none", "se3", "sim3".
std::string AlignmentTypeName(AlignmentType type);
// Accepts the names above in any letter case; nullopt otherwise.
std::optional<AlignmentType> ParseAlignmentType(const std::string& name);

// Least-squares dst_from_src minimising sum |dst_i - (s R src_i + t)|^2 (Umeyama 1991), with
// s = 1 unless `with_scale`. R is always a proper rotation (the reflection that the plain SVD
// solution gives for planar or noisy point sets is corrected). Throws InvalidArgument for fewer
// than 3 points, mismatched sizes, or (with scale) source points that all coincide.
Sim3d UmeyamaAlignment(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale);

// The transform gt_world_from_est_world for the given matches (positions of the camera
// centres). kNone returns the identity. Throws InvalidArgument for fewer than 3 matches.
Sim3d AlignTrajectories(const Trajectory& ground_truth, const Trajectory& estimate,
                        const Association& association, AlignmentType type);

// Every pose of `trajectory` mapped by `new_world_from_old_world` (positions get the scale,
// orientations only the rotation).
Trajectory TransformTrajectory(const Trajectory& trajectory, const Sim3d& new_world_from_old_world);

// gt world_from_cam = gt world_from_body * body_from_cam for every pose (e.g. EuRoC's
// ground truth of the IMU body mapped to cam0 with cam0's T_BS).
Trajectory ApplyBodyFromCam(const Trajectory& world_from_body, const Rigid3d& body_from_cam);

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_ALIGNMENT_H_
