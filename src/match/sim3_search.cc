// Searches of loop closing that project with a similarity (ORB-SLAM2 ORBmatcher::SearchBySim3,
// SearchByProjection(KeyFrame*, Scw, ...) and Fuse(KeyFrame*, Scw, ...)).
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

using match_internal::CheckDescriptorType;
using match_internal::kInfiniteDistance;
using match_internal::Row;
using match_internal::RowDistance;

// Points seen at more than 60 degrees from their mean viewing direction are not matched.
constexpr double kMinViewingCos = 0.5;

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

// Where a point lands in a keyframe and at which pyramid level it should appear there.
struct Landing {
  Eigen::Vector2d uv{0, 0};
  int level = 0;
};

// Projects a point given in the target camera frame; `distance` is its distance to that camera
// (the scale-invariance test), and the point's predicted level there is returned in *out.
bool LandInImage(const MapPoint& point, const Eigen::Vector3d& in_cam, double distance,
                 const FrameFeatures& features, Landing* out) {
  if (!(in_cam.z() > 0.0)) return false;
  out->uv = features.camera().Project(in_cam);
  if (!features.bounds().Contains(out->uv.x(), out->uv.y())) return false;
  if (distance < point.MinDistanceInvariance() || distance > point.MaxDistanceInvariance()) {
    return false;
  }
  out->level = std::clamp(point.PredictScale(distance), 0, features.num_levels() - 1);
  return true;
}

// As LandInImage for a world point seen by a camera with a similarity pose, plus the viewing-
// angle test against the point's normal.
bool LandWorldPoint(const MapPoint& point, const Rigid3d& cam_from_world,
                    const Eigen::Vector3d& center, const FrameFeatures& features, Landing* out) {
  const Eigen::Vector3d in_world = point.position();
  const Eigen::Vector3d ray = in_world - center;
  const double distance = ray.norm();
  if (!LandInImage(point, cam_from_world * in_world, distance, features, out)) return false;
  return ray.dot(point.normal()) >= kMinViewingCos * distance;
}

// The keypoint in the window at the landing level or the one below with the least distance to
// `d`, skipping keypoints for which skip(i) is true; (-1, inf) if none.
template <class D, class Skip>
std::pair<int, double> BestInWindow(const FrameFeatures& features, const Landing& landing,
                                    double radius, const typename D::Element* d, Skip&& skip) {
  const Descriptors& descriptors = features.descriptors();
  double best = kInfiniteDistance;
  int best_index = -1;
  const double r = radius * features.LevelScale(landing.level);
  for (int i : features.FeaturesInArea(landing.uv.x(), landing.uv.y(), r)) {
    const int octave = features.undistorted(i).octave;
    if (octave < landing.level - 1 || octave > landing.level) continue;
    if (skip(i)) continue;
    const double distance = RowDistance<D>(d, Row<D>(descriptors, i));
    if (distance < best) best = distance, best_index = i;
  }
  return {best_index, best};
}

// For every point of `from` (not flagged in `already`), the keypoint of `to` it matches when
// projected with to_from_from (camera frames), or -1.
template <class D>
std::vector<int> ProjectKeyFramePoints(const KeyFrame& from, const KeyFrame& to,
                                       const Sim3d& to_from_from, const std::vector<char>& already,
                                       const SearchThresholds& thresholds, double radius) {
  const std::vector<std::shared_ptr<MapPoint>> points = from.MapPointMatches();
  const Rigid3d from_cam_from_world = from.cam_from_world();
  const FrameFeatures& features = to.features();
  std::vector<int> match(points.size(), -1);
  Descriptors descriptor;
  for (size_t i = 0; i < points.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = points[i];
    if (point == nullptr || point->IsBad() || already[i]) continue;
    const Eigen::Vector3d in_to = to_from_from * (from_cam_from_world * point->position());
    Landing landing;
    if (!LandInImage(*point, in_to, in_to.norm(), features, &landing)) continue;
    descriptor = point->descriptor();
    if (descriptor.empty() || !D::Accepts(descriptor.type)) continue;
    const auto [index, distance] = BestInWindow<D>(features, landing, radius, Row<D>(descriptor, 0),
                                                   [](int) { return false; });
    if (index >= 0 && distance <= thresholds.loose) match[i] = index;
  }
  return match;
}

