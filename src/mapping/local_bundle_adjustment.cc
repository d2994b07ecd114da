// Local BA driver (ORB-SLAM2 Optimizer::LocalBundleAdjustment): Map -> plain optim data ->
// BundleAdjust -> write back under Map::update_mutex().
#include <map>
#include <mutex>
#include <set>

#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

struct Problem {
  std::vector<Rigid3d> poses;
  std::vector<bool> pose_fixed;
  std::vector<Eigen::Vector3d> points;
  std::vector<ReprojectionObservation> observations;
  // For each observation: the keyframe (index into the window's pose order) and the point.
  std::vector<std::shared_ptr<KeyFrame>> observation_keyframes;
};

Problem BuildProblem(const LocalBundleAdjustmentWindow& window) {
  Problem problem;
  std::map<KeyFrameId, int> pose_index;
  auto add_pose = [&](const std::shared_ptr<KeyFrame>& kf, bool fixed) {
    pose_index[kf->id()] = static_cast<int>(problem.poses.size());
    problem.poses.push_back(kf->cam_from_world());
    problem.pose_fixed.push_back(fixed);
  };
  for (size_t k = 0; k < window.local_keyframes.size(); ++k) {
    add_pose(window.local_keyframes[k], window.local_fixed[k]);
  }
  for (const auto& kf : window.fixed_keyframes) add_pose(kf, true);

  for (const auto& point : window.points) {
    const int point_index = static_cast<int>(problem.points.size());
    problem.points.push_back(point->position());
    for (const Observation& obs : point->Observations()) {
      const auto it = pose_index.find(obs.keyframe->id());
      if (it == pose_index.end() || obs.keyframe->IsBad()) continue;
      const FrameFeatures& f = obs.keyframe->features();
      const cv::KeyPoint& kp = f.undistorted(obs.index);
      ReprojectionObservation o;
      o.pose_index = it->second;
      o.point_index = point_index;
      o.pixel = Eigen::Vector2d(kp.pt.x, kp.pt.y);
      // A near RGB-D point can have a negative virtual right x; optim reads < 0 as monocular,
      // so such an observation enters with its 2-D residual only.
      o.right_x = f.HasDepth(obs.index) ? f.right_x(obs.index) : -1.0;
      o.octave = kp.octave;
      problem.observations.push_back(o);
      problem.observation_keyframes.push_back(obs.keyframe);
    }
  }
  return problem;
}

std::vector<double> LevelSigma2Of(const FrameFeatures& features) {
  std::vector<double> sigma2(features.num_levels());
  for (int l = 0; l < features.num_levels(); ++l) sigma2[l] = features.LevelSigma2(l);
  return sigma2;
}

}  // namespace

LocalBundleAdjustmentWindow CollectLocalBundleAdjustmentWindow(
    const std::shared_ptr<KeyFrame>& keyframe, const Map& map) {
  CHECK(keyframe != nullptr);
  LocalBundleAdjustmentWindow window;
  std::set<KeyFrameId> local_ids;
  if (!keyframe->IsBad()) {
    window.local_keyframes.push_back(keyframe);
    local_ids.insert(keyframe->id());
  }
  for (const auto& kf : keyframe->OrderedCovisibles()) {
    if (!kf->IsBad() && local_ids.insert(kf->id()).second) window.local_keyframes.push_back(kf);
  }
  std::map<MapPointId, std::shared_ptr<MapPoint>> points;
  for (const auto& kf : window.local_keyframes) {
    for (const auto& p : kf->MapPointMatches()) {
      if (p != nullptr && !p->IsBad()) points.emplace(p->id(), p);
    }
  }
  std::map<KeyFrameId, std::shared_ptr<KeyFrame>> fixed;
  for (const auto& [id, p] : points) {
    window.points.push_back(p);
    for (const Observation& obs : p->Observations()) {
      if (local_ids.count(obs.keyframe->id()) == 0 && !obs.keyframe->IsBad()) {
        fixed.emplace(obs.keyframe->id(), obs.keyframe);
      }
    }
  }
  for (const auto& [id, kf] : fixed) window.fixed_keyframes.push_back(kf);
  for (const auto& kf : window.local_keyframes) {
    window.local_fixed.push_back(IsOriginKeyFrame(*kf, map));
    if (!window.local_fixed.back()) ++window.num_free_keyframes;
  }
  return window;
}

LocalBundleAdjustmentSummary LocalBundleAdjustment(const std::shared_ptr<KeyFrame>& keyframe,
                                                   const BundleAdjustmentOptions& options,
                                                   Map* map) {
  CHECK(keyframe != nullptr && map != nullptr);
  LocalBundleAdjustmentSummary summary;
  const LocalBundleAdjustmentWindow window = CollectLocalBundleAdjustmentWindow(keyframe, *map);
  summary.local_keyframes = static_cast<int>(window.local_keyframes.size());
  summary.fixed_keyframes = static_cast<int>(window.fixed_keyframes.size());
  summary.points = static_cast<int>(window.points.size());
  if (window.num_free_keyframes == 0 || window.points.empty()) return summary;
  if (options.abort != nullptr && options.abort->load()) return summary;

  Problem problem = BuildProblem(window);
  summary.observations = static_cast<int>(problem.observations.size());
  if (problem.observations.empty()) return summary;
  std::vector<bool> outlier;
  summary.result =
      BundleAdjust(keyframe->camera(), LevelSigma2Of(keyframe->features()), &problem.poses,
                   problem.pose_fixed, &problem.points, problem.observations, &outlier, options);
  summary.ran = true;

  std::lock_guard<std::mutex> lock(map->update_mutex());
  for (size_t o = 0; o < problem.observations.size(); ++o) {
    if (!outlier[o]) continue;
    const std::shared_ptr<MapPoint>& point = window.points[problem.observations[o].point_index];
    const std::shared_ptr<KeyFrame>& kf = problem.observation_keyframes[o];
    kf->EraseMapPointMatch(*point);
    point->EraseObservation(*kf);
    ++summary.observations_erased;
  }
  for (size_t k = 0; k < window.local_keyframes.size(); ++k) {
    if (!problem.pose_fixed[k]) window.local_keyframes[k]->SetPose(problem.poses[k]);
  }
  for (size_t p = 0; p < window.points.size(); ++p) {
    const std::shared_ptr<MapPoint>& point = window.points[p];
    if (point->IsBad()) {
      map->EraseMapPoint(point->id());
      ++summary.points_erased;
      continue;
    }
    point->SetPosition(problem.points[p]);
    point->UpdateNormalAndDepth();
  }
  VLOG(2) << "local BA of keyframe " << keyframe->id() << ": " << window.num_free_keyframes
          << " free / " << window.fixed_keyframes.size() << " fixed keyframes, "
          << window.points.size() << " points, " << summary.observations_erased
          << " outlier observations, " << summary.result.seconds << " s";
  return summary;
}

}  // namespace dfslam
