// The frame tracker (ORB-SLAM2 Tracking, minus image handling): given a Frame built by the System
// (keypoints, descriptors, depth / right coordinates), it initialises the map, estimates the
// frame's pose against the map and decides when to make a keyframe for local mapping.
//
//   Tracker tracker(&map, &vocabulary, &database, &local_mapper, options);
//   std::optional<Rigid3d> cam_from_world = tracker.Track(std::move(frame));
//
// One path for every sensor after Frame construction:
//   - initialisation: monocular by two-view reconstruction (dfslam/geometry/two_view.h) between a
//     reference frame and a later one, then a two-view BA and scale normalisation by the median
//     depth; stereo / RGB-D from the first frame with enough depth measurements;
//   - per frame: constant-velocity motion model with projection search (else, or when that fails,
//     reference-keyframe tracking by BoW), motion-only BA, then local-map tracking (local keyframes
//     and points, projection search, motion-only BA), lost below the inlier threshold;
//   - keyframe decision as ORB-SLAM2 (tracked-point ratio against the reference keyframe, close /
//     far points for stereo / RGB-D, local-mapping idle / busy, frame counters); stereo / RGB-D
//     keyframes also create map points from the closest depth measurements.
// When tracking is lost the map is kept and every following frame is relocalized against the
// active map (dfslam/tracking/relocalization.h); local-map tracking then needs
// min_inliers_after_relocalization inliers for fps frames and searches with a wider window for
// two frames (ORB-SLAM2). With multi_map (default) a tracker lost for longer than
// lost_seconds_before_new_map (a small monocular map: at once) starts a new map in the Map's
// multi-map store and initialises it, relocalizing meanwhile against every map (a success
// reactivates that map); the loop closer merges maps when it recognises a place of another map.
// Without multi_map a monocular map with few keyframes asks for a reset instead
// (reset_requested()), which the System carries out.
//
// Localization-only mode (SetLocalizationMode, ORB-SLAM2 mbOnlyTracking): no keyframes and no
// map points are made; stereo / RGB-D frames also use temporary visual-odometry points from the
// last frame; while fewer than steps.min_map_inliers map points are tracked ("visual odometry"),
// each frame tries both the motion model and a relocalization and prefers the relocalization.
// The caller stops local mapping meanwhile (System::ActivateLocalizationMode).
//
// Trajectory: for every frame the tracker records the reference keyframe and the pose relative to
// it (ORB-SLAM2 mlRelativeFramePoses), so later map corrections move the saved trajectory too.
//
// Thread safety: Track, Reset and the accessors are called from the tracking (caller's) thread
// only; the tracker talks to local mapping through LocalMapper's thread-safe methods and takes
// Map::update_mutex() while it reads/changes map structure.
#ifndef DFSLAM_TRACKING_TRACKER_H_
#define DFSLAM_TRACKING_TRACKER_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/two_view.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/match/searches.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/optim/pose_optimization.h"
#include "dfslam/tracking/relocalization.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

enum class TrackingState {
  kNoImagesYet,     // nothing received since construction or reset
  kNotInitialized,  // images received, no map yet
  kOk,              // tracking
  kLost,            // tracking lost; the map is kept, frames are relocalized
  // Monocular, lost against the map but with a pose from the rotation since the last frame with
  // one, camera centre held (RotationOnlyOptions); frames are relocalized as when lost.
  kRotationOnly,
};
const char* TrackingStateName(TrackingState state);

// Frame-to-map tracking steps (ORB-SLAM2 TrackWithMotionModel, TrackReferenceKeyFrame,
// UpdateLocalMap / SearchLocalPoints). Defaults are ORB-SLAM2's.
struct TrackingStepOptions {
  double motion_radius = 15.0;        // motion-model window, monocular and RGB-D (ORB-SLAM2: 15)
  double motion_radius_stereo = 7.0;  // motion-model window, stereo (ORB-SLAM2: 7)
  // Motion model: fewer matches than this retry with twice the radius, and fail after the retry
  // (ORB-SLAM2: 20).
  int motion_min_matches = 20;
  bool check_orientation = true;   // rotation histogram in the motion-model and BoW searches
  double reference_ratio = 0.7;    // BoW ratio of reference-keyframe tracking (ORB-SLAM2: 0.7)
  int reference_min_matches = 15;  // BoW matches needed by reference-keyframe tracking (15)
  // Inliers with map observations needed after the pose BA of either step (ORB-SLAM2: 10).
  int min_map_inliers = 10;
  // Stereo / RGB-D: give the last frame temporary "visual odometry" points from its closest
  // depth measurements before the motion-model search (never added to the map, dropped after
  // tracking). ORB-SLAM2 does this only in localisation-only mode, hence false.
  bool visual_odometry_points = false;
  int visual_odometry_min_points = 100;  // ... all closer than close_point_depth, >= this many
  int local_max_keyframes = 80;          // local keyframes: stop adding neighbours beyond this (80)
  int local_neighbours = 10;             // best covisibles looked at per local keyframe (10)
  double local_viewing_cos = 0.5;        // ProjectInFrustum viewing-angle limit (ORB-SLAM2: 0.5)
  LocalMapSearchOptions local_search;    // ratio 0.8, radius factor 1
  double local_radius_factor_rgbd = 3.0;  // radius factor for RGB-D (ORB-SLAM2: 3)
  // Radius factor for the relocalized frame and the one after it (ORB-SLAM2: 5).
  double local_radius_factor_relocalized = 5.0;
  bool Check(std::string* why) const;
};