template <class D>
int SearchBySim3Impl(const KeyFrame& keyframe1, const KeyFrame& keyframe2,
                     const Sim3d& cam1_from_cam2, const SearchThresholds& thresholds,
                     const Sim3SearchOptions& options,
                     std::vector<std::shared_ptr<MapPoint>>* matches) {
  std::vector<char> already1(keyframe1.size(), 0), already2(keyframe2.size(), 0);
  for (int i1 = 0; i1 < keyframe1.size(); ++i1) {
    const std::shared_ptr<MapPoint>& p = (*matches)[i1];
    if (p == nullptr) continue;
    already1[i1] = 1;
    const int i2 = p->IndexInKeyFrame(keyframe2.id());
    if (i2 >= 0 && i2 < keyframe2.size()) already2[i2] = 1;
  }
  const std::vector<int> match12 = ProjectKeyFramePoints<D>(
      keyframe1, keyframe2, cam1_from_cam2.Inverse(), already1, thresholds, options.radius);
  const std::vector<int> match21 = ProjectKeyFramePoints<D>(keyframe2, keyframe1, cam1_from_cam2,
                                                            already2, thresholds, options.radius);
  const std::vector<std::shared_ptr<MapPoint>> points2 = keyframe2.MapPointMatches();
  int added = 0;
  for (int i1 = 0; i1 < keyframe1.size(); ++i1) {
    const int i2 = match12[i1];
    if (i2 < 0 || match21[i2] != i1 || (*matches)[i1] != nullptr) continue;
    (*matches)[i1] = points2[i2];
    ++added;
  }
  return added;
}

template <class D>
int SearchByProjectionImpl(const KeyFrame& keyframe, const Sim3d& cam_from_world,
                           const std::vector<std::shared_ptr<MapPoint>>& points,
                           const SearchThresholds& thresholds,
                           const Sim3ProjectionSearchOptions& options,
                           std::vector<std::shared_ptr<MapPoint>>* matches) {
  const Rigid3d rigid(cam_from_world.rotation, cam_from_world.translation / cam_from_world.scale);
  const Eigen::Vector3d center = rigid.Inverse().translation;
  const FrameFeatures& features = keyframe.features();
  std::unordered_set<MapPointId> already;
  for (const auto& p : *matches) {
    if (p != nullptr) already.insert(p->id());
  }
  int added = 0;
  Descriptors descriptor;
  for (const std::shared_ptr<MapPoint>& point : points) {
    if (point == nullptr || point->IsBad() || already.count(point->id()) > 0) continue;
    Landing landing;
    if (!LandWorldPoint(*point, rigid, center, features, &landing)) continue;
    descriptor = point->descriptor();
    if (descriptor.empty() || !D::Accepts(descriptor.type)) continue;
    const auto [index, distance] =
        BestInWindow<D>(features, landing, options.radius, Row<D>(descriptor, 0),
                        [matches](int i) { return (*matches)[i] != nullptr; });
    if (index < 0 || !(distance <= thresholds.strict)) continue;
    (*matches)[index] = point;
    already.insert(point->id());
    ++added;
  }
  return added;
}

template <class D>
int FuseBySim3Impl(const std::shared_ptr<KeyFrame>& keyframe, const Sim3d& cam_from_world,
                   const std::vector<std::shared_ptr<MapPoint>>& points,
                   const SearchThresholds& thresholds, const FuseOptions& options,
                   std::vector<std::shared_ptr<MapPoint>>* replace) {
  const Rigid3d rigid(cam_from_world.rotation, cam_from_world.translation / cam_from_world.scale);
  const Eigen::Vector3d center = rigid.Inverse().translation;
  const FrameFeatures& features = keyframe->features();
  replace->assign(points.size(), nullptr);
  int fused = 0;
  Descriptors descriptor;
  for (size_t k = 0; k < points.size(); ++k) {
    const std::shared_ptr<MapPoint>& point = points[k];
    if (point == nullptr || point->IsBad() || point->IsInKeyFrame(keyframe->id())) continue;
    Landing landing;
    if (!LandWorldPoint(*point, rigid, center, features, &landing)) continue;
    descriptor = point->descriptor();
    if (descriptor.empty() || !D::Accepts(descriptor.type)) continue;
    const auto [index, distance] = BestInWindow<D>(
        features, landing, options.radius, Row<D>(descriptor, 0), [](int) { return false; });
    if (index < 0 || !(distance <= thresholds.strict)) continue;
    const std::shared_ptr<MapPoint> existing = keyframe->GetMapPoint(index);
    if (existing != nullptr && !existing->IsBad()) {
      if (existing != point) (*replace)[k] = existing;
    } else {
      Associate(keyframe, index, point);
    }
    ++fused;
  }
  return fused;
}

