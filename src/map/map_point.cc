#include "dfslam/map/map_point.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "dfslam/feature/distance.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

// Index of the row with the least (lower) median distance to the other rows; ties: first.
template <class Distance>
size_t MedoidIndex(const std::vector<const typename Distance::Element*>& rows) {
  const size_t n = rows.size();
  if (n <= 2) return 0;
  std::vector<double> distances(n * n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const double d = static_cast<double>(Distance::Distance(rows[i], rows[j]));
      distances[i * n + j] = distances[j * n + i] = d;
    }
  }
  size_t best = 0;
  double best_median = std::numeric_limits<double>::infinity();
  std::vector<double> others;
  for (size_t i = 0; i < n; ++i) {
    others.clear();
    for (size_t j = 0; j < n; ++j) {
      if (j != i) others.push_back(distances[i * n + j]);
    }
    const size_t mid = (others.size() - 1) / 2;
    std::nth_element(others.begin(), others.begin() + static_cast<std::ptrdiff_t>(mid),
                     others.end());
    if (others[mid] < best_median) {
      best_median = others[mid];
      best = i;
    }
  }
  return best;
}

template <class Distance>
size_t MedoidOfRows(const std::vector<std::pair<const cv::Mat*, int>>& rows) {
  std::vector<const typename Distance::Element*> pointers;
  pointers.reserve(rows.size());
  for (const auto& [mat, row] : rows)
    pointers.push_back(mat->template ptr<typename Distance::Element>(row));
  return MedoidIndex<Distance>(pointers);
}

}  // namespace

MapPoint::MapPoint(MapIdKey, MapPointId id, const Eigen::Vector3d& position_in_world,
                   const std::shared_ptr<KeyFrame>& reference)
    : id_(id),
      first_keyframe_id_(reference->id()),
      position_(position_in_world),
      reference_(reference) {
  CHECK(reference != nullptr);
  const FrameFeatures& f = reference->features();
  num_levels_ = f.num_levels();
  log_scale_factor_ = f.log_scale_factor();
  descriptor_.type = f.descriptor_type();
}

MapPoint::MapPoint(MapIdKey, MapPointId id, KeyFrameId first_keyframe_id,
                   const Eigen::Vector3d& position_in_world,
                   const std::shared_ptr<KeyFrame>& reference)
    : id_(id),
      first_keyframe_id_(first_keyframe_id),
      position_(position_in_world),
      reference_(reference) {
  CHECK(reference != nullptr);
  const FrameFeatures& f = reference->features();
  num_levels_ = f.num_levels();
  log_scale_factor_ = f.log_scale_factor();
  descriptor_.type = f.descriptor_type();
}

void MapPoint::RestoreState(const Eigen::Vector3d& normal, double min_distance,
                            double max_distance, Descriptors descriptor, int visible, int found) {
  {
    std::lock_guard<std::mutex> lock(mutex_position_);
    normal_ = normal;
    min_distance_ = min_distance;
    max_distance_ = max_distance;
  }
  std::lock_guard<std::mutex> lock(mutex_features_);
  descriptor_ = std::move(descriptor);
  visible_ = visible;
  found_ = found;
}

Eigen::Vector3d MapPoint::position() const {
  std::lock_guard<std::mutex> lock(mutex_position_);
  return position_;
}

void MapPoint::SetPosition(const Eigen::Vector3d& position_in_world) {
  std::lock_guard<std::mutex> lock(mutex_position_);
  position_ = position_in_world;
}

Eigen::Vector3d MapPoint::normal() const {
  std::lock_guard<std::mutex> lock(mutex_position_);
  return normal_;
}

// ---- Observations -----------------------------------------------------------------------------

void MapPoint::AddObservation(const std::shared_ptr<KeyFrame>& keyframe, int index) {
  CHECK(keyframe != nullptr);
  CHECK(index >= 0 && index < keyframe->size());
  const bool stereo = keyframe->features().HasDepth(index);
  std::lock_guard<std::mutex> lock(mutex_features_);
  if (observations_.count(keyframe->id()) > 0) return;
  observations_[keyframe->id()] = {keyframe, index, stereo};
  num_observations_ += stereo ? 2 : 1;
}

void MapPoint::EraseObservation(const KeyFrame& keyframe) {
  bool bad = false;
  {
    std::lock_guard<std::mutex> lock(mutex_features_);
    const auto it = observations_.find(keyframe.id());
    if (it == observations_.end()) return;
    num_observations_ -= it->second.stereo ? 2 : 1;
    observations_.erase(it);
    const std::shared_ptr<KeyFrame> reference = reference_.lock();
    if (reference == nullptr || reference->id() == keyframe.id()) {
      reference_.reset();
      for (const auto& [kf_id, link] : observations_) {  // oldest live observer
        if (!link.keyframe.expired()) {
          reference_ = link.keyframe;
          break;
        }
      }
    }
    bad = num_observations_ <= 2;
  }
  if (bad) SetBadFlag();
}

std::vector<Observation> MapPoint::Observations() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  std::vector<Observation> out;
  out.reserve(observations_.size());
  for (const auto& [kf_id, link] : observations_) {
    if (auto kf = link.keyframe.lock()) out.push_back({std::move(kf), link.index});
  }
  return out;
}

int MapPoint::NumObservations() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return num_observations_;
}

int MapPoint::IndexInKeyFrame(KeyFrameId keyframe) const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  const auto it = observations_.find(keyframe);
  return it == observations_.end() ? -1 : it->second.index;
}

std::shared_ptr<KeyFrame> MapPoint::reference_keyframe() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return reference_.lock();
}