// Keyframe decision (ORB-SLAM2 NeedNewKeyFrame / CreateNewKeyFrame). The maximum number of
// frames between keyframes is TrackerOptions::fps.
struct KeyFramePolicyOptions {
  int min_frames = 0;                      // ORB-SLAM2 mMinFrames
  double ref_ratio = 0.75;                 // tracked / reference-keyframe points (stereo, RGB-D)
  double ref_ratio_single_keyframe = 0.4;  // ... while the map has one keyframe
  double ref_ratio_mono = 0.9;             // ... monocular
  double weak_ratio = 0.25;                // c1c: stereo / RGB-D tracking is weak below this ratio
  int min_inliers = 15;                    // c2: more inliers than this are needed (15)
  int close_tracked_max = 100;   // "need close points": fewer tracked close points than this...
  int close_untracked_min = 70;  // ... and more untracked close ones than this (ORB-SLAM2)
  int max_queue = 3;             // busy mapper: stereo / RGB-D insert while the queue is below
  // Stereo / RGB-D keyframes make points for untracked depth measurements: all closer than
  // close_point_depth, and at least this many of the closest (ORB-SLAM2: 100).
  int min_new_points = 100;
  // Stereo / RGB-D: the ratio tests (c1c, c2) count only the inliers whose point has at least
  // nMinObs observations, the population the reference count uses (deviation from ORB-SLAM2,
  // which counts every mapped inlier there; docs/tracking.md "Keyframe decision"). false:
  // ORB-SLAM2's rule.
  bool ratio_counts_confirmed = true;
  // After a frame whose keyframe decision was due (a keyframe made, or refused because local
  // mapping was busy: ORB-SLAM2 then makes none for monocular or with a full queue), the next
  // Track call first waits up to this long (milliseconds), outside Map::update_mutex(), for the
  // mapper to be idle with nothing queued. 0 = ORB-SLAM2 (never wait). Only threaded mode can
  // wait; in deterministic mode the mapper is idle between frames. Measured in docs/mapping.md,
  // "Keyframes under a busy mapper".
  double busy_mapper_wait_ms = 0.0;
  bool Check(std::string* why) const;
};

// What the keyframe decision did, counted since the Tracker was made (System::stats, the
// examples' run summaries). A starved mapper shows as refused_busy and wait time.
struct KeyFrameCounters {
  int inserted = 0;               // keyframes handed to local mapping
  int refused_busy = 0;           // due if the mapper were idle (c2 met) but refused: it was busy
  int inserted_after_wait = 0;    // ... of `inserted`, made after waiting for a busy mapper
  int ba_interrupts = 0;          // InterruptBA requests (due while the mapper was busy)
  double wait_seconds = 0.0;      // total time the tracker waited for the mapper
  double max_wait_seconds = 0.0;  // longest single wait
};

// SearchForInitialization over every pyramid level (max_level large enough for any pyramid).
inline InitializationSearchOptions AllLevelsInitializationSearch() {
  InitializationSearchOptions options;
  options.max_level = 255;
  return options;
}

// TwoViewOptions of the monocular initialiser (see TrackerOptions::two_view).
inline TwoViewOptions TrackerTwoViewOptions() {
  TwoViewOptions options;
  options.h_selection_ratio = 0.50;
  options.h_inlier_fraction = 1.01;  // > 1: rule off
  options.rotation_check_support = 0.8;  // a rotating camera must not initialise on F
  return options;
}

