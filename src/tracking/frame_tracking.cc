#include "tracking/frame_tracking.h"

#include <algorithm>
#include <utility>

#include "dfslam/map/map_point.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/logging.h"

namespace dfslam::tracking {

void ClearAssociations(Frame* frame) {
  for (int i = 0; i < frame->size(); ++i) frame->ClearMapPoint(i);
}

namespace {

// Pose BA + discard shared by both steps.
StepResult OptimizeAndDiscard(const TrackerOptions& options, int matches,
                              const TemporaryPoints& temporaries, Frame* current) {
  StepResult result;
  result.matches = matches;
  OptimizeFramePose(options.pose, current);
  DiscardResult discard = DiscardOutliers(temporaries, current);
  result.mapped = discard.remaining_mapped;
  result.remaining = discard.remaining;
  result.discarded = std::move(discard.discarded);
  result.ok = result.mapped >= options.steps.min_map_inliers;
  return result;
}

// Keypoints with depth of `frame` as (depth, index), nearest first (ties by index).
std::vector<std::pair<double, int>> KeypointsByDepth(const Frame& frame) {
  std::vector<std::pair<double, int>> by_depth;
  const FrameFeatures& features = frame.features();
  for (int i = 0; i < frame.size(); ++i) {
    if (features.HasDepth(i)) by_depth.emplace_back(features.depth(i), i);
  }
  std::sort(by_depth.begin(), by_depth.end());
  return by_depth;
}

}  // namespace

Rigid3d MotionVelocity(const Rigid3d& current_cam_from_world, const Rigid3d& last_cam_from_world) {
  return current_cam_from_world * last_cam_from_world.Inverse();
}

Rigid3d PredictPose(const Rigid3d& velocity, const Rigid3d& last_cam_from_world) {
  return velocity * last_cam_from_world;
}

int ReplaceFusedPoints(Frame* frame) {
  CHECK(frame != nullptr);
  int replaced = 0;
  for (int i = 0; i < frame->size(); ++i) {
    std::shared_ptr<MapPoint> point = frame->map_point(i);
    if (point == nullptr || point->replaced_by() == nullptr) continue;
    while (point->replaced_by() != nullptr) point = point->replaced_by();
    const bool outlier = frame->IsOutlier(i);
    frame->SetMapPoint(i, std::move(point));
    frame->SetOutlier(i, outlier);
    ++replaced;
  }
  return replaced;
}

void UpdateLastFramePose(const std::shared_ptr<KeyFrame>& reference,
                         const Rigid3d& cam_from_reference, Frame* last) {
  CHECK(last != nullptr);
  if (reference == nullptr) return;
  last->SetPose(cam_from_reference * reference->cam_from_world());
}

VisualOdometryPoints CreateVisualOdometryPoints(Map* map, Map* scratch_map, double close_depth,
                                                int min_points, Frame* last) {
  CHECK(map != nullptr && scratch_map != nullptr && last != nullptr);
  VisualOdometryPoints result;
  if (last->sensor() == SensorType::kMonocular) return result;
  const std::vector<std::pair<double, int>> by_depth = KeypointsByDepth(*last);
  if (by_depth.empty()) return result;
  result.observer = scratch_map->NewKeyFrame(*last);
  int taken = 0;
  for (const auto& [depth, i] : by_depth) {
    const std::shared_ptr<MapPoint>& existing = last->map_point(i);
    if (existing == nullptr || !IsMapped(*existing, result.addresses)) {
      const std::optional<Eigen::Vector3d> position = last->UnprojectStereo(i);
      CHECK(position.has_value());
      std::shared_ptr<MapPoint> point = map->NewMapPoint(*position, result.observer);
      Associate(result.observer, i, point);
      point->ComputeDistinctiveDescriptor();
      point->UpdateNormalAndDepth();
      last->SetMapPoint(i, point);
      result.addresses.insert(point.get());
      result.points.push_back(std::move(point));
    }
    ++taken;
    if (depth > close_depth && taken > min_points) break;
  }
  return result;
}

StepResult TrackWithMotionModel(const TrackerOptions& options, const Frame& last,
                                const Rigid3d& velocity, const TemporaryPoints& temporaries,
                                Frame* current) {
  CHECK(current != nullptr);
  current->SetPose(PredictPose(velocity, last.cam_from_world()));
  ClearAssociations(current);
  FrameToFrameSearchOptions search;
  search.radius = options.sensor == SensorType::kStereo ? options.steps.motion_radius_stereo
                                                        : options.steps.motion_radius;
  search.check_orientation = options.steps.check_orientation;
  int matches = SearchByProjection(last, options.thresholds, search, current);
  if (matches < options.steps.motion_min_matches) {
    ClearAssociations(current);
    search.radius *= 2.0;
    matches = SearchByProjection(last, options.thresholds, search, current);
  }
  VLOG(1) << "frame " << current->index() << ": motion model " << matches << " matches";
  if (matches < options.steps.motion_min_matches) {
    StepResult failed;
    failed.matches = matches;
    return failed;
  }
  return OptimizeAndDiscard(options, matches, temporaries, current);
}

StepResult TrackReferenceKeyFrame(const TrackerOptions& options, const KeyFrame& reference,
                                  const Frame& last, const Vocabulary& vocabulary,
                                  const TemporaryPoints& temporaries, Frame* current) {
  CHECK(current != nullptr);
  current->ComputeBow(vocabulary);
  BowSearchOptions search;
  search.ratio = options.steps.reference_ratio;
  search.check_orientation = options.steps.check_orientation;
  std::vector<std::shared_ptr<MapPoint>> matched;
  const int matches = SearchByBow(reference, *current, options.thresholds, search, &matched);
  VLOG(1) << "frame " << current->index() << ": reference keyframe " << reference.id() << " "
          << matches << " BoW matches";
  if (matches < options.steps.reference_min_matches) {
    StepResult failed;
    failed.matches = matches;
    return failed;
  }
  ClearAssociations(current);
  for (int i = 0; i < current->size() && i < static_cast<int>(matched.size()); ++i) {
    if (matched[i] != nullptr) current->SetMapPoint(i, matched[i]);
  }
  current->SetPose(last.cam_from_world());
  return OptimizeAndDiscard(options, matches, temporaries, current);
}

}  // namespace dfslam::tracking
