// When to make a keyframe and how (ORB-SLAM2 NeedNewKeyFrame / CreateNewKeyFrame).
//
// DecideKeyFrame is a pure function of counts and flags (KeyFrameInputs), so tests can walk its
// conditions directly; GatherKeyFrameInputs collects them from the frame, map and mapper.
// CreateKeyFrame makes the keyframe (and, for stereo / RGB-D, the new close points) but does not
// hand it to local mapping. The caller holds Map::update_mutex().
#ifndef DFSLAM_SRC_TRACKING_KEYFRAME_POLICY_H_
#define DFSLAM_SRC_TRACKING_KEYFRAME_POLICY_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::tracking {

struct KeyFrameInputs {
  SensorType sensor = SensorType::kMonocular;
  int max_frames = 30;               // fps: frames after which a keyframe is due (c1a)
  uint64_t frame_index = 0;          // current frame
  uint64_t last_keyframe_index = 0;  // frame that made the last keyframe
  std::optional<uint64_t> last_relocalization_index;  // none yet (issue 7)
  int keyframes_in_map = 0;
  int tracked_inliers = 0;       // mapped inliers of local-map tracking (mnMatchesInliers)
  // ... of which the points with >= nMinObs observations (ratio_counts_confirmed); < 0: not
  // counted, the ratio tests use tracked_inliers
  int tracked_confirmed = -1;
  int reference_tracked = 0;     // reference keyframe points with >= nMinObs observations
  int tracked_close = 0;         // keypoints with depth < close_point_depth and an inlier point
  int untracked_close = 0;       // ... without one
  bool mapping_stopped = false;  // local mapping stopped or asked to stop (loop closing)
  bool mapping_accepts = true;   // LocalMapper::AcceptKeyFrames (idle)
  size_t mapping_queue = 0;      // LocalMapper::KeyFramesInQueue
};

struct KeyFrameDecision {
  // A keyframe would be made if local mapping were idle: (c1a or min_frames passed or c1c) and
  // c2. due && !insert = refused because the mapper is busy (KeyFrameCounters::refused_busy).
  bool due = false;
  bool insert = false;
  bool interrupt_ba = false;  // ask local mapping to abort its BA (busy mapper, conditions met)
};

// ORB-SLAM2 NeedNewKeyFrame on the gathered counts.
KeyFrameDecision DecideKeyFrame(const KeyFramePolicyOptions& options, const KeyFrameInputs& inputs);

// After a keyframe was due but refused because the mapper was busy, the tracker calls this
// before its next frame (outside Map::update_mutex(), which the mapper's BA write-back needs):
// waits up to options.busy_mapper_wait_ms for `mapper` to accept keyframes. Returns the seconds
// waited (0 when the option is 0, or in deterministic mode).
double WaitForIdleMapper(const KeyFramePolicyOptions& options, const LocalMapper& mapper);

// nMinObs of ORB-SLAM2: points of the reference keyframe count when observed this often.
int ReferenceMinObservations(int keyframes_in_map);

// The frame's inliers (not flagged outlier) whose point is live and has >= min_observations
// observations (ORB-SLAM2 Observations(): a stereo / RGB-D observation counts 2).
int CountConfirmedInliers(const Frame& frame, int min_observations);

// Counts the frame's keypoints with depth in (0, close_depth) with / without an inlier point.
void CountClosePoints(const Frame& frame, double close_depth, int* tracked, int* untracked);

// Everything DecideKeyFrame needs except the frame counters (filled by the caller).
KeyFrameInputs GatherKeyFrameInputs(const TrackerOptions& options, const Frame& frame,
                                    const KeyFrame& reference, int tracked_inliers, const Map& map,
                                    const LocalMapper& mapper);

// ORB-SLAM2 CreateNewKeyFrame minus the hand-over: computes the frame's BoW, makes the keyframe
// (not added to the map: local mapping does that) and, for stereo / RGB-D, walks the keypoints
// with depth nearest first, giving each one without a mapped point a new point (observed by
// the keyframe, added to the map, set in the frame), until past close_depth with more than
// min_new_points keypoints taken. *num_new_points (optional) receives the number created.
std::shared_ptr<KeyFrame> CreateKeyFrame(const TrackerOptions& options,
                                         const Vocabulary& vocabulary, Map* map, Frame* frame,
                                         int* num_new_points);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_KEYFRAME_POLICY_H_
