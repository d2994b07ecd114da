#include "tracking/local_map.h"

#include <map>
#include <unordered_set>
#include <utility>

#include "dfslam/match/searches.h"
#include "dfslam/util/logging.h"

namespace dfslam::tracking {

namespace {

// Adds `keyframe` to the local keyframes unless it is null, bad or already there.
bool AddKeyFrame(const std::shared_ptr<KeyFrame>& keyframe,
                 std::unordered_set<KeyFrameId>* included, LocalMap* local_map) {
  if (keyframe == nullptr || keyframe->IsBad()) return false;
  if (!included->insert(keyframe->id()).second) return false;
  local_map->keyframes.push_back(keyframe);
  return true;
}

// The first keyframe of `candidates` that AddKeyFrame accepts (ORB-SLAM2 adds one per list).
void AddFirstNew(const std::vector<std::shared_ptr<KeyFrame>>& candidates,
                 std::unordered_set<KeyFrameId>* included, LocalMap* local_map) {
  for (const auto& candidate : candidates) {
    if (AddKeyFrame(candidate, included, local_map)) return;
  }
}

}  // namespace

LocalMap BuildLocalMap(const TrackingStepOptions& options, Frame* frame,
                       const TemporaryPoints* temporaries) {
  CHECK(frame != nullptr);
  // Keyframes observing the frame's points, with the number of points each shares.
  std::map<KeyFrameId, std::pair<std::shared_ptr<KeyFrame>, int>> counter;
  for (int i = 0; i < frame->size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame->map_point(i);
    if (point == nullptr) continue;
    if (point->IsBad()) {
      frame->ClearMapPoint(i);
      continue;
    }
    if (temporaries != nullptr && temporaries->count(point.get()) > 0) continue;
    for (const Observation& observation : point->Observations()) {
      auto& entry = counter[observation.keyframe->id()];
      entry.first = observation.keyframe;
      ++entry.second;
    }
  }
  LocalMap local_map;
  std::unordered_set<KeyFrameId> included;
  int best = 0;
  for (const auto& [id, entry] : counter) {
    if (entry.first->IsBad()) continue;
    if (entry.second > best) {
      best = entry.second;
      local_map.reference = entry.first;
    }
    AddKeyFrame(entry.first, &included, &local_map);
  }
  // Neighbours of the first-level keyframes. ORB-SLAM2's `break` after adding a parent leaves
  // its loop over the keyframes altogether (an accident); here every first-level keyframe gets
  // its chance until the limit.
  const size_t first_level = local_map.keyframes.size();
  for (size_t k = 0; k < first_level; ++k) {
    if (static_cast<int>(local_map.keyframes.size()) >= options.local_max_keyframes) break;
    const std::shared_ptr<KeyFrame> keyframe = local_map.keyframes[k];
    AddFirstNew(keyframe->BestCovisibles(options.local_neighbours), &included, &local_map);
    AddFirstNew(keyframe->Children(), &included, &local_map);
    AddKeyFrame(keyframe->parent(), &included, &local_map);
  }
  std::unordered_set<const MapPoint*> seen;
  for (const auto& keyframe : local_map.keyframes) {
    for (const auto& point : keyframe->MapPointMatches()) {
      if (point == nullptr || point->IsBad()) continue;
      if (!seen.insert(point.get()).second) continue;
      local_map.points.push_back(point);
    }
  }
  return local_map;
}

int SearchLocalPoints(const TrackerOptions& options, const LocalMap& local_map,
                      const std::vector<std::shared_ptr<MapPoint>>& skip, Frame* frame,
                      double radius_factor) {
  CHECK(frame != nullptr);
  std::unordered_set<const MapPoint*> seen;
  for (const auto& point : skip) seen.insert(point.get());
  for (int i = 0; i < frame->size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame->map_point(i);
    if (point == nullptr) continue;
    if (point->IsBad()) {
      frame->ClearMapPoint(i);
      continue;
    }
    point->IncreaseVisible();
    seen.insert(point.get());
  }
  std::vector<ProjectedMapPoint> candidates;
  for (const auto& point : local_map.points) {
    if (seen.count(point.get()) > 0 || point->IsBad()) continue;
    const std::optional<FrustumProjection> projection =
        frame->ProjectInFrustum(*point, options.steps.local_viewing_cos);
    if (!projection) continue;
    point->IncreaseVisible();
    candidates.push_back({point, *projection});
  }
  if (candidates.empty()) return 0;
  LocalMapSearchOptions search = options.steps.local_search;
  if (options.sensor == SensorType::kRgbd)
    search.radius_factor = options.steps.local_radius_factor_rgbd;
  if (radius_factor > 0.0) search.radius_factor = radius_factor;
  return SearchLocalMapByProjection(candidates, options.thresholds, search, frame);
}

LocalMapResult TrackLocalMap(const TrackerOptions& options, int min_inliers,
                             const std::vector<std::shared_ptr<MapPoint>>& skip,
                             const TemporaryPoints& temporaries, Frame* frame,
                             double radius_factor) {
  CHECK(frame != nullptr);
  LocalMapResult result;
  result.local_map = BuildLocalMap(options.steps, frame, &temporaries);
  result.new_matches = SearchLocalPoints(options, result.local_map, skip, frame, radius_factor);
  OptimizeFramePose(options.pose, frame);
  for (int i = 0; i < frame->size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame->map_point(i);
    if (point == nullptr || frame->IsOutlier(i)) continue;
    point->IncreaseFound();
    if (IsMapped(*point, temporaries)) ++result.inliers;
  }
  result.ok = result.inliers >= min_inliers;
  VLOG(1) << "frame " << frame->index() << ": local map " << result.local_map.keyframes.size()
          << " keyframes, " << result.local_map.points.size() << " points, " << result.new_matches
          << " new matches, " << result.inliers << " inliers";
  return result;
}

}  // namespace dfslam::tracking
