#include "dfslam/map/keyframe.h"

#include <algorithm>
#include <tuple>
#include <utility>

#include "dfslam/map/map_point.h"
#include "dfslam/util/logging.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

KeyFrame::KeyFrame(MapIdKey, KeyFrameId id, const Frame& frame)
    : id_(id),
      frame_index_(frame.index()),
      timestamp_(frame.timestamp()),
      sensor_(frame.sensor()),
      features_(frame.shared_features()),
      map_points_(frame.map_points()) {
  SetPose(frame.cam_from_world());  // CHECK-fails without a pose
  if (frame.HasBow()) {
    has_bow_ = true;
    bow_ = frame.bow();
    feature_vector_ = frame.feature_vector();
  }
}

KeyFrame::KeyFrame(MapIdKey, KeyFrameId id, const KeyFrameRestoreData& data)
    : id_(id),
      frame_index_(data.frame_index),
      timestamp_(data.timestamp),
      sensor_(data.sensor),
      features_(data.features) {
  CHECK(features_ != nullptr);
  map_points_.assign(static_cast<size_t>(features_->size()), nullptr);
  SetPose(data.cam_from_world);
}

// ---- Pose -------------------------------------------------------------------------------------

void KeyFrame::SetPose(const Rigid3d& cam_from_world) {
  std::lock_guard<std::mutex> lock(mutex_pose_);
  cam_from_world_ = cam_from_world;
  world_from_cam_ = cam_from_world.Inverse();
}

Rigid3d KeyFrame::cam_from_world() const {
  std::lock_guard<std::mutex> lock(mutex_pose_);
  return cam_from_world_;
}

Rigid3d KeyFrame::world_from_cam() const {
  std::lock_guard<std::mutex> lock(mutex_pose_);
  return world_from_cam_;
}

Eigen::Vector3d KeyFrame::CameraCenter() const {
  std::lock_guard<std::mutex> lock(mutex_pose_);
  return world_from_cam_.translation;
}

std::optional<Eigen::Vector3d> KeyFrame::UnprojectStereo(int i) const {
  const std::optional<Eigen::Vector3d> in_cam = features_->UnprojectToCamera(i);
  if (!in_cam) return std::nullopt;
  return world_from_cam() * *in_cam;
}

double KeyFrame::SceneMedianDepth() const {
  const std::vector<std::shared_ptr<MapPoint>> points = MapPointMatches();
  const Rigid3d pose = cam_from_world();
  std::vector<double> depths;
  for (const auto& p : points) {
    if (p != nullptr) depths.push_back((pose * p->position()).z());
  }
  if (depths.empty()) return -1.0;
  const size_t mid = (depths.size() - 1) / 2;
  std::nth_element(depths.begin(), depths.begin() + mid, depths.end());
  return depths[mid];
}

// ---- Map points -------------------------------------------------------------------------------

void KeyFrame::AddMapPoint(int i, std::shared_ptr<MapPoint> point) {
  std::lock_guard<std::mutex> lock(mutex_features_);
  map_points_.at(i) = std::move(point);
}

void KeyFrame::EraseMapPointMatch(int i) {
  std::lock_guard<std::mutex> lock(mutex_features_);
  map_points_.at(i) = nullptr;
}

void KeyFrame::EraseMapPointMatch(const MapPoint& point) {
  std::lock_guard<std::mutex> lock(mutex_features_);
  for (auto& p : map_points_) {
    if (p.get() == &point) p = nullptr;
  }
}

void KeyFrame::ReplaceMapPointMatch(int i, std::shared_ptr<MapPoint> point) {
  AddMapPoint(i, std::move(point));
}

std::shared_ptr<MapPoint> KeyFrame::GetMapPoint(int i) const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return map_points_.at(i);
}

std::vector<std::shared_ptr<MapPoint>> KeyFrame::MapPointMatches() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return map_points_;
}

std::vector<std::shared_ptr<MapPoint>> KeyFrame::MapPoints() const {
  std::vector<std::shared_ptr<MapPoint>> points;
  for (auto& p : MapPointMatches()) {
    if (p != nullptr && !p->IsBad()) points.push_back(std::move(p));
  }
  std::sort(points.begin(), points.end(),
            [](const auto& a, const auto& b) { return a->id() < b->id(); });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  return points;
}

