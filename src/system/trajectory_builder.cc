// Trajectories from frame records (relative to reference keyframes) and from keyframes.
#include "system/trajectory_builder.h"

#include <algorithm>
#include <memory>

#include "dfslam/map/keyframe.h"
#include "dfslam/util/logging.h"

namespace dfslam::system_internal {

namespace {

// The live keyframe a record's pose hangs on, and the record's pose relative to it; null for a
// record without reference or not in state kOk.
std::shared_ptr<KeyFrame> LiveReference(const FrameRecord& record, Rigid3d* cam_from_keyframe) {
  bool reached_live = true;
  std::shared_ptr<KeyFrame> keyframe = WalkToLiveReference(record, cam_from_keyframe, &reached_live);
  if (keyframe == nullptr) return nullptr;
  if (!reached_live) {
    LOG(ERROR) << "culled keyframe " << keyframe->id()
               << " has no parent; using its last pose for the frame at t = " << record.timestamp;
  }
  // A map merge since the record rescaled the map (monocular): rescale the relative pose too.
  cam_from_keyframe->translation *= keyframe->map_scale() / record.reference_scale;
  return keyframe;
}

}  // namespace

std::optional<Rigid3d> RecordCamFromWorld(const FrameRecord& record) {
  Rigid3d cam_from_keyframe;
  const std::shared_ptr<KeyFrame> keyframe = LiveReference(record, &cam_from_keyframe);
  if (keyframe == nullptr) return std::nullopt;
  return cam_from_keyframe * keyframe->cam_from_world();
}

Trajectory TrajectoryFromRecords(const std::vector<FrameRecord>& records) {
  Trajectory trajectory;
  trajectory.reserve(records.size());
  for (const FrameRecord& record : records) {
    const std::optional<Rigid3d> cam_from_world = RecordCamFromWorld(record);
    if (!cam_from_world) continue;
    trajectory.push_back({record.timestamp, cam_from_world->Inverse()});
  }
  return trajectory;
}

std::vector<int> MapIdsFromRecords(const std::vector<FrameRecord>& records) {
  std::vector<int> ids;
  ids.reserve(records.size());
  for (const FrameRecord& record : records) {
    Rigid3d unused;
    const std::shared_ptr<KeyFrame> keyframe = LiveReference(record, &unused);
    if (keyframe != nullptr) ids.push_back(keyframe->map_id());
  }
  return ids;
}

Trajectory KeyFrameTrajectoryOf(const Map& map) {
  Trajectory trajectory;
  for (const std::shared_ptr<KeyFrame>& keyframe : map.KeyFrames()) {
    if (keyframe->IsBad()) continue;
    trajectory.push_back({keyframe->timestamp(), keyframe->world_from_cam()});
  }
  std::stable_sort(
      trajectory.begin(), trajectory.end(),
      [](const TimedPose& a, const TimedPose& b) { return a.timestamp < b.timestamp; });
  return trajectory;
}

}  // namespace dfslam::system_internal
