// Keyframe insertion, recent point culling, neighbour fusion and keyframe culling (ORB-SLAM2
// LocalMapping::ProcessNewKeyFrame, MapPointCulling, SearchInNeighbors, KeyFrameCulling).
#include "dfslam/mapping/mapping_steps.h"

#include <algorithm>
#include <set>

#include "dfslam/match/searches.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

// Distinct non-null, non-bad points, in first-seen order.
std::vector<std::shared_ptr<MapPoint>> DistinctLivePoints(
    const std::vector<std::shared_ptr<MapPoint>>& points) {
  std::vector<std::shared_ptr<MapPoint>> out;
  std::set<MapPointId> seen;
  for (const auto& p : points) {
    if (p != nullptr && !p->IsBad() && seen.insert(p->id()).second) out.push_back(p);
  }
  return out;
}

}  // namespace

bool IsOriginKeyFrame(const KeyFrame& keyframe, const Map& map) {
  if (keyframe.id() == 0) return true;
  for (const auto& origin : map.KeyFrameOrigins()) {
    if (origin != nullptr && origin->id() == keyframe.id()) return true;
  }
  const std::vector<std::shared_ptr<KeyFrame>> keyframes = map.KeyFrames();  // ordered by id
  return !keyframes.empty() && keyframes.front()->id() == keyframe.id();
}

// ---- 1 ------------------------------------------------------------------------------------------

ProcessNewKeyFrameResult ProcessNewKeyFrame(const std::shared_ptr<KeyFrame>& keyframe,
                                            const Vocabulary* vocabulary, Map* map,
                                            RecentMapPoints* recent, bool clear_bad_links) {
  CHECK(keyframe != nullptr && map != nullptr);
  ProcessNewKeyFrameResult result;
  if (vocabulary != nullptr) keyframe->ComputeBow(*vocabulary);
  const std::vector<std::shared_ptr<MapPoint>> matches = keyframe->MapPointMatches();
  for (int i = 0; i < static_cast<int>(matches.size()); ++i) {
    const std::shared_ptr<MapPoint>& point = matches[i];
    if (point == nullptr) continue;
    if (point->IsBad()) {
      // Culled or fused since the tracker matched it: free the keypoint for triangulation.
      if (clear_bad_links) keyframe->EraseMapPointMatch(i);
      ++result.bad_points_dropped;
      continue;
    }
    if (!point->IsInKeyFrame(keyframe->id())) {
      point->AddObservation(keyframe, i);
      point->UpdateNormalAndDepth();
      point->ComputeDistinctiveDescriptor();
      ++result.observations_added;
    } else if (recent != nullptr) {
      // Only points the tracker created for this keyframe (stereo / RGB-D) observe it already.
      recent->push_back(point);
      ++result.recent_points_added;
    }
  }
  keyframe->UpdateConnections();
  map->AddKeyFrame(keyframe);
  return result;
}

// ---- 2 ------------------------------------------------------------------------------------------

int CullRecentMapPoints(const KeyFrame& current, const LocalMappingOptions& options, Map* map,
                        RecentMapPoints* recent) {
  CHECK(map != nullptr && recent != nullptr);
  const int max_observations = options.sensor == SensorType::kMonocular ? 2 : 3;
  int culled = 0;
  for (auto it = recent->begin(); it != recent->end();) {
    const std::shared_ptr<MapPoint>& point = *it;
    // Ids count keyframes; a point made by a later keyframe (not yet processed) is not judged.
    const double age =
        static_cast<double>(current.id()) - static_cast<double>(point->first_keyframe_id());
    bool cull = false;
    if (point->IsBad()) {
      it = recent->erase(it);
      continue;
    }
    // A point of another map (the multi-map store gave that map up) is no longer judged: the
    // keyframes of the active map cannot see it, which would cull it for not being found.
    const std::shared_ptr<KeyFrame> reference = point->reference_keyframe();
    if (reference != nullptr && reference->map_id() != current.map_id()) {
      it = recent->erase(it);
      continue;
    }
    if (point->FoundRatio() < options.recent_point_min_found_ratio) {
      cull = true;
    } else if (age >= 2.0 && point->NumObservations() <= max_observations) {
      cull = true;
    } else if (age >= 3.0) {
      it = recent->erase(it);  // survived: no longer recent
      continue;
    }
    if (cull) {
      point->SetBadFlag();
      map->EraseMapPoint(point->id());
      ++culled;
      it = recent->erase(it);
    } else {
      ++it;
    }
  }
  return culled;
}

// ---- 4 ------------------------------------------------------------------------------------------

