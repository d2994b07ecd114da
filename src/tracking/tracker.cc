// The Tracker shell: per-frame state (last frame, velocity, reference keyframe, records,
// monocular initialiser) around the stateless steps of this directory.
#include "dfslam/tracking/tracker.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <utility>

#include "dfslam/map/map_point.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "tracking/frame_tracking.h"
#include "tracking/keyframe_policy.h"
#include "tracking/local_map.h"
#include "tracking/mono_initializer.h"
#include "tracking/pose_adapter.h"
#include "tracking/rotation_only.h"
#include "tracking/stereo_initializer.h"

namespace dfslam {

using tracking::TemporaryPoints;

struct Tracker::Impl {
  Map* map = nullptr;
  const Vocabulary* vocabulary = nullptr;
  KeyFrameDatabase* database = nullptr;
  LocalMapper* mapper = nullptr;
  TrackerOptions options;

  TrackingState state = TrackingState::kNoImagesYet;
  bool reset_requested = false;
  std::optional<Frame> last_frame;
  std::optional<Rigid3d> velocity;      // last camera -> current camera (ORB-SLAM2 mVelocity)
  std::shared_ptr<KeyFrame> reference;  // ORB-SLAM2 mpReferenceKF
  uint64_t last_keyframe_index = 0;     // frame index of the last keyframe (mnLastKeyFrameId)
  std::optional<uint64_t> last_relocalization_index;  // ORB-SLAM2 mnLastRelocFrameId
  bool localization_mode = false;  // ORB-SLAM2 mbOnlyTracking
  bool visual_odometry = false;    // ORB-SLAM2 mbVO: few map points tracked in localization mode
  bool relocalized = false;        // the last Track call relocalized (and ended in kOk)
  std::atomic<int> num_relocalizations{0};
  mutable std::mutex counters_mutex;  // guards keyframe_counters (read from any thread)
  KeyFrameCounters keyframe_counters;
  // The last frame's keyframe decision was due (inserted or refused); this frame waited for the
  // mapper (KeyFramePolicyOptions::busy_mapper_wait_ms).
  bool wait_before_next = false;
  bool waited_for_mapper = false;
  std::vector<FrameRecord> records;
  tracking::MonoInitializerState mono;
  // Multi-map store: timestamp of the first frame of the current loss, and whether the map was
  // given up (the next initialisation starts a new map; meanwhile every map is relocalized).
  std::optional<double> lost_since;
  bool awaiting_new_map = false;
  std::string init_diagnosis;  // InitializationDiagnosis()
  Map scratch_map;  // issues the never-added observer keyframes of temporary points
  tracking::VisualOdometryPoints temporaries;
  // Rotation-only frames (RotationOnlyOptions): the last frame tracked against the map before
  // the loss (its points are searched again from each rotation-only pose), the rotation from the
  // frame before the last one with a pose to that one (the prediction), and this frame's
  // rotation-only pose once estimated.
  std::optional<Frame> anchor;
  std::optional<Eigen::Quaterniond> rotation_step;
  std::optional<Rigid3d> rotation_pose;
  bool resuming = false;  // this frame's map search started from its rotation-only pose

