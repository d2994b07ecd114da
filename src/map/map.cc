#include "dfslam/map/map.h"

#include <algorithm>
#include <utility>

#include "dfslam/util/logging.h"

namespace dfslam {

std::shared_ptr<KeyFrame> Map::NewKeyFrame(const Frame& frame) {
  KeyFrameId id = kInvalidKeyFrameId;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    id = next_keyframe_id_++;
  }
  auto keyframe = std::make_shared<KeyFrame>(MapIdKey(), id, frame);
  keyframe->SetMapId(active_map_id_.load());
  return keyframe;
}

std::shared_ptr<MapPoint> Map::NewMapPoint(const Eigen::Vector3d& position_in_world,
                                           const std::shared_ptr<KeyFrame>& reference) {
  CHECK(reference != nullptr);
  MapPointId id = kInvalidMapPointId;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    id = next_point_id_++;
  }
  return std::make_shared<MapPoint>(MapIdKey(), id, position_in_world, reference);
}

void Map::AddKeyFrame(const std::shared_ptr<KeyFrame>& keyframe) {
  CHECK(keyframe != nullptr);
  std::lock_guard<std::mutex> lock(mutex_);
  CHECK_LT(keyframe->id(), next_keyframe_id_) << "keyframe id not issued by this map";
  keyframes_.emplace(keyframe->id(), keyframe);
  if (max_keyframe_id_ == kInvalidKeyFrameId || keyframe->id() > max_keyframe_id_) {
    max_keyframe_id_ = keyframe->id();
  }
}

void Map::AddMapPoint(const std::shared_ptr<MapPoint>& point) {
  CHECK(point != nullptr);
  std::lock_guard<std::mutex> lock(mutex_);
  CHECK_LT(point->id(), next_point_id_) << "map point id not issued by this map";
  points_.emplace(point->id(), point);
}

void Map::EraseKeyFrame(KeyFrameId id) {
  std::shared_ptr<KeyFrame> erased;  // released after the lock
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = keyframes_.find(id);
  if (it == keyframes_.end()) return;
  erased = std::move(it->second);
  keyframes_.erase(it);
}

void Map::EraseMapPoint(MapPointId id) {
  std::shared_ptr<MapPoint> erased;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = points_.find(id);
  if (it == points_.end()) return;
  erased = std::move(it->second);
  points_.erase(it);
}

std::shared_ptr<KeyFrame> Map::GetKeyFrame(KeyFrameId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : it->second;
}

std::shared_ptr<MapPoint> Map::GetMapPoint(MapPointId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<KeyFrame>> Map::KeyFrames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<KeyFrame>> out;
  out.reserve(keyframes_.size());
  for (const auto& [id, kf] : keyframes_) out.push_back(kf);
  return out;
}

std::vector<std::shared_ptr<MapPoint>> Map::MapPoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<MapPoint>> out;
  out.reserve(points_.size());
  for (const auto& [id, p] : points_) out.push_back(p);
  return out;
}

size_t Map::NumKeyFrames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return keyframes_.size();
}

size_t Map::NumMapPoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return points_.size();
}

KeyFrameId Map::MaxKeyFrameId() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_keyframe_id_;
}

void Map::SetReferenceMapPoints(std::vector<std::shared_ptr<MapPoint>> points) {
  std::lock_guard<std::mutex> lock(mutex_);
  reference_points_ = std::move(points);
}

std::vector<std::shared_ptr<MapPoint>> Map::ReferenceMapPoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return reference_points_;
}

void Map::AddKeyFrameOrigin(const std::shared_ptr<KeyFrame>& keyframe) {
  std::lock_guard<std::mutex> lock(mutex_);
  origins_.push_back(keyframe);
}

std::vector<std::shared_ptr<KeyFrame>> Map::KeyFrameOrigins() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return origins_;
}

void Map::Clear() {
  // Move the containers out so that objects are destroyed after the lock is released.
  std::map<KeyFrameId, std::shared_ptr<KeyFrame>> keyframes;
  std::map<MapPointId, std::shared_ptr<MapPoint>> points;
  std::vector<std::shared_ptr<MapPoint>> reference_points;
  std::vector<std::shared_ptr<KeyFrame>> origins;
  std::lock_guard<std::mutex> lock(mutex_);
  keyframes.swap(keyframes_);
  points.swap(points_);
  reference_points.swap(reference_points_);
  origins.swap(origins_);
  max_keyframe_id_ = kInvalidKeyFrameId;
  active_map_id_.store(0);
  next_map_id_.store(1);
  merges_.store(0);
}

