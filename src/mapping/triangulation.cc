// CreateNewMapPoints and its checks (ORB-SLAM2 LocalMapping::CreateNewMapPoints).
#include <algorithm>
#include <cmath>

#include "dfslam/geometry/two_view.h"
#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

// What the checks need of one keyframe, read once per keyframe pair.
struct View {
  const KeyFrame* keyframe = nullptr;
  const FrameFeatures* features = nullptr;
  Rigid3d cam_from_world;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 4> projection;  // K [R | t]

  explicit View(const KeyFrame& kf)
      : keyframe(&kf), features(&kf.features()), cam_from_world(kf.cam_from_world()) {
    center = cam_from_world.Inverse().translation;
    projection = kf.camera().K() * cam_from_world.ToMatrix3x4();
  }

  // Viewing ray of keypoint i in world orientation (not normalised).
  Eigen::Vector3d Ray(int i) const {
    const Camera& c = features->camera();
    const cv::Point2f& p = features->undistorted(i).pt;
    const Eigen::Vector3d in_cam((p.x - c.cx) / c.fx, (p.y - c.cy) / c.fy, 1.0);
    return cam_from_world.rotation.conjugate() * in_cam;
  }

  // cos of the parallax a stereo measurement of keypoint i gives (2 atan(b / 2 / depth)); a value
  // above any ray parallax (2) for keypoints without depth.
  double StereoCosParallax(int i) const {
    if (!features->HasDepth(i)) return 2.0;
    const double baseline = features->camera().Baseline();
    return std::cos(2.0 * std::atan2(0.5 * baseline, features->depth(i)));
  }

  // Depth in front of the camera and the reprojection test of keypoint i.
  bool Reprojects(const Eigen::Vector3d& point_in_world, int i,
                  const TriangulationChecks& checks) const {
    const Eigen::Vector3d in_cam = cam_from_world * point_in_world;
    if (!(in_cam.z() > 0.0)) return false;
    const Camera& c = features->camera();
    const cv::KeyPoint& kp = features->undistorted(i);
    const double inv_z = 1.0 / in_cam.z();
    const double u = c.fx * in_cam.x() * inv_z + c.cx;
    const double v = c.fy * in_cam.y() * inv_z + c.cy;
    const double du = u - kp.pt.x, dv = v - kp.pt.y;
    const double sigma2 = features->LevelSigma2(kp.octave);
    if (!features->HasDepth(i)) return du * du + dv * dv <= checks.chi2_mono * sigma2;
    const double dr = (u - c.bf * inv_z) - features->right_x(i);
    return du * du + dv * dv + dr * dr <= checks.chi2_stereo * sigma2;
  }
};

std::optional<Eigen::Vector3d> Triangulate(const View& view1, int index1, const View& view2,
                                           int index2, const TriangulationChecks& checks) {
  const Eigen::Vector3d ray1 = view1.Ray(index1);
  const Eigen::Vector3d ray2 = view2.Ray(index2);
  const double cos_rays = ray1.dot(ray2) / (ray1.norm() * ray2.norm());
  const bool stereo1 = view1.features->HasDepth(index1);
  const bool stereo2 = view2.features->HasDepth(index2);
  // ORB-SLAM2 computes only the first stereo parallax when both keypoints have depth.
  const double cos_stereo1 = view1.StereoCosParallax(index1);
  const double cos_stereo2 = stereo1 ? 2.0 : view2.StereoCosParallax(index2);
  const double cos_stereo = std::min(cos_stereo1, cos_stereo2);

  Eigen::Vector3d point;
  if (cos_rays < cos_stereo && cos_rays > 0.0 &&
      (stereo1 || stereo2 || cos_rays < checks.max_cos_parallax)) {
    const cv::Point2f& p1 = view1.features->undistorted(index1).pt;
    const cv::Point2f& p2 = view2.features->undistorted(index2).pt;
    point = TriangulateDlt(view1.projection, view2.projection, Eigen::Vector2d(p1.x, p1.y),
                           Eigen::Vector2d(p2.x, p2.y));
    if (!point.allFinite()) return std::nullopt;
  } else if (stereo1 && cos_stereo1 < cos_stereo2) {
    point = *view1.keyframe->UnprojectStereo(index1);
  } else if (stereo2 && cos_stereo2 < cos_stereo1) {
    point = *view2.keyframe->UnprojectStereo(index2);
  } else {
    return std::nullopt;  // no stereo and too little parallax
  }

  if (!view1.Reprojects(point, index1, checks) || !view2.Reprojects(point, index2, checks)) {
    return std::nullopt;
  }

  // Scale consistency: the distance ratio must agree with the pyramid-level ratio.
  const double distance1 = (point - view1.center).norm();
  const double distance2 = (point - view2.center).norm();
  if (!(distance1 > 0.0) || !(distance2 > 0.0)) return std::nullopt;
  const double ratio_distance = distance2 / distance1;
  const double ratio_octave =
      view1.features->LevelScale(view1.features->undistorted(index1).octave) /
      view2.features->LevelScale(view2.features->undistorted(index2).octave);
  const double factor = checks.scale_consistency * view1.features->scale_factor();
  if (ratio_distance * factor < ratio_octave || ratio_distance > ratio_octave * factor) {
    return std::nullopt;
  }
  return point;
}

