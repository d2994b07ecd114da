#include "tracking/keyframe_policy.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "dfslam/map/map_point.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace dfslam::tracking {

int ReferenceMinObservations(int keyframes_in_map) { return keyframes_in_map <= 2 ? 2 : 3; }

KeyFrameDecision DecideKeyFrame(const KeyFramePolicyOptions& options,
                                const KeyFrameInputs& inputs) {
  KeyFrameDecision decision;
  if (inputs.mapping_stopped) return decision;
  const uint64_t max_frames = static_cast<uint64_t>(std::max(inputs.max_frames, 0));
  // Not right after a relocalization, unless the map is still small.
  if (inputs.last_relocalization_index &&
      inputs.frame_index < *inputs.last_relocalization_index + max_frames &&
      inputs.keyframes_in_map > inputs.max_frames) {
    return decision;
  }
  const bool mono = inputs.sensor == SensorType::kMonocular;
  const bool need_close = !mono && inputs.tracked_close < options.close_tracked_max &&
                          inputs.untracked_close > options.close_untracked_min;
  double ref_ratio = options.ref_ratio;
  if (inputs.keyframes_in_map < 2) ref_ratio = options.ref_ratio_single_keyframe;
  if (mono) ref_ratio = options.ref_ratio_mono;

  // Stereo / RGB-D with ratio_counts_confirmed: like with like. A keyframe's own depth points
  // have 2 observations, below nMinObs = 3, so the reference count leaves them out; counted in
  // the numerator they keep it above the reference count until almost nothing is tracked.
  const bool confirmed = !mono && options.ratio_counts_confirmed && inputs.tracked_confirmed >= 0;
  const double tracked = confirmed ? inputs.tracked_confirmed : inputs.tracked_inliers;
  const bool c1a = inputs.frame_index >= inputs.last_keyframe_index + max_frames;
  const bool min_frames_passed =
      inputs.frame_index >= inputs.last_keyframe_index + static_cast<uint64_t>(options.min_frames);
  const bool c1b = min_frames_passed && inputs.mapping_accepts;
  const bool c1c = !mono && (tracked < inputs.reference_tracked * options.weak_ratio || need_close);
  const bool c2 = (tracked < inputs.reference_tracked * ref_ratio || need_close) &&
                  inputs.tracked_inliers > options.min_inliers;
  // Due: a keyframe would be made if the mapper were idle (c1b without its idle condition).
  decision.due = (c1a || min_frames_passed || c1c) && c2;
  if (!((c1a || c1b || c1c) && c2)) return decision;
  if (inputs.mapping_accepts) {
    decision.insert = true;
    return decision;
  }
  decision.interrupt_ba = true;
  decision.insert = !mono && inputs.mapping_queue < static_cast<size_t>(options.max_queue);
  return decision;
}

double WaitForIdleMapper(const KeyFramePolicyOptions& options, const LocalMapper& mapper) {
  if (!(options.busy_mapper_wait_ms > 0.0)) return 0.0;
  const Timer timer;
  mapper.WaitUntilAcceptsKeyFrames(options.busy_mapper_wait_ms / 1000.0);
  return timer.ElapsedSeconds();
}

int CountConfirmedInliers(const Frame& frame, int min_observations) {
  int count = 0;
  for (int i = 0; i < frame.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame.map_point(i);
    if (point == nullptr || frame.IsOutlier(i) || point->IsBad()) continue;
    if (point->NumObservations() >= min_observations) ++count;
  }
  return count;
}

void CountClosePoints(const Frame& frame, double close_depth, int* tracked, int* untracked) {
  CHECK(tracked != nullptr && untracked != nullptr);
  *tracked = *untracked = 0;
  const FrameFeatures& features = frame.features();
  for (int i = 0; i < frame.size(); ++i) {
    if (!features.HasDepth(i) || !(features.depth(i) < close_depth)) continue;
    if (frame.map_point(i) != nullptr && !frame.IsOutlier(i)) {
      ++*tracked;
    } else {
      ++*untracked;
    }
  }
}

KeyFrameInputs GatherKeyFrameInputs(const TrackerOptions& options, const Frame& frame,
                                    const KeyFrame& reference, int tracked_inliers, const Map& map,
                                    const LocalMapper& mapper) {
  KeyFrameInputs inputs;
  inputs.sensor = options.sensor;
  inputs.max_frames = static_cast<int>(options.fps);
  inputs.frame_index = frame.index();
  // The active map's keyframes: a map started after a loss (multi-map store) is small, however
  // many keyframes the inactive maps hold.
  inputs.keyframes_in_map = static_cast<int>(map.NumKeyFramesOfMap(map.active_map_id()));
  inputs.tracked_inliers = tracked_inliers;
  const int min_observations = ReferenceMinObservations(inputs.keyframes_in_map);
  inputs.reference_tracked = reference.TrackedMapPoints(min_observations);
  if (options.sensor != SensorType::kMonocular) {
    if (options.keyframes.ratio_counts_confirmed) {
      inputs.tracked_confirmed = CountConfirmedInliers(frame, min_observations);
    }
    CountClosePoints(frame, options.close_point_depth, &inputs.tracked_close,
                     &inputs.untracked_close);
  }
  inputs.mapping_stopped = mapper.IsStopped() || mapper.StopRequested();
  inputs.mapping_accepts = mapper.AcceptKeyFrames();
  inputs.mapping_queue = mapper.KeyFramesInQueue();
  return inputs;
}

std::shared_ptr<KeyFrame> CreateKeyFrame(const TrackerOptions& options,
                                         const Vocabulary& vocabulary, Map* map, Frame* frame,
                                         int* num_new_points) {
  CHECK(map != nullptr && frame != nullptr);
  frame->ComputeBow(vocabulary);
  std::shared_ptr<KeyFrame> keyframe = map->NewKeyFrame(*frame);
  int created = 0;
  if (options.sensor != SensorType::kMonocular) {
    const FrameFeatures& features = frame->features();
    std::vector<std::pair<double, int>> by_depth;
    for (int i = 0; i < frame->size(); ++i) {
      if (features.HasDepth(i)) by_depth.emplace_back(features.depth(i), i);
    }
    std::sort(by_depth.begin(), by_depth.end());
    int taken = 0;
    for (const auto& [depth, i] : by_depth) {
      const std::shared_ptr<MapPoint> existing = frame->map_point(i);
      if (existing == nullptr || existing->NumObservations() < 1) {
        if (existing != nullptr) keyframe->EraseMapPointMatch(i);
        const std::optional<Eigen::Vector3d> position = frame->UnprojectStereo(i);
        CHECK(position.has_value());
        std::shared_ptr<MapPoint> point = map->NewMapPoint(*position, keyframe);
        Associate(keyframe, i, point);
        point->ComputeDistinctiveDescriptor();
        point->UpdateNormalAndDepth();
        map->AddMapPoint(point);
        frame->SetMapPoint(i, std::move(point));
        ++created;
      }
      ++taken;
      if (depth > options.close_point_depth && taken > options.keyframes.min_new_points) break;
    }
  }
  if (num_new_points != nullptr) *num_new_points = created;
  VLOG(1) << "frame " << frame->index() << ": keyframe " << keyframe->id() << " with " << created
          << " new points";
  return keyframe;
}

}  // namespace dfslam::tracking