int KeyFrame::TrackedMapPoints(int min_observations) const {
  int n = 0;
  for (const auto& p : MapPointMatches()) {
    if (p == nullptr || p->IsBad()) continue;
    if (min_observations <= 0 || p->NumObservations() >= min_observations) ++n;
  }
  return n;
}

// ---- Covisibility -----------------------------------------------------------------------------

void KeyFrame::UpdateConnections(int min_weight) {
  // Count shared points without holding any lock of ours while asking the points.
  std::map<KeyFrameId, std::pair<std::shared_ptr<KeyFrame>, int>> counter;
  for (const auto& point : MapPoints()) {
    for (const Observation& obs : point->Observations()) {
      if (obs.keyframe->id() == id_) continue;
      auto& entry = counter[obs.keyframe->id()];
      entry.first = obs.keyframe;
      ++entry.second;
    }
  }
  if (counter.empty()) return;
  const std::shared_ptr<KeyFrame> self = shared_from_this();
  for (const auto& [other_id, entry] : counter) entry.first->AddConnection(self, entry.second);

  // Parent candidate (used only on the first connection): the older keyframe sharing most.
  std::shared_ptr<KeyFrame> candidate;
  int best = 0;
  for (const auto& [other_id, entry] : counter) {
    if (other_id < id_ && entry.second > best && !entry.first->IsBad()) {
      best = entry.second;
      candidate = entry.first;
    }
  }
  std::shared_ptr<KeyFrame> new_parent;
  {
    std::lock_guard<std::mutex> lock(mutex_connections_);
    weights_.clear();
    for (const auto& [other_id, entry] : counter) weights_[other_id] = {entry.first, entry.second};
    min_weight_ = min_weight;
    UpdateBestCovisiblesLocked();
    if (first_connection_ && parent_ == nullptr && candidate != nullptr) {
      parent_ = new_parent = candidate;
      first_connection_ = false;
    }
  }
  if (new_parent != nullptr) new_parent->AddChild(self);
}

void KeyFrame::AddConnection(const std::shared_ptr<KeyFrame>& other, int weight) {
  CHECK(other != nullptr);
  std::lock_guard<std::mutex> lock(mutex_connections_);
  weights_[other->id()] = {other, weight};
  UpdateBestCovisiblesLocked();
}

void KeyFrame::EraseConnection(KeyFrameId other) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  if (weights_.erase(other) > 0) UpdateBestCovisiblesLocked();
}

void KeyFrame::UpdateBestCovisiblesLocked() {
  std::vector<std::tuple<int, KeyFrameId, std::weak_ptr<KeyFrame>>> all;
  for (const auto& [other_id, link] : weights_) {
    if (!link.keyframe.expired()) all.emplace_back(link.weight, other_id, link.keyframe);
  }
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return std::get<0>(a) != std::get<0>(b) ? std::get<0>(a) > std::get<0>(b)
                                            : std::get<1>(a) < std::get<1>(b);
  });
  ordered_ids_.clear();
  ordered_.clear();
  ordered_weights_.clear();
  for (size_t i = 0; i < all.size(); ++i) {
    if (std::get<0>(all[i]) < min_weight_ && i > 0) break;
    if (std::get<0>(all[i]) < min_weight_ && i == 0) {
      // No edge reaches the threshold: keep only the best one.
      ordered_ids_.push_back(std::get<1>(all[0]));
      ordered_.push_back(std::get<2>(all[0]));
      ordered_weights_.push_back(std::get<0>(all[0]));
      break;
    }
    ordered_ids_.push_back(std::get<1>(all[i]));
    ordered_.push_back(std::get<2>(all[i]));
    ordered_weights_.push_back(std::get<0>(all[i]));
  }
}