  void Initialize(Frame* frame);
  void AdoptNewMap(const std::vector<std::shared_ptr<KeyFrame>>& keyframes);
  void TrackRecovering(Frame* frame);
  void TrackWithMap(Frame* frame);
  void FinishTrackingStep(bool was_ok, bool ok, bool relocalized_now,
                          const std::vector<std::shared_ptr<MapPoint>>& discarded, Frame* frame);
  void HandleLost(const Frame& frame);
  bool LastFrameHasPose() const;
  bool RotationOnlyAllowed(const Frame& frame) const;
  bool EstimateRotationPose(Frame* frame);
  bool ResumeFromRotation(Frame* frame, std::vector<std::shared_ptr<MapPoint>>* discarded);
  void UpdateRotationStep(const Frame& frame);
  void GiveUpMap(const Frame& frame);
  bool TrackFirstStep(Frame* frame, std::vector<std::shared_ptr<MapPoint>>* discarded);
  void PrepareLastFrame(bool visual_odometry_points);
  // only_map_id: -1 relocalizes against every map; a success makes the keyframe's map active.
  bool Relocalize(Frame* frame, int only_map_id);
  bool TrackLocalizationOnly(Frame* frame, std::vector<std::shared_ptr<MapPoint>>* discarded,
                             bool* relocalized_now);
  bool TrackLocalMapStep(bool relocalized_now,
                         const std::vector<std::shared_ptr<MapPoint>>& discarded, Frame* frame,
                         int* inliers);
  void HandOver(const std::shared_ptr<KeyFrame>& keyframe);
  void StartTracking(const std::shared_ptr<KeyFrame>& keyframe, Frame* frame);
  void DropTemporaries(Frame* frame);
  void MaybeInsertKeyFrame(int inliers, Frame* frame);
  void AddKeyFrameCounters(const KeyFrameCounters& delta);
  void WaitForMapperIfDue();
  int MinInliers(uint64_t frame_index) const;
  void Record(const Frame& frame);
  void ReanchorCulledReferences();
  static constexpr size_t kReanchorEvery = 64;  // frames between re-anchoring passes
};

Tracker::Tracker(Map* map, const Vocabulary* vocabulary, KeyFrameDatabase* database,
                 LocalMapper* local_mapper, const TrackerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  CHECK(map != nullptr);
  CHECK(vocabulary != nullptr);
  CHECK(local_mapper != nullptr);
  std::string why;
  if (!options.Check(&why)) throw SettingsError(DescribeProblem("", "TrackerOptions", why));
  impl_->map = map;
  impl_->vocabulary = vocabulary;
  impl_->database = database;
  impl_->mapper = local_mapper;
  impl_->options = options;
}

Tracker::~Tracker() = default;

std::optional<Rigid3d> Tracker::Track(Frame frame) {
  Impl& s = *impl_;
  CHECK(frame.sensor() == s.options.sensor)
      << "frame " << frame.index() << " is " << SensorTypeName(frame.sensor()) << ", the tracker "
      << SensorTypeName(s.options.sensor);
  CHECK(frame.features().descriptor_type() == s.options.thresholds.type)
      << "frame " << frame.index() << " has "
      << DescriptorTypeName(frame.features().descriptor_type())
      << " descriptors, the thresholds are for " << DescriptorTypeName(s.options.thresholds.type);
  s.reset_requested = false;
  s.relocalized = false;
  if (s.state == TrackingState::kNoImagesYet) s.state = TrackingState::kNotInitialized;
  s.WaitForMapperIfDue();  // outside the map lock: the mapper's BA write-back needs it
  {
    std::lock_guard<std::mutex> lock(s.map->update_mutex());
    if (s.state == TrackingState::kNotInitialized && s.awaiting_new_map) {
      s.TrackRecovering(&frame);
    } else if (s.state == TrackingState::kNotInitialized) {
      s.Initialize(&frame);
    } else {
      s.TrackWithMap(&frame);
    }
  }
  s.UpdateRotationStep(frame);
  s.Record(frame);
  s.last_frame = std::move(frame);
  if (s.state != TrackingState::kOk && s.state != TrackingState::kRotationOnly) {
    return std::nullopt;
  }
  return s.last_frame->cam_from_world();
}

void Tracker::Impl::Initialize(Frame* frame) {
  if (options.sensor != SensorType::kMonocular) {
    const int measurements = tracking::CountDepthMeasurements(*frame);
    std::shared_ptr<KeyFrame> keyframe =
        tracking::InitializeFromDepth(options.min_stereo_init_points, *vocabulary, map, frame);
    if (keyframe == nullptr) {
      init_diagnosis = "the initialisation needs more than " +
                       std::to_string(options.min_stereo_init_points) +
                       " keypoints with depth in one frame; the last frame had " +
                       std::to_string(measurements) + " (of " + std::to_string(frame->size()) +
                       " keypoints): raise ORBextractor.nFeatures, or check the depth / stereo "
                       "input and ThDepth";
      return;
    }
    init_diagnosis.clear();
    AdoptNewMap({keyframe});
    HandOver(keyframe);
    StartTracking(keyframe, frame);
    return;
  }
  const tracking::MonoInitResult result =
      tracking::StepMonocularInitialization(options, *vocabulary, &mono, map, frame);
  VLOG(1) << "frame " << frame->index() << ": monocular initialisation "
          << tracking::MonoInitStatusName(result.status) << " (" << result.detail << ")";
  if (result.status != tracking::MonoInitStatus::kInitialized) {
    init_diagnosis = std::string("the last monocular initialisation attempt (frame ") +
                     std::to_string(frame->index()) + ", " + std::to_string(frame->size()) +
                     " keypoints, " + std::to_string(result.num_matches) + " matches) ended " +
                     tracking::MonoInitStatusName(result.status) + ": " + result.detail +
                     ". The camera must translate, not only rotate, over a textured scene; "
                     "with few keypoints raise ORBextractor.nFeatures";
    return;
  }
  init_diagnosis.clear();
  AdoptNewMap({result.initial, result.current});
  HandOver(result.initial);
  HandOver(result.current);
  StartTracking(result.current, frame);
  // The reference frame now has a pose too: the first keyframe's.
  for (auto it = records.rbegin(); it != records.rend(); ++it) {
    if (it->frame_index != result.initial->frame_index()) continue;
    it->reference = result.initial;
    it->cam_from_reference = Rigid3d();
    it->reference_scale = result.initial->map_scale();
    it->state = TrackingState::kOk;
    break;
  }
}

// The first keyframes of a map made after the last one was given up form a new map.
void Tracker::Impl::AdoptNewMap(const std::vector<std::shared_ptr<KeyFrame>>& keyframes) {
  if (!awaiting_new_map) return;
  awaiting_new_map = false;
  const int id = map->StartNewMap();
  for (const std::shared_ptr<KeyFrame>& keyframe : keyframes) keyframe->SetMapId(id);
  LOG(INFO) << "New map " << id << " (multi-map store: " << map->num_maps_created()
            << " maps made)";
}

// Lost for good: every frame tries all maps; if none relocalizes it, it may initialise a new map.
void Tracker::Impl::TrackRecovering(Frame* frame) {
  if (Relocalize(frame, /*only_map_id=*/-1)) {
    awaiting_new_map = false;
    mono.Clear();
    FinishTrackingStep(/*was_ok=*/false, /*ok=*/true, /*relocalized_now=*/true, {}, frame);
    if (state == TrackingState::kOk) {
      LOG(INFO) << "frame " << frame->index() << ": map " << map->active_map_id()
                << " reactivated by relocalization";
    } else {
      state = TrackingState::kNotInitialized;  // the local map did not confirm it
      awaiting_new_map = true;
    }
    return;
  }
  Initialize(frame);
}

void Tracker::Impl::HandOver(const std::shared_ptr<KeyFrame>& keyframe) {
  // Into the database before local mapping can cull it (culling erases it from the database).
  if (database != nullptr && keyframe->HasBow()) database->Add(keyframe->id(), keyframe->bow());
  mapper->InsertKeyFrame(keyframe);
}

void Tracker::Impl::StartTracking(const std::shared_ptr<KeyFrame>& keyframe, Frame* frame) {
  reference = keyframe;
  frame->SetReferenceKeyFrame(keyframe);
  last_keyframe_index = frame->index();
  velocity.reset();
  map->SetReferenceMapPoints(map->MapPoints());
  state = TrackingState::kOk;
}

bool Tracker::Impl::TrackFirstStep(Frame* frame,
                                   std::vector<std::shared_ptr<MapPoint>>* discarded) {
  Frame& last = *last_frame;
  tracking::ReplaceFusedPoints(&last);
  tracking::StepResult step;
  if (velocity) {
    PrepareLastFrame(options.steps.visual_odometry_points);
    step = tracking::TrackWithMotionModel(options, last, *velocity, temporaries.addresses, frame);
    discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
    if (step.ok) return true;
  }
  step = tracking::TrackReferenceKeyFrame(options, *reference, last, *vocabulary,
                                          temporaries.addresses, frame);
  discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
  return step.ok;
}

// ORB-SLAM2 UpdateLastFrame: the last frame's pose from its reference keyframe, and (stereo /
// RGB-D, unless it became a keyframe) temporary visual-odometry points.
void Tracker::Impl::PrepareLastFrame(bool visual_odometry_points) {
  Frame& last = *last_frame;
  const FrameRecord& record = records.back();
  tracking::UpdateLastFramePose(record.reference, record.cam_from_reference, &last);
  if (visual_odometry_points && options.sensor != SensorType::kMonocular &&
      last.index() != last_keyframe_index) {
    temporaries =
        tracking::CreateVisualOdometryPoints(map, &scratch_map, options.close_point_depth,
                                             options.steps.visual_odometry_min_points, &last);
  }
}

bool Tracker::Impl::Relocalize(Frame* frame, int only_map_id) {
  if (database == nullptr) return false;
  const RelocalizationResult result =
      dfslam::Relocalize(options.relocalization, options.thresholds, options.pose, *vocabulary,
                         *database, *map, frame, only_map_id);
  VLOG(1) << "frame " << frame->index() << ": relocalization " << (result.ok ? "ok" : "failed")
          << " (" << result.candidates << " candidates, " << result.candidates_matched
          << " matched, " << result.candidates_ransac << " with a RANSAC pose, " << result.inliers
          << " inliers)";
  if (!result.ok) return false;
  last_relocalization_index = frame->index();
  if (only_map_id < 0) {
    map->SetActiveMap(result.keyframe->map_id());
    reference = result.keyframe;
  }
  return true;
}

// ORB-SLAM2 Track(), localization-only branch (the tracker was kOk on the last frame).
bool Tracker::Impl::TrackLocalizationOnly(Frame* frame,
                                          std::vector<std::shared_ptr<MapPoint>>* discarded,
                                          bool* relocalized_now) {
  Frame& last = *last_frame;
  tracking::ReplaceFusedPoints(&last);
  if (!visual_odometry) {
    if (!velocity) {
      const tracking::StepResult step = tracking::TrackReferenceKeyFrame(
          options, *reference, last, *vocabulary, temporaries.addresses, frame);
      discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
      return step.ok;
    }
    PrepareLastFrame(/*visual_odometry_points=*/true);
    const tracking::StepResult step =
        tracking::TrackWithMotionModel(options, last, *velocity, temporaries.addresses, frame);
    discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
    visual_odometry = step.mapped < options.steps.min_map_inliers;
    return step.remaining > options.steps.motion_min_matches;
  }
  // Mostly visual odometry: the motion model and a relocalization, the relocalization preferred.
  bool motion_ok = false;
  std::vector<std::shared_ptr<MapPoint>> motion_points;
  std::vector<bool> motion_outliers;
  Rigid3d motion_pose;
  if (velocity) {
    PrepareLastFrame(/*visual_odometry_points=*/true);
    const tracking::StepResult step =
        tracking::TrackWithMotionModel(options, last, *velocity, temporaries.addresses, frame);
    discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
    motion_ok = step.remaining > options.steps.motion_min_matches;
    visual_odometry = step.mapped < options.steps.min_map_inliers;
    motion_points = frame->map_points();
    for (int i = 0; i < frame->size(); ++i) motion_outliers.push_back(frame->IsOutlier(i));
    if (frame->HasPose()) motion_pose = frame->cam_from_world();
  }
  if (Relocalize(frame, map->active_map_id())) {
    visual_odometry = false;
    *relocalized_now = true;
    return true;
  }
  if (!motion_ok) return false;
  frame->SetPose(motion_pose);
  for (int i = 0; i < frame->size(); ++i) {
    frame->SetMapPoint(i, motion_points[i]);
    frame->SetOutlier(i, motion_outliers[i]);
    if (visual_odometry && motion_points[i] != nullptr && !motion_outliers[i]) {
      motion_points[i]->IncreaseFound();
    }
  }
  return true;
}

// ORB-SLAM2 TrackLocalMap with the relocalization rules (wider window for two frames, more
// inliers for fps frames).
bool Tracker::Impl::TrackLocalMapStep(bool relocalized_now,
                                      const std::vector<std::shared_ptr<MapPoint>>& discarded,
                                      Frame* frame, int* inliers) {
  const bool just_relocalized =
      last_relocalization_index && frame->index() < *last_relocalization_index + 2;
  const double radius_factor =
      just_relocalized ? options.steps.local_radius_factor_relocalized : 0.0;
  tracking::LocalMapResult local =
      tracking::TrackLocalMap(options, MinInliers(frame->index()), discarded,
                              temporaries.addresses, frame, radius_factor);
  map->SetReferenceMapPoints(local.local_map.points);
  if (local.local_map.reference != nullptr) {
    reference = local.local_map.reference;
    frame->SetReferenceKeyFrame(reference);
  }
  *inliers = local.inliers;
  if (localization_mode) {
    // ORB-SLAM2 counts every inlier in localization-only mode, visual-odometry points included.
    *inliers = frame->NumTrackedPoints();
    local.ok = *inliers >= MinInliers(frame->index());
  }
  VLOG(1) << "frame " << frame->index() << ": local map " << local.inliers << " inliers"
          << (relocalized_now ? " after relocalization" : "");
  return local.ok;
}

void Tracker::Impl::TrackWithMap(Frame* frame) {
  const bool was_ok = state == TrackingState::kOk;
  bool ok = false;
  bool relocalized_now = false;
  std::vector<std::shared_ptr<MapPoint>> discarded;
  rotation_pose.reset();
  resuming = false;
  if (!was_ok) {
    // Lost: relocalization, in the active map (localization mode: in any map); then, monocular,
    // the rotation since the last frame with a pose and a search of the map from there.
    ok = relocalized_now = Relocalize(frame, localization_mode ? -1 : map->active_map_id());
    if (relocalized_now) {
      visual_odometry = false;
    } else if (RotationOnlyAllowed(*frame) && EstimateRotationPose(frame)) {
      ok = resuming = ResumeFromRotation(frame, &discarded);
    }
  } else if (localization_mode) {
    ok = TrackLocalizationOnly(frame, &discarded, &relocalized_now);
  } else {
    ok = TrackFirstStep(frame, &discarded);
  }
  FinishTrackingStep(was_ok, ok, relocalized_now, discarded, frame);
}

// Local-map tracking after the first step, the state, the loss rules, velocity and keyframes.
void Tracker::Impl::FinishTrackingStep(bool was_ok, bool ok, bool relocalized_now,
                                       const std::vector<std::shared_ptr<MapPoint>>& discarded,
                                       Frame* frame) {
  frame->SetReferenceKeyFrame(reference);
  int inliers = 0;
  // In localization mode with mostly visual-odometry points there is no local map to track.
  if (ok && !(localization_mode && visual_odometry)) {
    ok = TrackLocalMapStep(relocalized_now, discarded, frame, &inliers);
  }
  state = ok ? TrackingState::kOk : TrackingState::kLost;
  DropTemporaries(frame);
  if (!ok) {
    velocity.reset();
    if (was_ok) anchor = *last_frame;  // the last frame tracked against the map
    HandleLost(*frame);
    if (state == TrackingState::kLost && RotationOnlyAllowed(*frame) &&
        (rotation_pose || EstimateRotationPose(frame))) {
      tracking::ClearAssociations(frame);
      frame->SetPose(*rotation_pose);
      state = TrackingState::kRotationOnly;
    }
    return;
  }
  if (resuming) {
    VLOG(1) << "frame " << frame->index() << ": tracking resumed from a rotation-only pose ("
            << inliers << " inliers)";
  }
  anchor.reset();
  lost_since.reset();
  if (relocalized_now) {
    relocalized = true;
    ++num_relocalizations;
    LOG(INFO) << "frame " << frame->index() << ": relocalized (" << inliers << " inliers)";
  }
  // The last frame of a lost tracker has no trustworthy pose: no velocity after relocalizing.
  if (was_ok) {
    velocity = tracking::MotionVelocity(frame->cam_from_world(), last_frame->cam_from_world());
  } else {
    velocity.reset();
  }
  if (!localization_mode) MaybeInsertKeyFrame(inliers, frame);
  // Outliers may go into the keyframe (local BA decides); the next frame must not use them.
  for (int i = 0; i < frame->size(); ++i) {
    if (frame->map_point(i) != nullptr && frame->IsOutlier(i)) frame->ClearMapPoint(i);
  }
}

void Tracker::Impl::HandleLost(const Frame& frame) {
  if (localization_mode) return;  // the loaded map is all there is: relocalize
  if (!lost_since) lost_since = frame.timestamp();
  const int active_keyframes = static_cast<int>(map->NumKeyFramesOfMap(map->active_map_id()));
  const bool small_mono =
      options.sensor == SensorType::kMonocular && active_keyframes <= options.reset_max_keyframes;
  if (!options.multi_map) {
    if (small_mono) {
      LOG(WARNING) << "Tracking lost with " << active_keyframes << " keyframes: reset";
      reset_requested = true;
    }
    return;
  }
  if (small_mono || frame.timestamp() - *lost_since > options.lost_seconds_before_new_map) {
    GiveUpMap(frame);
  }
}

bool Tracker::Impl::RotationOnlyAllowed(const Frame& frame) const {
  if (options.sensor != SensorType::kMonocular || localization_mode) return false;
  if (!(options.rotation_only.max_seconds > 0.0) || !lost_since) return false;
  if (frame.timestamp() - *lost_since > options.rotation_only.max_seconds) return false;
  return LastFrameHasPose();
}

// The last frame has a pose of its own: tracked, or rotation-only itself.
bool Tracker::Impl::LastFrameHasPose() const {
  if (!last_frame || !last_frame->HasPose() || records.empty()) return false;
  const TrackingState last = records.back().state;
  return last == TrackingState::kOk || last == TrackingState::kRotationOnly;
}

// The rotation from the last frame, applied with the camera centre held, into rotation_pose.
bool Tracker::Impl::EstimateRotationPose(Frame* frame) {
  Random random(options.rotation_only.seed + frame->index());
  const Eigen::Quaterniond predicted =
      rotation_step ? *rotation_step : Eigen::Quaterniond::Identity();
  const tracking::RotationOnlyResult result = tracking::EstimateRotationOnly(
      last_frame->features(), frame->features(), predicted, options.thresholds,
      options.rotation_only, &random);
  VLOG(1) << "frame " << frame->index() << ": rotation only " << (result.ok ? "ok" : "refused")
          << " (" << result.matches << " matches, " << result.inliers << " inliers, rms "
          << result.rms_px << " px)";
  if (!result.ok) return false;
  const Rigid3d& last_pose = last_frame->cam_from_world();
  const Eigen::Vector3d center = last_pose.Inverse().translation;
  const Eigen::Quaterniond rotation = result.cam2_from_cam1 * last_pose.rotation;
  rotation_pose = Rigid3d(rotation, -(rotation.normalized() * center));
  return true;
}

// From the rotation-only pose, the points of the last frame tracked against the map are searched
// as the motion model searches the last frame's; FinishTrackingStep then tracks the local map
// and decides with the usual inlier count.
bool Tracker::Impl::ResumeFromRotation(Frame* frame,
                                       std::vector<std::shared_ptr<MapPoint>>* discarded) {
  if (!anchor) return false;
  tracking::ReplaceFusedPoints(&*anchor);
  const Rigid3d from_anchor = *rotation_pose * anchor->cam_from_world().Inverse();
  const tracking::StepResult step =
      tracking::TrackWithMotionModel(options, *anchor, from_anchor, temporaries.addresses, frame);
  discarded->insert(discarded->end(), step.discarded.begin(), step.discarded.end());
  return step.ok;
}

void Tracker::Impl::UpdateRotationStep(const Frame& frame) {
  const bool has_pose = state == TrackingState::kOk || state == TrackingState::kRotationOnly;
  if (has_pose && LastFrameHasPose() && frame.HasPose()) {
    rotation_step = frame.cam_from_world().rotation * last_frame->cam_from_world().rotation.conjugate();
  } else {
    rotation_step.reset();
  }
}

void Tracker::Impl::GiveUpMap(const Frame& frame) {
  LOG(WARNING) << "frame " << frame.index() << ": lost for "
               << frame.timestamp() - lost_since.value_or(frame.timestamp()) << " s; map "
               << map->active_map_id() << " (" << map->NumKeyFramesOfMap(map->active_map_id())
               << " keyframes) is kept inactive, a new map will be initialised";
  state = TrackingState::kNotInitialized;
  awaiting_new_map = true;
  lost_since.reset();
  last_relocalization_index.reset();
  anchor.reset();
  mono.Clear();
}

void Tracker::Impl::DropTemporaries(Frame* frame) {
  for (int i = 0; i < frame->size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame->map_point(i);
    if (point != nullptr && !tracking::IsMapped(*point, temporaries.addresses)) {
      frame->ClearMapPoint(i);
    }
  }
  if (last_frame) {
    for (int i = 0; i < last_frame->size(); ++i) {
      const std::shared_ptr<MapPoint>& point = last_frame->map_point(i);
      if (point != nullptr && temporaries.addresses.count(point.get()) > 0) {
        last_frame->ClearMapPoint(i);
      }
    }
  }
  temporaries = tracking::VisualOdometryPoints();
}

void Tracker::Impl::MaybeInsertKeyFrame(int inliers, Frame* frame) {
  tracking::KeyFrameInputs inputs =
      tracking::GatherKeyFrameInputs(options, *frame, *reference, inliers, *map, *mapper);
  inputs.last_keyframe_index = last_keyframe_index;
  inputs.last_relocalization_index = last_relocalization_index;
  const tracking::KeyFrameDecision decision = tracking::DecideKeyFrame(options.keyframes, inputs);
  VLOG(2) << "frame " << frame->index() << ": keyframe decision inliers " << inputs.tracked_inliers
          << " reference " << inputs.reference_tracked << " confirmed " << inputs.tracked_confirmed
          << " close " << inputs.tracked_close << "/" << inputs.untracked_close << " keyframes "
          << inputs.keyframes_in_map << " accepts " << inputs.mapping_accepts << " -> "
          << decision.insert;
  KeyFrameCounters counters;
  if (decision.interrupt_ba) {
    mapper->InterruptBA();
    counters.ba_interrupts = 1;
  }
  if (decision.due && !decision.insert) counters.refused_busy = 1;
  const bool inserted = decision.insert && mapper->SetNotStop(true);
  // The next frame waits for the mapper (busy_mapper_wait_ms): after a refusal, and after an
  // insertion, whose keyframe the next decision needs processed (its reference point count).
  wait_before_next = decision.due;
  counters.inserted = inserted ? 1 : 0;
  counters.inserted_after_wait = inserted && waited_for_mapper ? 1 : 0;
  AddKeyFrameCounters(counters);
  if (!inserted) return;
  std::shared_ptr<KeyFrame> keyframe =
      tracking::CreateKeyFrame(options, *vocabulary, map, frame, nullptr);
  HandOver(keyframe);
  mapper->SetNotStop(false);
  reference = keyframe;
  frame->SetReferenceKeyFrame(keyframe);
  last_keyframe_index = frame->index();
}

void Tracker::Impl::WaitForMapperIfDue() {
  waited_for_mapper = false;
  if (!wait_before_next || localization_mode) return;
  wait_before_next = false;
  KeyFrameCounters delta;
  delta.wait_seconds = tracking::WaitForIdleMapper(options.keyframes, *mapper);
  delta.max_wait_seconds = delta.wait_seconds;
  waited_for_mapper = delta.wait_seconds > 0.0;
  AddKeyFrameCounters(delta);
}

void Tracker::Impl::AddKeyFrameCounters(const KeyFrameCounters& delta) {
  std::lock_guard<std::mutex> lock(counters_mutex);
  KeyFrameCounters& c = keyframe_counters;
  c.inserted += delta.inserted;
  c.refused_busy += delta.refused_busy;
  c.inserted_after_wait += delta.inserted_after_wait;
  c.ba_interrupts += delta.ba_interrupts;
  c.wait_seconds += delta.wait_seconds;
  c.max_wait_seconds = std::max(c.max_wait_seconds, delta.max_wait_seconds);
}

int Tracker::Impl::MinInliers(uint64_t frame_index) const {
  // Resuming from a rotation-only pose asks as much of the map as a relocalization does.
  if (resuming) return std::max(options.min_inliers, options.min_inliers_after_relocalization);
  if (last_relocalization_index &&
      frame_index < *last_relocalization_index + static_cast<uint64_t>(options.fps)) {
    return std::max(options.min_inliers, options.min_inliers_after_relocalization);
  }
  return options.min_inliers;
}

std::shared_ptr<KeyFrame> WalkToLiveReference(const FrameRecord& record,
                                              Rigid3d* cam_from_keyframe, bool* reached_live) {
  if (reached_live != nullptr) *reached_live = true;
  if (record.reference == nullptr) return nullptr;
  if (record.state != TrackingState::kOk && record.state != TrackingState::kRotationOnly) {
    return nullptr;
  }
  std::shared_ptr<KeyFrame> keyframe = record.reference;
  *cam_from_keyframe = record.cam_from_reference;
  while (keyframe->IsBad()) {
    std::shared_ptr<KeyFrame> parent = keyframe->parent();
    if (parent == nullptr) {
      if (reached_live != nullptr) *reached_live = false;
      break;
    }
    *cam_from_keyframe = *cam_from_keyframe * keyframe->cam_from_parent();
    keyframe = std::move(parent);
  }
  return keyframe;
}

// Records hold their reference keyframe, so a culled keyframe would live as long as the run
// (features, descriptors, bag of words: about 60-100 kB each), and memory would grow with every
// keyframe ever culled (the soak, docs/benchmarks.md). Every kReanchorEvery frames the records
// whose reference was culled are moved onto its first live ancestor, with the relative pose
// composed as WalkToLiveReference does (the same products in the same order, so the trajectory
// is bit-identical); nothing else then holds the culled keyframe, and it is freed. The newest
// records are left alone: PrepareLastFrame reads the last one as it was recorded (ORB-SLAM2).
void Tracker::Impl::ReanchorCulledReferences() {
  constexpr size_t kKeepNewest = 2;
  if (records.size() <= kKeepNewest) return;
  const size_t end = records.size() - kKeepNewest;
  for (size_t i = 0; i < end; ++i) ReanchorOnLiveAncestor(&records[i]);
}

bool ReanchorOnLiveAncestor(FrameRecord* record) {
  if (record->reference == nullptr || !record->reference->IsBad()) return false;
  Rigid3d cam_from_live;
  std::shared_ptr<KeyFrame> live = WalkToLiveReference(*record, &cam_from_live);
  if (live == nullptr || live == record->reference) return false;
  record->reference = std::move(live);
  record->cam_from_reference = cam_from_live;
  return true;
}

void Tracker::Impl::Record(const Frame& frame) {
  if (records.size() % kReanchorEvery == 0) ReanchorCulledReferences();
  FrameRecord record;
  record.frame_index = frame.index();
  record.timestamp = frame.timestamp();
  record.state = state;
  const bool posed = state == TrackingState::kOk || state == TrackingState::kRotationOnly;
  if (posed && frame.HasPose() && reference != nullptr) {
    record.reference = reference;
    record.cam_from_reference = frame.cam_from_world() * reference->world_from_cam();
    record.reference_scale = reference->map_scale();
  }
  records.push_back(std::move(record));
}

TrackingState Tracker::state() const { return impl_->state; }

bool Tracker::reset_requested() const { return impl_->reset_requested; }

void Tracker::Reset() {
  Impl& s = *impl_;
  s.state = TrackingState::kNoImagesYet;
  s.reset_requested = false;
  s.last_frame.reset();
  s.velocity.reset();
  s.reference.reset();
  s.last_keyframe_index = 0;
  s.last_relocalization_index.reset();
  s.visual_odometry = false;
  s.relocalized = false;
  s.num_relocalizations = 0;
  s.records.clear();
  s.mono.Clear();
  s.lost_since.reset();
  s.awaiting_new_map = false;
  s.init_diagnosis.clear();
  s.temporaries = tracking::VisualOdometryPoints();
  s.scratch_map.Clear();
  s.anchor.reset();
  s.rotation_step.reset();
  s.rotation_pose.reset();
  s.resuming = false;
  s.wait_before_next = false;
  s.waited_for_mapper = false;
}

void Tracker::SetLocalizationMode(bool on) {
  impl_->localization_mode = on;
  if (!on) impl_->visual_odometry = false;
}

bool Tracker::localization_mode() const { return impl_->localization_mode; }

bool Tracker::visual_odometry() const { return impl_->visual_odometry; }

bool Tracker::relocalized() const { return impl_->relocalized; }

std::string Tracker::InitializationDiagnosis() const { return impl_->init_diagnosis; }

int Tracker::num_relocalizations() const { return impl_->num_relocalizations.load(); }

KeyFrameCounters Tracker::keyframe_counters() const {
  std::lock_guard<std::mutex> lock(impl_->counters_mutex);
  return impl_->keyframe_counters;
}

void Tracker::StartLostOnLoadedMap() {
  Reset();
  impl_->state = TrackingState::kLost;
}

const std::vector<FrameRecord>& Tracker::frame_records() const { return impl_->records; }

const std::optional<Frame>& Tracker::last_frame() const { return impl_->last_frame; }

}  // namespace dfslam
