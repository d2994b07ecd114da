// Map merging of the multi-map store: one map moved into another's frame by a verified loop
// Sim3 (see MergeMapOfLoop in dfslam/loop/loop_steps.h).
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/logging.h"

namespace dfslam {
namespace {

// cam_from_world of a camera after its world is mapped by x_new = S x_old (S = new_from_old):
// the camera frame is rescaled by s so that the pose stays rigid in the new world's units.
Rigid3d MoveCamera(const Rigid3d& cam_from_old, const Sim3d& new_from_old) {
  const Eigen::Quaterniond rotation = cam_from_old.rotation * new_from_old.rotation.conjugate();
  const Eigen::Vector3d translation = new_from_old.scale * cam_from_old.translation -
                                      rotation * new_from_old.translation;
  return Rigid3d(rotation, translation);
}

}  // namespace

int MergeMapOfLoop(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match, Map* map) {
  CHECK(current != nullptr && map != nullptr && match.loop_keyframe != nullptr);
  const int from = current->map_id();
  const int into = match.loop_keyframe->map_id();
  if (from == into) return 0;
  const std::vector<std::shared_ptr<KeyFrame>> keyframes = map->KeyFramesOfMap(from);
  std::lock_guard<std::mutex> lock(map->update_mutex());
  // x_into = corrected^-1 * current pose * x_from.
  const Sim3d into_from_from =
      match.current_from_world.Inverse() * Sim3d(current->cam_from_world());
  std::map<MapPointId, std::shared_ptr<MapPoint>> points;
  for (const std::shared_ptr<KeyFrame>& keyframe : keyframes) {
    for (std::shared_ptr<MapPoint>& point : keyframe->MapPoints()) {
      points.emplace(point->id(), std::move(point));
    }
  }
  for (const std::shared_ptr<KeyFrame>& keyframe : keyframes) {
    keyframe->SetPose(MoveCamera(keyframe->cam_from_world(), into_from_from));
    keyframe->SetMapScale(keyframe->map_scale() * into_from_from.scale);
  }
  for (auto& [id, point] : points) {
    point->SetPosition(into_from_from * point->position());
    point->UpdateNormalAndDepth();
  }
  map->RelabelMap(from, into);
  LOG(INFO) << "map merge: map " << from << " (" << keyframes.size() << " keyframes, "
            << points.size() << " points) moved into map " << into << " (scale "
            << into_from_from.scale << ")";
  return static_cast<int>(keyframes.size());
}

}  // namespace dfslam