void Map::RestoreMaps(int active_map_id, int maps_created) {
  CHECK(maps_created >= 1 && active_map_id >= 0 && active_map_id < maps_created);
  next_map_id_.store(maps_created);
  active_map_id_.store(active_map_id);
}

int Map::StartNewMap() {
  const int id = next_map_id_.fetch_add(1);
  active_map_id_.store(id);
  return id;
}

void Map::SetActiveMap(int map_id) {
  CHECK(map_id >= 0 && map_id < next_map_id_.load()) << "map id " << map_id << " not issued";
  active_map_id_.store(map_id);
}

void Map::RelabelMap(int from, int into) {
  {
    // The merged map's origin is an ordinary keyframe of `into` from now on (BA may move it).
    std::lock_guard<std::mutex> lock(mutex_);
    origins_.erase(std::remove_if(origins_.begin(), origins_.end(),
                                  [from](const std::shared_ptr<KeyFrame>& kf) {
                                    return kf != nullptr && kf->map_id() == from;
                                  }),
                   origins_.end());
  }
  for (const std::shared_ptr<KeyFrame>& keyframe : KeyFrames()) {
    if (keyframe->map_id() == from) keyframe->SetMapId(into);
  }
  int expected = from;
  active_map_id_.compare_exchange_strong(expected, into);
  merges_.fetch_add(1);
}

std::vector<std::shared_ptr<KeyFrame>> Map::KeyFramesOfMap(int map_id) const {
  std::vector<std::shared_ptr<KeyFrame>> out;
  for (std::shared_ptr<KeyFrame>& keyframe : KeyFrames()) {
    if (keyframe->map_id() == map_id) out.push_back(std::move(keyframe));
  }
  return out;
}

size_t Map::NumKeyFramesOfMap(int map_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  size_t count = 0;
  for (const auto& [id, keyframe] : keyframes_) count += keyframe->map_id() == map_id ? 1 : 0;
  return count;
}

// ---- Restoring a saved map ---------------------------------------------------------------------

KeyFrameId Map::NextKeyFrameId() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_keyframe_id_;
}

MapPointId Map::NextMapPointId() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_point_id_;
}

std::shared_ptr<KeyFrame> Map::RestoreKeyFrame(KeyFrameId id, const KeyFrameRestoreData& data) {
  CHECK_NE(id, kInvalidKeyFrameId);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (id >= next_keyframe_id_) next_keyframe_id_ = id + 1;
  }
  return std::make_shared<KeyFrame>(MapIdKey(), id, data);
}

std::shared_ptr<MapPoint> Map::RestoreMapPoint(MapPointId id, KeyFrameId first_keyframe_id,
                                               const Eigen::Vector3d& position_in_world,
                                               const std::shared_ptr<KeyFrame>& reference) {
  CHECK_NE(id, kInvalidMapPointId);
  CHECK(reference != nullptr);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (id >= next_point_id_) next_point_id_ = id + 1;
  }
  return std::make_shared<MapPoint>(MapIdKey(), id, first_keyframe_id, position_in_world,
                                    reference);
}

void Map::RestoreNextIds(KeyFrameId next_keyframe_id, MapPointId next_point_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  next_keyframe_id_ = std::max(next_keyframe_id_, next_keyframe_id);
  next_point_id_ = std::max(next_point_id_, next_point_id);
}

std::vector<KeyFrameId> Map::BestCovisibles(KeyFrameId id, int n) const {
  const std::shared_ptr<KeyFrame> kf = GetKeyFrame(id);
  if (kf == nullptr || n <= 0) return {};
  std::vector<KeyFrameId> ids = kf->OrderedCovisibleIds();
  if (ids.size() > static_cast<size_t>(n)) ids.resize(static_cast<size_t>(n));
  return ids;
}

bool Map::IsConnected(KeyFrameId a, KeyFrameId b) const {
  const std::shared_ptr<KeyFrame> kf = GetKeyFrame(a);
  return kf != nullptr && kf->Weight(b) > 0;
}

}  // namespace dfslam