namespace {
std::vector<std::shared_ptr<KeyFrame>> LockAll(const std::vector<std::weak_ptr<KeyFrame>>& weak,
                                               size_t n) {
  std::vector<std::shared_ptr<KeyFrame>> out;
  for (size_t i = 0; i < weak.size() && out.size() < n; ++i) {
    if (auto kf = weak[i].lock()) out.push_back(std::move(kf));
  }
  return out;
}
}  // namespace

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::OrderedCovisibles() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return LockAll(ordered_, ordered_.size());
}

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::BestCovisibles(int n) const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return LockAll(ordered_, n < 0 ? 0 : static_cast<size_t>(n));
}

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::CovisiblesByWeight(int min_weight) const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  size_t n = 0;
  while (n < ordered_weights_.size() && ordered_weights_[n] >= min_weight) ++n;
  return LockAll(ordered_, n);
}

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::ConnectedKeyFrames() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  std::vector<std::shared_ptr<KeyFrame>> out;
  for (const auto& [other_id, link] : weights_) {
    if (auto kf = link.keyframe.lock()) out.push_back(std::move(kf));
  }
  return out;
}

std::vector<KeyFrameId> KeyFrame::OrderedCovisibleIds() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return ordered_ids_;
}

int KeyFrame::Weight(KeyFrameId other) const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  const auto it = weights_.find(other);
  return it == weights_.end() ? 0 : it->second.weight;
}

// ---- Spanning tree ----------------------------------------------------------------------------

std::shared_ptr<KeyFrame> KeyFrame::parent() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return parent_;
}

void KeyFrame::ChangeParent(const std::shared_ptr<KeyFrame>& parent) {
  CHECK(parent != nullptr);
  CHECK(parent.get() != this);
  std::shared_ptr<KeyFrame> old;
  {
    std::lock_guard<std::mutex> lock(mutex_connections_);
    old = std::move(parent_);
    parent_ = parent;
    first_connection_ = false;
  }
  if (old != nullptr && old != parent) old->EraseChild(id_);
  parent->AddChild(shared_from_this());
}

void KeyFrame::AddChild(const std::shared_ptr<KeyFrame>& child) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  children_[child->id()] = child;
}

void KeyFrame::EraseChild(KeyFrameId child) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  children_.erase(child);
}

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::Children() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  std::vector<std::shared_ptr<KeyFrame>> out;
  for (const auto& [child_id, weak] : children_) {
    if (auto kf = weak.lock()) out.push_back(std::move(kf));
  }
  return out;
}

bool KeyFrame::HasChild(KeyFrameId child) const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return children_.count(child) > 0;
}

void KeyFrame::AddLoopEdge(const std::shared_ptr<KeyFrame>& other) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  not_erase_ = true;
  loop_edges_[other->id()] = other;
}

std::vector<std::shared_ptr<KeyFrame>> KeyFrame::LoopEdges() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  std::vector<std::shared_ptr<KeyFrame>> out;
  for (const auto& [other_id, weak] : loop_edges_) {
    if (auto kf = weak.lock()) out.push_back(std::move(kf));
  }
  return out;
}

// ---- Bad flag ---------------------------------------------------------------------------------

void KeyFrame::SetNotErase() {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  not_erase_ = true;
}

void KeyFrame::SetErase() {
  bool erase_now = false;
  {
    std::lock_guard<std::mutex> lock(mutex_connections_);
    if (loop_edges_.empty()) not_erase_ = false;
    erase_now = to_be_erased_ && !not_erase_;
  }
  if (erase_now) SetBadFlag();
}

bool KeyFrame::SetBadFlag() {
  std::shared_ptr<KeyFrame> parent;
  {
    std::lock_guard<std::mutex> lock(mutex_connections_);
    if (bad_) return true;
    if (not_erase_) {
      to_be_erased_ = true;
      return false;
    }
    if (parent_ == nullptr) return false;  // the root of the spanning tree stays
    parent = parent_;
  }
  for (const auto& kf : ConnectedKeyFrames()) kf->EraseConnection(id_);
  for (const auto& point : MapPointMatches()) {
    if (point != nullptr) point->EraseObservation(*this);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_features_);
    std::fill(map_points_.begin(), map_points_.end(), nullptr);
  }
  std::vector<std::shared_ptr<KeyFrame>> remaining;
  for (auto& child : Children()) {
    if (!child->IsBad()) remaining.push_back(std::move(child));
  }
  {
    std::lock_guard<std::mutex> lock(mutex_connections_);
    weights_.clear();
    UpdateBestCovisiblesLocked();
    children_.clear();
  }
  ReparentChildren(parent, std::move(remaining));
  parent->EraseChild(id_);
  const Rigid3d cam_from_parent = cam_from_world() * parent->world_from_cam();
  std::lock_guard<std::mutex> lock(mutex_connections_);
  cam_from_parent_ = cam_from_parent;
  bad_ = true;
  return true;
}