// Rotation-only frames (addition; docs/tracking.md, "Rotation-only frames"): a monocular tracker
// that loses the map keeps a pose for up to max_seconds (frame timestamps) from the rotation
// between the last frame with a pose and the current one, with the camera centre held. The pose
// counts only when the rotation explains the keypoint matches of the two frames (chi-square gate
// on the reprojection error); meanwhile each frame is relocalized as usual and searched against
// the map from that pose, and tracking resumes as soon as the map confirms it (min_inliers).
// No keyframe is made from such a frame. max_seconds 0: ORB-SLAM2 (lost frames have no pose).
struct RotationOnlyOptions {
  double max_seconds = 1.0;
  double window = 40.0;          // search radius around the predicted position (pixels)
  double ratio = 0.8;            // nearest / second-nearest ratio test of that search
  int min_inliers = 60;          // matches the rotation must explain
  double min_inlier_ratio = 0.6;  // ... and this share of all matches
  double chi2 = 5.991;           // gate: squared error < chi2 * sigma2 (2 dof, 95%)
  int iterations = 200;          // two-point RANSAC samples
  uint64_t seed = 7;             // + frame index: each frame's RANSAC is reproducible
  bool Check(std::string* why) const;
};

struct TrackerOptions {
  SensorType sensor = SensorType::kMonocular;
  SearchThresholds thresholds;  // descriptor thresholds (Settings::Matcher())
  double fps = 30.0;            // Camera.fps: max frames between keyframes
  // Stereo / RGB-D: depth (metres) below which a measurement is "close"
  // (Settings::ClosePointDepth()).
  double close_point_depth = 0.0;
  // Inliers after local-map tracking below which the frame is lost (ORB-SLAM2: 30).
  int min_inliers = 30;
  // Stereo / RGB-D initialisation needs more keypoints with depth than this (ORB-SLAM2: 500).
  int min_stereo_init_points = 500;
  // Monocular initialisation: both frames need more keypoints than this (ORB-SLAM2: 100), and at
  // least this many initialisation matches (ORB-SLAM2: 100).
  int min_mono_init_keypoints = 100;
  int min_mono_init_matches = 100;
  // Monocular two-view reconstruction. Model selection as ORB-SLAM3 (homography when
  // S_H / (S_H + S_F) > 0.50; ORB-SLAM2: 0.40) and without the "H explains 80% of F's inliers"
  // rule: on the rendered rooms both picked the homography for non-planar views, whose two-fold
  // ambiguity then delayed initialisation to frame 40-44 (docs/tracking.md).
  TwoViewOptions two_view = TrackerTwoViewOptions();
  PoseOptimizationOptions pose;  // motion-only BA
  // Additions (session 2): defaults are ORB-SLAM2's.
  // Monocular initialisation matches (window 100, ratio 0.9). Unlike ORB-SLAM2 (level 0 only),
  // keypoints of every pyramid level take part, each within its own level: on rendered sequences
  // level 0 alone gives < 100 matches per pair and initialisation never builds parallax
  // (docs/tracking.md, "Monocular initialisation").
  InitializationSearchOptions init_search = AllLevelsInitializationSearch();
  // Monocular: after the two-view BA the map needs at least this many points (ORB-SLAM2: 100).
  int min_mono_init_points = 100;
  // Monocular: the map is made only after the same reference frame reconstructs on this many
  // consecutive frames (1 = ORB-SLAM2), with unit translations at most
  // mono_init_max_direction_change_deg apart from one frame to the next; the later pair (more
  // parallax) makes the map. On real hand-held footage single pairs pass every two-view check
  // with a wrong motion (docs/tracking.md, "Monocular initialisation on real footage").
  int mono_init_confirmations = 2;
  double mono_init_max_direction_change_deg = 30.0;
  BundleAdjustmentOptions init_ba = TwoViewBundleAdjustmentOptions();  // monocular two-view BA
  // Inliers needed after local-map tracking within fps frames of a relocalization (ORB-SLAM2:
  // 50).
  int min_inliers_after_relocalization = 50;
  RelocalizationOptions relocalization;  // issue 7; defaults are ORB-SLAM2's
  // Monocular: lost with at most this many keyframes in the active map: that map is given up at
  // once (multi_map: a new map starts; else a reset is requested, ORB-SLAM2: 5).
  int reset_max_keyframes = 5;
  // Multi-map store (ORB-SLAM3's atlas; Map::StartNewMap): a tracker lost for more than
  // lost_seconds_before_new_map (frame timestamps) without relocalizing in its map gives that map
  // up (it stays, inactive) and initialises a new one (monocular: two-view; stereo / RGB-D: the
  // next frame with depth). Until the new map exists every frame is also relocalized against
  // all maps, so that coming back to a mapped place reactivates that map. false: ORB-SLAM2
  // (relocalize forever; a small monocular map is reset, the trajectory with it).
  bool multi_map = true;
  double lost_seconds_before_new_map = 1.0;
  RotationOnlyOptions rotation_only;  // monocular only
  TrackingStepOptions steps;
  KeyFramePolicyOptions keyframes;
  bool Check(std::string* why) const;
};

