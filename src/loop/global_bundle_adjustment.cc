// Global BA after a loop correction (ORB-SLAM2 LoopClosing::RunGlobalBundleAdjustment): solve on
// a snapshot of the map, then write back with the spanning-tree propagation to keyframes and
// points created while it ran.
#include <deque>
#include <mutex>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

// Keyframes fixed in the global BA: the map's origins, or the oldest keyframe without any.
std::set<KeyFrameId> FixedKeyFrames(const Map& map,
                                    const std::vector<std::shared_ptr<KeyFrame>>& keyframes) {
  std::set<KeyFrameId> fixed;
  for (const auto& kf : map.KeyFrameOrigins()) {
    if (kf != nullptr) fixed.insert(kf->id());
  }
  if (fixed.empty() && !keyframes.empty()) fixed.insert(keyframes.front()->id());
  return fixed;
}

}  // namespace

GlobalBundleAdjustmentResult RunGlobalBundleAdjustment(const Map& map,
                                                       const BundleAdjustmentOptions& options) {
  GlobalBundleAdjustmentResult result;
  std::map<KeyFrameId, int> pose_index;
  for (const auto& kf : map.KeyFrames()) {
    if (kf->IsBad()) continue;
    pose_index[kf->id()] = static_cast<int>(result.keyframes.size());
    result.keyframes.push_back(kf);
    result.cam_from_world.push_back(kf->cam_from_world());
  }
  if (result.keyframes.size() < 2) return result;
  const std::set<KeyFrameId> fixed_ids = FixedKeyFrames(map, result.keyframes);
  std::vector<bool> fixed(result.keyframes.size(), false);
  for (size_t k = 0; k < result.keyframes.size(); ++k) {
    fixed[k] = fixed_ids.count(result.keyframes[k]->id()) > 0;
  }

  std::vector<ReprojectionObservation> observations;
  for (const auto& point : map.MapPoints()) {
    if (point->IsBad()) continue;
    const int point_index = static_cast<int>(result.points.size());
    int added = 0;
    for (const Observation& obs : point->Observations()) {
      const auto it = pose_index.find(obs.keyframe->id());
      if (it == pose_index.end()) continue;
      const FrameFeatures& f = obs.keyframe->features();
      const cv::KeyPoint& kp = f.undistorted(obs.index);
      ReprojectionObservation o;
      o.pose_index = it->second;
      o.point_index = point_index;
      o.pixel = Eigen::Vector2d(kp.pt.x, kp.pt.y);
      // Negative virtual right x (near RGB-D points) would read as monocular anyway.
      o.right_x = f.HasDepth(obs.index) && f.right_x(obs.index) >= 0.0 ? f.right_x(obs.index) : -1.0;
      o.octave = kp.octave;
      observations.push_back(o);
      ++added;
    }
    if (added == 0) continue;
    result.points.push_back(point);
    result.point_in_world.push_back(point->position());
  }
  const FrameFeatures& f0 = result.keyframes.front()->features();
  std::vector<double> sigma2(f0.num_levels());
  for (int l = 0; l < f0.num_levels(); ++l) sigma2[l] = f0.LevelSigma2(l);
  result.summary = BundleAdjust(result.keyframes.front()->camera(), sigma2, &result.cam_from_world,
                                fixed, &result.point_in_world, observations, nullptr, options);
  result.aborted = result.summary.aborted;
  VLOG(1) << "global BA: " << result.keyframes.size() << " keyframes, " << result.points.size()
          << " points, " << result.summary.num_iterations() << " iterations"
          << (result.aborted ? " (aborted)" : "");
  return result;
}

int ApplyGlobalBundleAdjustment(const GlobalBundleAdjustmentResult& result, Map* map) {
  CHECK(map != nullptr);
  std::lock_guard<std::mutex> lock(map->update_mutex());
  std::map<KeyFrameId, Rigid3d> refined;
  for (size_t k = 0; k < result.keyframes.size(); ++k) {
    refined[result.keyframes[k]->id()] = result.cam_from_world[k];
  }
  // Keyframes created meanwhile follow their spanning-tree parent (relative pose kept).
  int propagated = 0;
  std::deque<std::shared_ptr<KeyFrame>> queue;
  for (const auto& kf : result.keyframes) {
    if (!kf->IsBad() && kf->parent() == nullptr) queue.push_back(kf);
  }
  if (queue.empty() && !result.keyframes.empty()) queue.push_back(result.keyframes.front());
  std::set<KeyFrameId> visited;
  while (!queue.empty()) {
    const std::shared_ptr<KeyFrame> kf = queue.front();
    queue.pop_front();
    if (!visited.insert(kf->id()).second) continue;
    const auto self = refined.find(kf->id());
    if (self == refined.end()) continue;
    const Rigid3d world_from_kf = kf->world_from_cam();
    for (const auto& child : kf->Children()) {
      if (child->IsBad()) continue;
      if (refined.find(child->id()) == refined.end()) {
        refined[child->id()] = child->cam_from_world() * world_from_kf * self->second;
        ++propagated;
      }
      queue.push_back(child);
    }
  }
  std::map<KeyFrameId, Rigid3d> before;
  for (const auto& kf : map->KeyFrames()) {
    const auto it = refined.find(kf->id());
    if (it == refined.end()) continue;
    before[kf->id()] = kf->cam_from_world();
    kf->SetPose(it->second);
  }
  // Points: refined values, or moved with their reference keyframe.
  std::set<MapPointId> solved;
  for (size_t k = 0; k < result.points.size(); ++k) {
    const std::shared_ptr<MapPoint>& p = result.points[k];
    if (p->IsBad()) continue;
    p->SetPosition(result.point_in_world[k]);
    solved.insert(p->id());
  }
  for (const auto& p : map->MapPoints()) {
    if (p->IsBad()) continue;
    if (solved.count(p->id()) == 0) {
      const std::shared_ptr<KeyFrame> ref = p->reference_keyframe();
      if (ref == nullptr) continue;
      const auto b = before.find(ref->id());
      if (b == before.end()) continue;
      p->SetPosition(ref->world_from_cam() * (b->second * p->position()));
    }
    p->UpdateNormalAndDepth();
  }
  map->InformBigChange();
  return propagated;
}

}  // namespace dfslam