int SearchInNeighbors(const std::shared_ptr<KeyFrame>& keyframe, const LocalMappingOptions& options,
                      Map* map) {
  CHECK(keyframe != nullptr && map != nullptr);
  const bool monocular = options.sensor == SensorType::kMonocular;
  const int num_neighbours = monocular ? options.fuse_neighbours_mono : options.fuse_neighbours;
  std::vector<std::shared_ptr<KeyFrame>> targets;
  std::set<KeyFrameId> taken{keyframe->id()};
  for (const auto& first : keyframe->BestCovisibles(num_neighbours)) {
    if (first->IsBad() || !taken.insert(first->id()).second) continue;
    targets.push_back(first);
  }
  const size_t num_first = targets.size();
  for (size_t t = 0; t < num_first; ++t) {
    for (const auto& second : targets[t]->BestCovisibles(options.fuse_second_neighbours)) {
      if (second->IsBad() || !taken.insert(second->id()).second) continue;
      targets.push_back(second);
    }
  }

  FuseOptions fuse;  // radius 3, as ORB-SLAM2's local mapping
  int fused = 0;
  // The keyframe's points into each target.
  const std::vector<std::shared_ptr<MapPoint>> own =
      DistinctLivePoints(keyframe->MapPointMatches());
  for (const auto& target : targets) fused += Fuse(target, own, options.thresholds, fuse, map);

  // The targets' points into the keyframe.
  std::vector<std::shared_ptr<MapPoint>> candidates;
  std::set<MapPointId> seen;
  for (const auto& target : targets) {
    for (const auto& p : target->MapPointMatches()) {
      if (p != nullptr && !p->IsBad() && seen.insert(p->id()).second) candidates.push_back(p);
    }
  }
  fused += Fuse(keyframe, candidates, options.thresholds, fuse, map);

  for (const auto& p : DistinctLivePoints(keyframe->MapPointMatches())) {
    p->ComputeDistinctiveDescriptor();
    p->UpdateNormalAndDepth();
  }
  keyframe->UpdateConnections();
  VLOG(2) << "keyframe " << keyframe->id() << ": fused " << fused << " with " << targets.size()
          << " neighbours";
  return fused;
}

// ---- 5b -----------------------------------------------------------------------------------------

bool IsRedundantKeyFrame(const KeyFrame& keyframe, const LocalMappingOptions& options) {
  const bool monocular = options.sensor == SensorType::kMonocular;
  const FrameFeatures& features = keyframe.features();
  const int min_observers = options.redundant_min_observers;
  const std::vector<std::shared_ptr<MapPoint>> matches = keyframe.MapPointMatches();
  int num_points = 0;
  int num_redundant = 0;
  for (int i = 0; i < static_cast<int>(matches.size()); ++i) {
    const std::shared_ptr<MapPoint>& point = matches[i];
    if (point == nullptr || point->IsBad()) continue;
    if (!monocular) {
      if (!features.HasDepth(i)) continue;
      if (options.close_point_depth > 0.0 && features.depth(i) > options.close_point_depth) {
        continue;
      }
    }
    ++num_points;
    if (point->NumObservations() <= min_observers) continue;
    const int level = features.undistorted(i).octave;
    int observers = 0;
    for (const Observation& obs : point->Observations()) {
      if (obs.keyframe->id() == keyframe.id()) continue;
      if (obs.keyframe->features().undistorted(obs.index).octave <= level + 1) {
        if (++observers >= min_observers) break;
      }
    }
    if (observers >= min_observers) ++num_redundant;
  }
  return num_points > 0 && num_redundant > options.redundant_keyframe_ratio * num_points;
}

int CullKeyFrames(const std::shared_ptr<KeyFrame>& keyframe, const LocalMappingOptions& options,
                  Map* map, KeyFrameDatabase* database) {
  CHECK(keyframe != nullptr && map != nullptr);
  int culled = 0;
  for (const auto& candidate : keyframe->OrderedCovisibles()) {
    if (candidate->id() == keyframe->id() || candidate->IsBad()) continue;
    if (IsOriginKeyFrame(*candidate, *map)) continue;
    if (!IsRedundantKeyFrame(*candidate, options)) continue;
    const std::vector<std::shared_ptr<MapPoint>> points =
        DistinctLivePoints(candidate->MapPointMatches());
    if (!candidate->SetBadFlag()) continue;  // protected (loop closing) or the tree root
    map->EraseKeyFrame(candidate->id());
    if (database != nullptr) database->Erase(candidate->id());
    for (const auto& p : points) {
      if (p->IsBad()) map->EraseMapPoint(p->id());
    }
    ++culled;
    VLOG(2) << "keyframe " << candidate->id() << " culled (redundant)";
  }
  return culled;
}

}  // namespace dfslam
