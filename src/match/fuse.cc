// Map point fusion (ORB-SLAM2 ORBmatcher::Fuse(KeyFrame*, vector<MapPoint*>, th)): projects
// points into a keyframe and merges each with the keypoint it lands on, or adds the observation.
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

// Chi-square 95% quantiles for 2 (monocular) and 3 (stereo) degrees of freedom.
constexpr double kChi2Mono = 5.99;
constexpr double kChi2Stereo = 7.8;
// Points seen at more than 60 degrees from their mean viewing direction are not fused.
constexpr double kMinViewingCos = 0.5;

// Where a point projects into the keyframe, if it passes ORB-SLAM2's Fuse visibility tests.
struct FuseProjection {
  Eigen::Vector2d uv;
  double right_u = -1.0;
  int level = 0;
};

bool ProjectForFuse(const MapPoint& point, const Rigid3d& cam_from_world,
                    const Eigen::Vector3d& center, const FrameFeatures& features,
                    FuseProjection* out) {
  const Eigen::Vector3d in_world = point.position();
  const Eigen::Vector3d in_cam = cam_from_world * in_world;
  if (!(in_cam.z() > 0.0)) return false;
  const Camera& camera = features.camera();
  out->uv = camera.Project(in_cam);
  if (!features.bounds().Contains(out->uv.x(), out->uv.y())) return false;
  out->right_u = camera.bf > 0.0 ? camera.RightX(out->uv.x(), in_cam.z()) : -1.0;
  const Eigen::Vector3d ray = in_world - center;
  const double distance = ray.norm();
  if (distance < point.MinDistanceInvariance() || distance > point.MaxDistanceInvariance()) {
    return false;
  }
  if (ray.dot(point.normal()) < kMinViewingCos * distance) return false;
  out->level = std::clamp(point.PredictScale(distance), 0, features.num_levels() - 1);
  return true;
}

// The keypoint in the window at the predicted level (or one below) with the least distance
// whose reprojection error passes the chi-square gate; -1 if none below `strict`.
template <class D>
int BestKeypointForFuse(const FrameFeatures& features, const FuseProjection& proj,
                        const typename D::Element* d_point, double radius, double strict) {
  const Descriptors& descriptors = features.descriptors();
  double best = kInfiniteDistance;
  int best_index = -1;
  for (int i : features.FeaturesInArea(proj.uv.x(), proj.uv.y(), radius)) {
    const cv::KeyPoint& kp = features.undistorted(i);
    if (kp.octave < proj.level - 1 || kp.octave > proj.level) continue;
    const double ex = proj.uv.x() - kp.pt.x;
    const double ey = proj.uv.y() - kp.pt.y;
    double e2 = ex * ex + ey * ey;
    double gate = kChi2Mono;
    if (features.HasDepth(i)) {
      const double er = proj.right_u - features.right_x(i);
      e2 += er * er;
      gate = kChi2Stereo;
    }
    if (e2 * features.InvLevelSigma2(kp.octave) > gate) continue;
    const double d = RowDistance<D>(d_point, Row<D>(descriptors, i));
    if (d < best) best = d, best_index = i;
  }
  return best <= strict ? best_index : -1;
}

// Merges `point` into keypoint `index` of `keyframe`: with a (live) point there, the one with
// more observations survives and the other is erased from the map; otherwise associates.
void FuseInto(const std::shared_ptr<KeyFrame>& keyframe, int index,
              const std::shared_ptr<MapPoint>& point, Map* map) {
  const std::shared_ptr<MapPoint> existing = keyframe->GetMapPoint(index);
  if (existing != nullptr && existing != point && !existing->IsBad()) {
    const bool keep_existing = existing->NumObservations() > point->NumObservations();
    const std::shared_ptr<MapPoint>& survivor = keep_existing ? existing : point;
    const std::shared_ptr<MapPoint>& loser = keep_existing ? point : existing;
    loser->Replace(survivor);
    if (map != nullptr) map->EraseMapPoint(loser->id());
    return;
  }
  Associate(keyframe, index, point);
}

template <class D>
int FuseImpl(const std::shared_ptr<KeyFrame>& keyframe,
             const std::vector<std::shared_ptr<MapPoint>>& points,
             const SearchThresholds& thresholds, const FuseOptions& options, Map* map) {
  const FrameFeatures& features = keyframe->features();
  const Rigid3d cam_from_world = keyframe->cam_from_world();
  const Eigen::Vector3d center = keyframe->CameraCenter();
  int fused = 0;
  Descriptors point_descriptor;
  for (const std::shared_ptr<MapPoint>& point : points) {
    if (point == nullptr || point->IsBad() || point->IsInKeyFrame(keyframe->id())) continue;
    FuseProjection proj;
    if (!ProjectForFuse(*point, cam_from_world, center, features, &proj)) continue;
    point_descriptor = point->descriptor();
    if (point_descriptor.empty() || !D::Accepts(point_descriptor.type)) continue;
    const double radius = options.radius * features.LevelScale(proj.level);
    const int index = BestKeypointForFuse<D>(features, proj, Row<D>(point_descriptor, 0), radius,
                                             thresholds.strict);
    if (index < 0) continue;
    FuseInto(keyframe, index, point, map);
    ++fused;
  }
  return fused;
}

}  // namespace

int Fuse(const std::shared_ptr<KeyFrame>& keyframe,
         const std::vector<std::shared_ptr<MapPoint>>& points, const SearchThresholds& thresholds,
         const FuseOptions& options, Map* map) {
  CHECK(keyframe != nullptr);
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(options.Check(&why)) << "FuseOptions: " << why;
  CheckDescriptorType(keyframe->features().descriptors(), thresholds.type, "keyframe");
  if (thresholds.type == DescriptorType::kOrb) {
    return FuseImpl<OrbDistance>(keyframe, points, thresholds, options, map);
  }
  return FuseImpl<TFeatDistance>(keyframe, points, thresholds, options, map);
}

}  // namespace dfslam