// ---- Descriptor, normal, scale ----------------------------------------------------------------

void MapPoint::ComputeDistinctiveDescriptor() {
  if (IsBad()) return;
  const std::vector<Observation> observations = Observations();
  std::vector<std::pair<const cv::Mat*, int>> rows;
  for (const Observation& obs : observations) {
    if (obs.keyframe->IsBad()) continue;
    rows.emplace_back(&obs.keyframe->features().descriptors().data, obs.index);
  }
  if (rows.empty()) return;
  const DescriptorType type = observations.front().keyframe->features().descriptor_type();
  // One dispatch per call, never per descriptor.
  const size_t best = type == DescriptorType::kOrb ? MedoidOfRows<OrbDistance>(rows)
                                                   : MedoidOfRows<TFeatDistance>(rows);
  Descriptors descriptor;
  descriptor.type = type;
  descriptor.data = rows[best].first->row(rows[best].second).clone();
  std::lock_guard<std::mutex> lock(mutex_features_);
  descriptor_ = std::move(descriptor);
}

Descriptors MapPoint::descriptor() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return descriptor_;
}

void MapPoint::UpdateNormalAndDepth() {
  if (IsBad()) return;
  const std::vector<Observation> observations = Observations();
  const std::shared_ptr<KeyFrame> reference = reference_keyframe();
  if (observations.empty() || reference == nullptr) return;
  const Eigen::Vector3d position_in_world = position();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  int reference_index = -1;
  for (const Observation& obs : observations) {
    normal += (position_in_world - obs.keyframe->CameraCenter()).normalized();
    if (obs.keyframe.get() == reference.get()) reference_index = obs.index;
  }
  if (reference_index < 0) return;
  normal /= static_cast<double>(observations.size());
  const FrameFeatures& f = reference->features();
  const double distance = (position_in_world - reference->CameraCenter()).norm();
  const int level = f.undistorted(reference_index).octave;
  std::lock_guard<std::mutex> lock(mutex_position_);
  normal_ = normal;
  max_distance_ = distance * f.LevelScale(level);
  min_distance_ = max_distance_ / f.LevelScale(f.num_levels() - 1);
  num_levels_ = f.num_levels();
  log_scale_factor_ = f.log_scale_factor();
}

double MapPoint::MinDistance() const {
  std::lock_guard<std::mutex> lock(mutex_position_);
  return min_distance_;
}

double MapPoint::MaxDistance() const {
  std::lock_guard<std::mutex> lock(mutex_position_);
  return max_distance_;
}

int MapPoint::PredictScale(double distance) const {
  std::lock_guard<std::mutex> lock(mutex_position_);
  if (num_levels_ <= 1 || !(log_scale_factor_ > 0.0)) return 0;
  if (!(distance > 0.0)) return num_levels_ - 1;
  const double level = std::ceil(std::log(max_distance_ / distance) / log_scale_factor_ - 1e-9);
  if (!(level > 0.0)) return 0;
  return level >= num_levels_ - 1 ? num_levels_ - 1 : static_cast<int>(level);
}

// ---- Statistics -------------------------------------------------------------------------------

void MapPoint::IncreaseVisible(int n) {
  std::lock_guard<std::mutex> lock(mutex_features_);
  visible_ += n;
}

void MapPoint::IncreaseFound(int n) {
  std::lock_guard<std::mutex> lock(mutex_features_);
  found_ += n;
}

int MapPoint::visible() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return visible_;
}

int MapPoint::found() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return found_;
}

double MapPoint::FoundRatio() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return visible_ > 0 ? static_cast<double>(found_) / visible_ : 0.0;
}

// ---- Bad, replacement -------------------------------------------------------------------------

void MapPoint::SetBadFlag() {
  std::map<KeyFrameId, ObservationLink> observations;
  {
    std::lock_guard<std::mutex> lock(mutex_features_);
    bad_ = true;
    observations.swap(observations_);
    num_observations_ = 0;
  }
  for (const auto& [kf_id, link] : observations) {
    if (auto kf = link.keyframe.lock()) kf->EraseMapPointMatch(link.index);
  }
}

bool MapPoint::IsBad() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return bad_;
}

void MapPoint::Replace(const std::shared_ptr<MapPoint>& other) {
  CHECK(other != nullptr);
  if (other.get() == this) return;
  std::map<KeyFrameId, ObservationLink> observations;
  int visible = 0, found = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_features_);
    observations.swap(observations_);
    num_observations_ = 0;
    bad_ = true;
    visible = visible_;
    found = found_;
    replaced_by_ = other;
  }
  for (const auto& [kf_id, link] : observations) {
    const std::shared_ptr<KeyFrame> kf = link.keyframe.lock();
    if (kf == nullptr) continue;
    if (!other->IsInKeyFrame(kf_id)) {
      kf->ReplaceMapPointMatch(link.index, other);
      other->AddObservation(kf, link.index);
    } else {
      kf->EraseMapPointMatch(link.index);
    }
  }
  other->IncreaseFound(found);
  other->IncreaseVisible(visible);
  other->ComputeDistinctiveDescriptor();
}

std::shared_ptr<MapPoint> MapPoint::replaced_by() const {
  std::lock_guard<std::mutex> lock(mutex_features_);
  return replaced_by_;
}

void Associate(const std::shared_ptr<KeyFrame>& keyframe, int index,
               const std::shared_ptr<MapPoint>& point) {
  keyframe->AddMapPoint(index, point);
  point->AddObservation(keyframe, index);
}

}  // namespace dfslam
