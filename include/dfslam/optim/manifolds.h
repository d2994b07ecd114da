// Parameter-block layouts and Ceres 2.1 manifolds for poses and similarities.
//
// Rigid pose block (7 doubles): [qx qy qz qw tx ty tz] — an Eigen quaternion (coefficient order
// x, y, z, w) and a translation, for a transform b_from_a (x_b = R x_a + t). Manifold:
// EigenQuaternionManifold x EuclideanManifold<3> (tangent size 6).
//
// Sim3 block (8 doubles): [qx qy qz qw tx ty tz log_scale] for x_b = exp(log_scale) R x_a + t.
// The log-scale keeps the scale positive and makes scale errors symmetric. Manifold:
// EigenQuaternionManifold x EuclideanManifold<3> x (EuclideanManifold<1> or, with the scale
// fixed, a zero-dimensional SubsetManifold) — tangent size 7, or 6 with fixed scale.
#ifndef DFSLAM_OPTIM_MANIFOLDS_H_
#define DFSLAM_OPTIM_MANIFOLDS_H_

#include <ceres/manifold.h>

#include <array>
#include <memory>

#include "dfslam/geometry/rigid3.h"

namespace dfslam {

inline constexpr int kPoseBlockSize = 7;
inline constexpr int kSim3BlockSize = 8;

using PoseBlock = std::array<double, kPoseBlockSize>;
using Sim3Block = std::array<double, kSim3BlockSize>;

PoseBlock ToPoseBlock(const Rigid3d& b_from_a);
Rigid3d FromPoseBlock(const double* block);
Sim3Block ToSim3Block(const Sim3d& b_from_a);
Sim3d FromSim3Block(const double* block);

// The manifold of a PoseBlock.
std::unique_ptr<ceres::Manifold> NewPoseManifold();
// The manifold of a Sim3Block; with `fix_scale` the log-scale entry is held constant.
std::unique_ptr<ceres::Manifold> NewSim3Manifold(bool fix_scale);

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_MANIFOLDS_H_