int CreateFromMatches(const std::shared_ptr<KeyFrame>& keyframe1, const View& view1,
                      const std::shared_ptr<KeyFrame>& keyframe2, const View& view2,
                      const std::vector<std::pair<int, int>>& matches,
                      const TriangulationChecks& checks, Map* map, RecentMapPoints* recent) {
  int created = 0;
  for (const auto& [index1, index2] : matches) {
    CHECK(index1 >= 0 && index1 < keyframe1->size());
    CHECK(index2 >= 0 && index2 < keyframe2->size());
    if (keyframe1->GetMapPoint(index1) != nullptr || keyframe2->GetMapPoint(index2) != nullptr) {
      continue;  // taken by a point made meanwhile
    }
    const std::optional<Eigen::Vector3d> point_in_world =
        Triangulate(view1, index1, view2, index2, checks);
    if (!point_in_world) continue;
    std::shared_ptr<MapPoint> point = map->NewMapPoint(*point_in_world, keyframe1);
    Associate(keyframe1, index1, point);
    Associate(keyframe2, index2, point);
    point->ComputeDistinctiveDescriptor();
    point->UpdateNormalAndDepth();
    map->AddMapPoint(point);
    if (recent != nullptr) recent->push_back(std::move(point));
    ++created;
  }
  return created;
}

}  // namespace

std::optional<Eigen::Vector3d> TriangulateMatch(const KeyFrame& keyframe1, int index1,
                                                const KeyFrame& keyframe2, int index2,
                                                const TriangulationChecks& checks) {
  CHECK(index1 >= 0 && index1 < keyframe1.size());
  CHECK(index2 >= 0 && index2 < keyframe2.size());
  return Triangulate(View(keyframe1), index1, View(keyframe2), index2, checks);
}

int CreateMapPointsFromMatches(const std::shared_ptr<KeyFrame>& keyframe1,
                               const std::shared_ptr<KeyFrame>& keyframe2,
                               const std::vector<std::pair<int, int>>& matches,
                               const TriangulationChecks& checks, Map* map,
                               RecentMapPoints* recent) {
  CHECK(keyframe1 != nullptr && keyframe2 != nullptr && map != nullptr);
  return CreateFromMatches(keyframe1, View(*keyframe1), keyframe2, View(*keyframe2), matches,
                           checks, map, recent);
}

int CreateNewMapPoints(const std::shared_ptr<KeyFrame>& keyframe,
                       const LocalMappingOptions& options, Map* map, RecentMapPoints* recent,
                       const InterruptCheck& interrupt, const TriangulationChecks& checks) {
  CHECK(keyframe != nullptr && map != nullptr);
  const bool monocular = options.sensor == SensorType::kMonocular;
  const int num_neighbours =
      monocular ? options.triangulation_neighbours_mono : options.triangulation_neighbours;
  const std::vector<std::shared_ptr<KeyFrame>> neighbours =
      keyframe->BestCovisibles(num_neighbours);
  TriangulationSearchOptions search;
  search.ratio = options.triangulation_ratio;
  search.check_orientation = false;  // ORB-SLAM2 builds this matcher with checkOri = false
  if (!keyframe->HasBow()) {
    LOG(WARNING) << "CreateNewMapPoints: keyframe " << keyframe->id() << " has no BoW; skipped";
    return 0;
  }
  const View view1(*keyframe);
  int created = 0;
  for (size_t n = 0; n < neighbours.size(); ++n) {
    if (n > 0 && interrupt && interrupt()) break;
    const std::shared_ptr<KeyFrame>& neighbour = neighbours[n];
    // SearchForTriangulation needs both BoW vectors; a neighbour still waiting in the queue may
    // not have one yet (ORB-SLAM2's initialiser computes them before inserting).
    if (neighbour->IsBad() || !neighbour->HasBow()) continue;
    const View view2(*neighbour);
    const double baseline = (view2.center - view1.center).norm();
    if (!monocular) {
      if (baseline < neighbour->camera().Baseline()) continue;
    } else {
      const double median_depth = neighbour->SceneMedianDepth();
      if (!(median_depth > 0.0) || baseline / median_depth < checks.min_baseline_depth_ratio) {
        continue;
      }
    }
    const Eigen::Matrix3d fundamental2_from_1 =
        FundamentalFromPoses(view1.cam_from_world, view2.cam_from_world, keyframe->camera());
    const std::vector<std::pair<int, int>> matches = SearchForTriangulation(
        *keyframe, *neighbour, fundamental2_from_1, options.thresholds, search);
    created += CreateFromMatches(keyframe, view1, neighbour, view2, matches, checks, map, recent);
  }
  VLOG(2) << "keyframe " << keyframe->id() << ": " << created << " new points from "
          << neighbours.size() << " neighbours";
  return created;
}

}  // namespace dfslam
