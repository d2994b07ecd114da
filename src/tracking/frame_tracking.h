// The first tracking step of a frame (ORB-SLAM2 Tracking): the constant-velocity motion model
// with a projection search from the last frame, or, without a velocity or when that fails, BoW
// matching against the reference keyframe; each followed by motion-only BA and the outlier
// discard. Also the last-frame preparation: pose from its reference keyframe (so local BA
// corrections apply), replaced points, temporary visual-odometry points.
//
// Stateless functions; Frames belong to the tracking thread, keyframes and points lock
// themselves. The caller holds Map::update_mutex().
#ifndef DFSLAM_SRC_TRACKING_FRAME_TRACKING_H_
#define DFSLAM_SRC_TRACKING_FRAME_TRACKING_H_

#include <memory>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "tracking/pose_adapter.h"

namespace dfslam::tracking {

// Outcome of a motion-model or reference-keyframe step.
struct StepResult {
  bool ok = false;
  int matches = 0;  // search matches (before the pose BA)
  int mapped = 0;   // inliers with map observations after the pose BA and discard
  int remaining = 0;  // all inliers left after the discard (visual-odometry points included)
  std::vector<std::shared_ptr<MapPoint>> discarded;  // outliers dropped (see DiscardResult)
};

// Clears every keypoint's map-point association (and its outlier flag).
void ClearAssociations(Frame* frame);

// ORB-SLAM2's velocity: current cam_from_world * last world_from_cam (maps the last camera into
// the current one), and the pose it predicts for the next frame.
Rigid3d MotionVelocity(const Rigid3d& current_cam_from_world, const Rigid3d& last_cam_from_world);
Rigid3d PredictPose(const Rigid3d& velocity, const Rigid3d& last_cam_from_world);

// ORB-SLAM2 CheckReplacedInLastFrame: associations to points that were fused into another point
// move to the surviving point. Returns the number replaced.
int ReplaceFusedPoints(Frame* frame);

// ORB-SLAM2 UpdateLastFrame (pose part): the last frame's pose re-derived from its reference
// keyframe's current pose and the recorded relative pose (local BA may have moved the keyframe).
void UpdateLastFramePose(const std::shared_ptr<KeyFrame>& reference,
                         const Rigid3d& cam_from_reference, Frame* last);

// Temporary points of the last frame (ORB-SLAM2 UpdateLastFrame, visual-odometry part).
struct VisualOdometryPoints {
  // Never-added keyframe of a scratch map that observes the points, so they carry the last
  // frame's descriptor, normal and scale range as map points do.
  std::shared_ptr<KeyFrame> observer;
  std::vector<std::shared_ptr<MapPoint>> points;
  TemporaryPoints addresses;
};

// For a stereo / RGB-D last frame: a temporary point for each keypoint with depth that has no
// mapped point, walking the keypoints by increasing depth and stopping past close_depth once
// `min_points` keypoints with depth have been taken. Point ids come from `map` (the points are
// NOT added to it); the observer keyframe from `scratch_map`. Assigns the points to `last`.
VisualOdometryPoints CreateVisualOdometryPoints(Map* map, Map* scratch_map, double close_depth,
                                                int min_points, Frame* last);

// ORB-SLAM2 TrackWithMotionModel (UpdateLastFrame done by the caller): predicted pose, projection
// search from `last` (radius by sensor, doubled below motion_min_matches), pose BA, discard; ok
// when enough matches and at least steps.min_map_inliers mapped inliers.
StepResult TrackWithMotionModel(const TrackerOptions& options, const Frame& last,
                                const Rigid3d& velocity, const TemporaryPoints& temporaries,
                                Frame* current);

// ORB-SLAM2 TrackReferenceKeyFrame: BoW search against `reference` (BoW computed on `current`
// if needed), pose BA from the last frame's pose, discard.
StepResult TrackReferenceKeyFrame(const TrackerOptions& options, const KeyFrame& reference,
                                  const Frame& last, const Vocabulary& vocabulary,
                                  const TemporaryPoints& temporaries, Frame* current);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_FRAME_TRACKING_H_
