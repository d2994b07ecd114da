// Searches by projection of the tracker (ORB-SLAM2 ORBmatcher::SearchByProjection, three
// overloads): local map -> frame, last frame -> frame (motion model), keyframe -> frame
// (relocalization).
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dfslam/map/map_point.h"
#include "dfslam/match/searches.h"
#include "match/search_utils.h"

namespace dfslam {

namespace {

using match_internal::BestTwo;
using match_internal::CheckDescriptorType;
using match_internal::kInfiniteDistance;
using match_internal::RotationHistogram;
using match_internal::Row;
using match_internal::RowDistance;

// A frame keypoint already holding a map point that some keyframe observes is not searched
// again (ORB-SLAM2: mvpMapPoints[i] && Observations() > 0), nor one matched earlier in the same
// call (so each keypoint is counted once even for points without observations).
bool TakenByMapPoint(const Frame& frame, const std::vector<char>& matched_now, int i) {
  if (matched_now[i]) return true;
  const std::shared_ptr<MapPoint>& p = frame.map_point(i);
  return p != nullptr && p->NumObservations() > 0;
}

// A predicted level inside the frame's pyramid (points and frames normally share it).
int ClampLevel(int level, const FrameFeatures& features) {
  return std::clamp(level, 0, features.num_levels() - 1);
}

// The point's representative descriptor as a row of D, or null when it has none (yet) or it is
// of another type. Copies the Descriptors (the cv::Mat header shares the data) so the pointer
// stays valid while `holder` lives.
template <class D>
const typename D::Element* PointDescriptor(const MapPoint& point, Descriptors* holder) {
  *holder = point.descriptor();
  if (holder->empty() || !D::Accepts(holder->type)) return nullptr;
  return Row<D>(*holder, 0);
}

template <class D>
int LocalMapImpl(const std::vector<ProjectedMapPoint>& candidates,
                 const SearchThresholds& thresholds, const LocalMapSearchOptions& options,
                 Frame* frame) {
  const FrameFeatures& features = frame->features();
  const Descriptors& descriptors = features.descriptors();
  int matches = 0;
  std::vector<char> matched_now(frame->size(), 0);
  Descriptors point_descriptor;
  for (const ProjectedMapPoint& candidate : candidates) {
    if (candidate.point == nullptr || candidate.point->IsBad()) continue;
    const FrustumProjection& proj = candidate.projection;
    const int level = ClampLevel(proj.predicted_level, features);
    const double base = proj.viewing_cos > 0.998 ? options.narrow_radius : options.wide_radius;
    const double radius = base * options.radius_factor * features.LevelScale(level);
    const std::vector<int> indices =
        features.FeaturesInArea(proj.u, proj.v, radius, level - 1, level);
    if (indices.empty()) continue;
    const typename D::Element* d_point = PointDescriptor<D>(*candidate.point, &point_descriptor);
    if (d_point == nullptr) continue;
    BestTwo best;
    for (int i : indices) {
      if (TakenByMapPoint(*frame, matched_now, i)) continue;
      if (features.HasDepth(i) && std::abs(proj.right_u - features.right_x(i)) > radius) continue;
      best.Add(RowDistance<D>(d_point, Row<D>(descriptors, i)), i, features.undistorted(i).octave);
    }
    if (!(best.best <= thresholds.loose)) continue;
    if (best.best_level == best.second_level && best.best > options.ratio * best.second) continue;
    frame->SetMapPoint(best.best_index, candidate.point);
    matched_now[best.best_index] = 1;
    ++matches;
  }
  return matches;
}

// Removes the matches the rotation histogram rejects; returns how many it removed.
int UndoRejected(const RotationHistogram& histogram, Frame* frame) {
  int removed = 0;
  for (int i : histogram.Rejected()) {
    frame->ClearMapPoint(i);
    ++removed;
  }
  return removed;
}

template <class D>
int FrameToFrameImpl(const Frame& last, const SearchThresholds& thresholds,
                     const FrameToFrameSearchOptions& options, Frame* current) {
  const FrameFeatures& cur = current->features();
  const FrameFeatures& prev = last.features();
  const Descriptors& descriptors = cur.descriptors();
  const Rigid3d cam_from_world = current->cam_from_world();
  // Current camera centre in the last camera's frame: its z tells forward / backward motion.
  const Eigen::Vector3d center_in_last = last.cam_from_world() * current->CameraCenter();
  const bool mono =
      current->sensor() == SensorType::kMonocular || last.sensor() == SensorType::kMonocular;
  const double baseline = cur.camera().Baseline();
  const bool forward = !mono && center_in_last.z() > baseline;
  const bool backward = !mono && -center_in_last.z() > baseline;
  const Camera& camera = cur.camera();

  RotationHistogram histogram;
  int matches = 0;
  std::vector<char> matched_now(current->size(), 0);
  Descriptors point_descriptor;
  for (int i = 0; i < last.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = last.map_point(i);
    if (point == nullptr || last.IsOutlier(i) || point->IsBad()) continue;
    const Eigen::Vector3d in_cam = cam_from_world * point->position();
    if (!(in_cam.z() > 0.0)) continue;
    const Eigen::Vector2d uv = camera.Project(in_cam);
    if (!cur.bounds().Contains(uv.x(), uv.y())) continue;
    const int last_level = prev.undistorted(i).octave;
    const double radius = options.radius * cur.LevelScale(ClampLevel(last_level, cur));
    std::vector<int> indices;
    if (forward) {
      indices = cur.FeaturesInArea(uv.x(), uv.y(), radius, last_level, -1);
    } else if (backward) {
      indices = cur.FeaturesInArea(uv.x(), uv.y(), radius, 0, last_level);
    } else {
      indices = cur.FeaturesInArea(uv.x(), uv.y(), radius, last_level - 1, last_level + 1);
    }
    if (indices.empty()) continue;
    const typename D::Element* d_point = PointDescriptor<D>(*point, &point_descriptor);
    if (d_point == nullptr) continue;
    const double right_u = camera.bf > 0.0 ? camera.RightX(uv.x(), in_cam.z()) : -1.0;
    double best = kInfiniteDistance;
    int best_index = -1;
    for (int j : indices) {
      if (TakenByMapPoint(*current, matched_now, j)) continue;
      if (cur.HasDepth(j) && std::abs(right_u - cur.right_x(j)) > radius) continue;
      const double d = RowDistance<D>(d_point, Row<D>(descriptors, j));
      if (d < best) best = d, best_index = j;
    }
    if (!(best <= thresholds.loose)) continue;
    current->SetMapPoint(best_index, point);
    matched_now[best_index] = 1;
    ++matches;
    if (options.check_orientation) {
      histogram.Add(prev.undistorted(i).angle, cur.undistorted(best_index).angle, best_index);
    }
  }
  if (options.check_orientation) matches -= UndoRejected(histogram, current);
  return matches;
}

template <class D>
int KeyFrameToFrameImpl(const KeyFrame& keyframe,
                        const std::unordered_set<MapPointId>& already_found,
                        const KeyFrameProjectionSearchOptions& options, Frame* current) {
  const FrameFeatures& cur = current->features();
  const FrameFeatures& kf_features = keyframe.features();
  const Descriptors& descriptors = cur.descriptors();
  const Camera& camera = cur.camera();
  const Rigid3d cam_from_world = current->cam_from_world();
  const Eigen::Vector3d center = current->CameraCenter();
  const std::vector<std::shared_ptr<MapPoint>> points = keyframe.MapPointMatches();

  RotationHistogram histogram;
  int matches = 0;
  Descriptors point_descriptor;
  for (size_t i = 0; i < points.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = points[i];
    if (point == nullptr || point->IsBad() || already_found.count(point->id()) > 0) continue;
    const Eigen::Vector3d in_world = point->position();
    const Eigen::Vector3d in_cam = cam_from_world * in_world;
    if (!(in_cam.z() > 0.0)) continue;
    const Eigen::Vector2d uv = camera.Project(in_cam);
    if (!cur.bounds().Contains(uv.x(), uv.y())) continue;
    const double distance = (in_world - center).norm();
    if (distance < point->MinDistanceInvariance() || distance > point->MaxDistanceInvariance()) {
      continue;
    }
    const int level = ClampLevel(point->PredictScale(distance), cur);
    const double radius = options.radius * cur.LevelScale(level);
    const std::vector<int> indices =
        cur.FeaturesInArea(uv.x(), uv.y(), radius, level - 1, level + 1);
    if (indices.empty()) continue;
    const typename D::Element* d_point = PointDescriptor<D>(*point, &point_descriptor);
    if (d_point == nullptr) continue;
    double best = kInfiniteDistance;
    int best_index = -1;
    for (int j : indices) {
      if (current->map_point(j) != nullptr) continue;
      const double d = RowDistance<D>(d_point, Row<D>(descriptors, j));
      if (d < best) best = d, best_index = j;
    }
    if (!(best <= options.max_distance)) continue;
    current->SetMapPoint(best_index, point);
    ++matches;
    if (options.check_orientation) {
      histogram.Add(kf_features.undistorted(static_cast<int>(i)).angle,
                    cur.undistorted(best_index).angle, best_index);
    }
  }
  if (options.check_orientation) matches -= UndoRejected(histogram, current);
  return matches;
}

void CheckArguments(const SearchThresholds& thresholds, const Frame& frame) {
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(frame.HasPose()) << "frame " << frame.index() << " has no pose";
  CheckDescriptorType(frame.features().descriptors(), thresholds.type, "frame");
}

}  // namespace

int SearchLocalMapByProjection(const std::vector<ProjectedMapPoint>& candidates,
                               const SearchThresholds& thresholds,
                               const LocalMapSearchOptions& options, Frame* frame) {
  CHECK(frame != nullptr);
  std::string why;
  CHECK(options.Check(&why)) << "LocalMapSearchOptions: " << why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CheckDescriptorType(frame->features().descriptors(), thresholds.type, "frame");
  if (thresholds.type == DescriptorType::kOrb) {
    return LocalMapImpl<OrbDistance>(candidates, thresholds, options, frame);
  }
  return LocalMapImpl<TFeatDistance>(candidates, thresholds, options, frame);
}

int SearchByProjection(const Frame& last, const SearchThresholds& thresholds,
                       const FrameToFrameSearchOptions& options, Frame* current) {
  CHECK(current != nullptr);
  std::string why;
  CHECK(options.Check(&why)) << "FrameToFrameSearchOptions: " << why;
  CheckArguments(thresholds, *current);
  CHECK(last.HasPose()) << "last frame " << last.index() << " has no pose";
  if (thresholds.type == DescriptorType::kOrb) {
    return FrameToFrameImpl<OrbDistance>(last, thresholds, options, current);
  }
  return FrameToFrameImpl<TFeatDistance>(last, thresholds, options, current);
}

int SearchByProjection(const KeyFrame& keyframe,
                       const std::unordered_set<MapPointId>& already_found,
                       const SearchThresholds& thresholds,
                       const KeyFrameProjectionSearchOptions& options, Frame* current) {
  CHECK(current != nullptr);
  std::string why;
  CHECK(options.Check(&why)) << "KeyFrameProjectionSearchOptions: " << why;
  CheckArguments(thresholds, *current);
  if (thresholds.type == DescriptorType::kOrb) {
    return KeyFrameToFrameImpl<OrbDistance>(keyframe, already_found, options, current);
  }
  return KeyFrameToFrameImpl<TFeatDistance>(keyframe, already_found, options, current);
}

}  // namespace dfslam
