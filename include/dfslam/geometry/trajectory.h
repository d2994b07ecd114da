// A camera trajectory as plain data, shared by io (file formats), eval (ATE/RPE), synth
// (ground truth) and the system (saved estimates).
#ifndef DFSLAM_GEOMETRY_TRAJECTORY_H_
#define DFSLAM_GEOMETRY_TRAJECTORY_H_

#include <vector>

#include "dfslam/geometry/rigid3.h"

namespace dfslam {

// One pose of a trajectory: the pose of the camera (or body) frame in the world frame.
struct TimedPose {
  double timestamp = 0.0;  // seconds
  Rigid3d world_from_cam;
};

// Ordered by timestamp (readers enforce strictly increasing timestamps).
using Trajectory = std::vector<TimedPose>;

}  // namespace dfslam

#endif  // DFSLAM_GEOMETRY_TRAJECTORY_H_
