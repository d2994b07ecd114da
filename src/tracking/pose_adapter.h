// Motion-only BA of one Frame: its associations become PoseObservations for OptimizePose
// (dfslam/optim/pose_optimization.h), and the refined pose and the outlier classification go
// back into the Frame. Plus the outlier discard that the tracking steps share.
//
// Stateless; the Frame belongs to the caller's (tracking) thread, map points lock themselves.
#ifndef DFSLAM_SRC_TRACKING_POSE_ADAPTER_H_
#define DFSLAM_SRC_TRACKING_POSE_ADAPTER_H_

#include <memory>
#include <unordered_set>
#include <vector>

#include "dfslam/map/frame.h"
#include "dfslam/map/map_point.h"
#include "dfslam/optim/pose_optimization.h"
#include "dfslam/optim/types.h"

namespace dfslam::tracking {

// Points that are not part of the map (temporary visual-odometry points); compared by address.
using TemporaryPoints = std::unordered_set<const MapPoint*>;

// True when `point` belongs to the map: observed by some keyframe and not temporary
// (ORB-SLAM2's Observations() > 0 test, which its temporary points fail by having none).
bool IsMapped(const MapPoint& point, const TemporaryPoints& temporaries);

// One PoseObservation per keypoint with an associated map point (undistorted pixel, right x for
// keypoints with depth, octave, the point's current position); `indices` (optional) receives
// the keypoint index of each.
std::vector<PoseObservation> MakePoseObservations(const Frame& frame, std::vector<int>* indices);

// Refines frame->cam_from_world() (which must be set) from its associations and writes every
// association's outlier flag. With too few correspondences the pose is left alone and every
// flag is cleared (OptimizePose's contract). Returns OptimizePose's result.
PoseOptimizationResult OptimizeFramePose(const PoseOptimizationOptions& options, Frame* frame);

struct DiscardResult {
  int remaining = 0;         // associations left (all inliers)
  int remaining_mapped = 0;  // ... whose point IsMapped
  // The points dropped, so the local-map search does not try them again (ORB-SLAM2 sets their
  // mnLastFrameSeen to the current frame).
  std::vector<std::shared_ptr<MapPoint>> discarded;
};

// Clears every association flagged outlier (ORB-SLAM2's "discard outliers" after a pose BA).
DiscardResult DiscardOutliers(const TemporaryPoints& temporaries, Frame* frame);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_POSE_ADAPTER_H_