void KeyFrame::ReparentChildren(const std::shared_ptr<KeyFrame>& parent,
                                std::vector<std::shared_ptr<KeyFrame>> remaining) {
  // Greedy, as ORB-SLAM2: repeatedly give the child with the strongest covisibility link to a
  // candidate (the old parent, or a child already re-parented) that candidate as parent.
  std::map<KeyFrameId, std::shared_ptr<KeyFrame>> candidates{{parent->id(), parent}};
  while (!remaining.empty()) {
    int best_weight = -1;
    size_t best_child = 0;
    std::shared_ptr<KeyFrame> best_parent;
    for (size_t c = 0; c < remaining.size(); ++c) {
      for (KeyFrameId covisible : remaining[c]->OrderedCovisibleIds()) {
        const auto it = candidates.find(covisible);
        if (it == candidates.end()) continue;
        const int w = remaining[c]->Weight(covisible);
        if (w > best_weight) {
          best_weight = w;
          best_child = c;
          best_parent = it->second;
        }
      }
    }
    if (best_parent == nullptr) break;
    const std::shared_ptr<KeyFrame> child = remaining[best_child];
    remaining.erase(remaining.begin() + static_cast<std::ptrdiff_t>(best_child));
    child->ChangeParent(best_parent);
    candidates[child->id()] = child;
  }
  for (const auto& child : remaining) child->ChangeParent(parent);  // no covisible candidate
}

bool KeyFrame::IsBad() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return bad_;
}

Rigid3d KeyFrame::cam_from_parent() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return cam_from_parent_;
}

// ---- Saving and restoring ------------------------------------------------------------------

int KeyFrame::covisibility_min_weight() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return min_weight_;
}

bool KeyFrame::awaits_first_connection() const {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  return first_connection_;
}

void KeyFrame::RestoreConnections(
    const std::vector<std::pair<std::shared_ptr<KeyFrame>, int>>& weights, int min_weight) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  weights_.clear();
  for (const auto& [kf, weight] : weights) {
    CHECK(kf != nullptr);
    weights_[kf->id()] = {kf, weight};
  }
  min_weight_ = min_weight;
  UpdateBestCovisiblesLocked();
}

void KeyFrame::RestoreTree(const std::shared_ptr<KeyFrame>& parent,
                           const std::vector<std::shared_ptr<KeyFrame>>& children,
                           const std::vector<std::shared_ptr<KeyFrame>>& loop_edges,
                           bool awaits_first_connection) {
  std::lock_guard<std::mutex> lock(mutex_connections_);
  parent_ = parent;
  children_.clear();
  for (const auto& child : children) children_[child->id()] = child;
  loop_edges_.clear();
  for (const auto& other : loop_edges) loop_edges_[other->id()] = other;
  if (!loop_edges_.empty()) not_erase_ = true;
  first_connection_ = awaits_first_connection;
}

// ---- BoW --------------------------------------------------------------------------------------

void KeyFrame::ComputeBow(const Vocabulary& vocabulary, int levels_up) {
  std::lock_guard<std::mutex> lock(mutex_bow_);
  if (has_bow_) return;
  vocabulary.Transform(features_->descriptors(), &bow_, &feature_vector_, levels_up);
  has_bow_ = true;
}

bool KeyFrame::HasBow() const {
  std::lock_guard<std::mutex> lock(mutex_bow_);
  return has_bow_;
}

BowVector KeyFrame::bow() const {
  std::lock_guard<std::mutex> lock(mutex_bow_);
  return bow_;
}

FeatureVector KeyFrame::feature_vector() const {
  std::lock_guard<std::mutex> lock(mutex_bow_);
  return feature_vector_;
}

}  // namespace dfslam