void CheckThresholds(const SearchThresholds& thresholds) {
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
}

}  // namespace

bool Sim3SearchOptions::Check(std::string* why) const {
  if (!(radius > 0.0)) return Fail(why, "Sim3SearchOptions.radius must be > 0");
  return true;
}

bool Sim3ProjectionSearchOptions::Check(std::string* why) const {
  if (!(radius > 0.0)) return Fail(why, "Sim3ProjectionSearchOptions.radius must be > 0");
  return true;
}

int SearchBySim3(const KeyFrame& keyframe1, const KeyFrame& keyframe2, const Sim3d& cam1_from_cam2,
                 const SearchThresholds& thresholds, const Sim3SearchOptions& options,
                 std::vector<std::shared_ptr<MapPoint>>* matches) {
  CHECK(matches != nullptr);
  CHECK_EQ(static_cast<int>(matches->size()), keyframe1.size());
  CheckThresholds(thresholds);
  std::string why;
  CHECK(options.Check(&why)) << why;
  CheckDescriptorType(keyframe1.features().descriptors(), thresholds.type, "keyframe1");
  CheckDescriptorType(keyframe2.features().descriptors(), thresholds.type, "keyframe2");
  if (thresholds.type == DescriptorType::kOrb) {
    return SearchBySim3Impl<OrbDistance>(keyframe1, keyframe2, cam1_from_cam2, thresholds, options,
                                         matches);
  }
  return SearchBySim3Impl<TFeatDistance>(keyframe1, keyframe2, cam1_from_cam2, thresholds, options,
                                         matches);
}

int SearchByProjection(const KeyFrame& keyframe, const Sim3d& cam_from_world,
                       const std::vector<std::shared_ptr<MapPoint>>& points,
                       const SearchThresholds& thresholds,
                       const Sim3ProjectionSearchOptions& options,
                       std::vector<std::shared_ptr<MapPoint>>* matches) {
  CHECK(matches != nullptr);
  CHECK_EQ(static_cast<int>(matches->size()), keyframe.size());
  CheckThresholds(thresholds);
  std::string why;
  CHECK(options.Check(&why)) << why;
  CheckDescriptorType(keyframe.features().descriptors(), thresholds.type, "keyframe");
  if (thresholds.type == DescriptorType::kOrb) {
    return SearchByProjectionImpl<OrbDistance>(keyframe, cam_from_world, points, thresholds,
                                               options, matches);
  }
  return SearchByProjectionImpl<TFeatDistance>(keyframe, cam_from_world, points, thresholds,
                                               options, matches);
}

int FuseBySim3(const std::shared_ptr<KeyFrame>& keyframe, const Sim3d& cam_from_world,
               const std::vector<std::shared_ptr<MapPoint>>& points,
               const SearchThresholds& thresholds, const FuseOptions& options,
               std::vector<std::shared_ptr<MapPoint>>* replace) {
  CHECK(keyframe != nullptr);
  CHECK(replace != nullptr);
  CheckThresholds(thresholds);
  std::string why;
  CHECK(options.Check(&why)) << "FuseOptions: " << why;
  CheckDescriptorType(keyframe->features().descriptors(), thresholds.type, "keyframe");
  if (thresholds.type == DescriptorType::kOrb) {
    return FuseBySim3Impl<OrbDistance>(keyframe, cam_from_world, points, thresholds, options,
                                       replace);
  }
  return FuseBySim3Impl<TFeatDistance>(keyframe, cam_from_world, points, thresholds, options,
                                       replace);
}

}  // namespace dfslam