// What the tracker knows about one frame, for the trajectory.
struct FrameRecord {
  uint64_t frame_index = 0;  // Frame::index() (addition)
  double timestamp = 0.0;
  std::shared_ptr<KeyFrame> reference;  // null when the frame was not tracked
  Rigid3d cam_from_reference;           // frame pose relative to its reference keyframe
  double reference_scale = 1.0;         // reference->map_scale() when recorded (map merges)
  TrackingState state = TrackingState::kNotInitialized;
};

// The live keyframe a record's pose hangs on: its reference, or, when that was culled, the first
// live keyframe up its parent chain (a culled keyframe keeps its parent and cam_from_parent, as
// in ORB-SLAM2). *cam_from_keyframe is the record's pose relative to it, composed along the
// chain, not yet corrected for map merges (the caller scales by map_scale / reference_scale).
// Null for a record without reference or not in state kOk. A culled keyframe without a parent
// ends the walk there (*reached_live false); it cannot happen in a map (the root is never culled).
std::shared_ptr<KeyFrame> WalkToLiveReference(const FrameRecord& record,
                                              Rigid3d* cam_from_keyframe,
                                              bool* reached_live = nullptr);

// Moves a record whose reference was culled onto WalkToLiveReference's keyframe, with the
// relative pose composed there, so that the culled keyframe is no longer held by the record.
// The record's pose (and so the trajectory) is unchanged, bit for bit: later walks compose the
// same products in the same order. Returns true when the record was moved. The Tracker does this
// for its older records every 64 frames; without it every keyframe ever culled stayed in memory.
bool ReanchorOnLiveAncestor(FrameRecord* record);

class Tracker {
 public:
  // All pointers must outlive the tracker; `database` may be null (then it is not fed).
  // Throws SettingsError for invalid options.
  Tracker(Map* map, const Vocabulary* vocabulary, KeyFrameDatabase* database,
          LocalMapper* local_mapper, const TrackerOptions& options);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Tracks one frame (its index and timestamp are the caller's). Returns cam_from_world when the
  // frame ends in kOk.
  std::optional<Rigid3d> Track(Frame frame);

  TrackingState state() const;
  // True after a Track call that found the map unusable (e.g. monocular lost with <= 5
  // keyframes): the System then resets map, mapper and tracker.
  bool reset_requested() const;
  // Forgets the tracker's own state (last frame, motion model, records, initialiser). The System
  // clears the map, the database and local mapping around it.
  void Reset();

  // Localization-only mode (see the header comment); takes effect from the next Track call.
  // The caller stops local mapping while it is on (System::ActivateLocalizationMode does).
  void SetLocalizationMode(bool on);
  bool localization_mode() const;
  // Localization mode: the last frame tracked fewer than steps.min_map_inliers map points and
  // relied on visual-odometry points (ORB-SLAM2 mbVO); false otherwise.
  bool visual_odometry() const;
  // True when the last Track call relocalized the frame and ended in kOk.
  bool relocalized() const;
  // Why the tracker has no map yet (kNotInitialized): the last initialisation attempt's result
  // with its numbers and the setting that decides it; "" once a map exists.
  std::string InitializationDiagnosis() const;
  // Successful relocalizations since construction or Reset.
  int num_relocalizations() const;
  // Keyframe decision counters since construction (not cleared by Reset); any thread.
  KeyFrameCounters keyframe_counters() const;
  // Map persistence (System::LoadMap): after a saved map was loaded into the (empty) map,
  // forgets every earlier frame (as Reset) and starts lost, so the next frames relocalize
  // against the loaded map instead of initialising a new one.
  void StartLostOnLoadedMap();

  const std::vector<FrameRecord>& frame_records() const;
  // The last frame processed (with its pose and matched points), for tests and viewers.
  const std::optional<Frame>& last_frame() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfslam

#endif  // DFSLAM_TRACKING_TRACKER_H_
