// Loop correction (ORB-SLAM2 LoopClosing::CorrectLoop, SearchAndFuse, Optimizer::
// OptimizeEssentialGraph): Sim3 propagation to the current neighbourhood, fusion of the loop's
// points, covisibility update and the essential-graph pose graph.
#include <algorithm>
#include <mutex>
#include <utility>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

using KeyFrameSim3 = std::map<KeyFrameId, Sim3d>;  // kf_from_world by keyframe id

struct Neighbourhood {
  std::vector<std::shared_ptr<KeyFrame>> keyframes;  // the current keyframe first
  std::set<KeyFrameId> ids;
  KeyFrameSim3 corrected;    // poses in the loop's world
  KeyFrameSim3 uncorrected;  // poses before the correction
  // Points moved with a neighbourhood keyframe: which one (ORB-SLAM2 mnCorrectedReference).
  std::map<MapPointId, KeyFrameId> point_reference;
};

Neighbourhood CollectNeighbourhood(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match) {
  Neighbourhood n;
  n.keyframes.push_back(current);
  for (const auto& kf : current->OrderedCovisibles()) {
    if (!kf->IsBad()) n.keyframes.push_back(kf);
  }
  const Rigid3d world_from_current = current->world_from_cam();
  for (const auto& kf : n.keyframes) {
    n.ids.insert(kf->id());
    n.uncorrected[kf->id()] = Sim3d(kf->cam_from_world());
    n.corrected[kf->id()] = kf == current ? match.current_from_world
                                          : Sim3d(kf->cam_from_world() * world_from_current) *
                                                match.current_from_world;
  }
  return n;
}

// Moves the neighbourhood's keyframes and their points to the loop's world. Caller holds
// update_mutex.
int PropagateSim3(Neighbourhood* n) {
  std::vector<std::shared_ptr<MapPoint>> moved;
  for (const auto& kf : n->keyframes) {
    const Sim3d& corrected = n->corrected.at(kf->id());
    const Sim3d world_from_corrected = corrected.Inverse();
    const Sim3d& uncorrected = n->uncorrected.at(kf->id());
    for (const std::shared_ptr<MapPoint>& p : kf->MapPoints()) {
      if (p->IsBad() || !n->point_reference.emplace(p->id(), kf->id()).second) continue;
      p->SetPosition(world_from_corrected * (uncorrected * p->position()));
      moved.push_back(p);
    }
    kf->SetPose(RigidFromSim3(corrected));
  }
  for (const auto& p : moved) p->UpdateNormalAndDepth();
  for (const auto& kf : n->keyframes) kf->UpdateConnections();
  return static_cast<int>(moved.size());
}

// The loop points matched to the current keyframe replace its own (or are added). Caller holds
// update_mutex.
int FuseCurrentMatches(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match, Map* map) {
  int fused = 0;
  for (int i = 0; i < static_cast<int>(match.current_matches.size()); ++i) {
    const std::shared_ptr<MapPoint>& loop_point = match.current_matches[i];
    if (loop_point == nullptr || loop_point->IsBad()) continue;
    const std::shared_ptr<MapPoint> existing = current->GetMapPoint(i);
    if (existing == loop_point) continue;
    if (existing != nullptr && !existing->IsBad()) {
      existing->Replace(loop_point);
      map->EraseMapPoint(existing->id());
    } else if (!loop_point->IsInKeyFrame(current->id())) {
      Associate(current, i, loop_point);
      loop_point->ComputeDistinctiveDescriptor();
    } else {
      continue;
    }
    ++fused;
  }
  return fused;
}

// ORB-SLAM2 SearchAndFuse: the loop points projected into every corrected neighbour.
int FuseLoopPoints(const Neighbourhood& n, const LoopMatch& match,
                   const LoopClosingOptions& options, Map* map) {
  FuseOptions fuse;
  fuse.radius = options.fuse_radius;
  int fused = 0;
  for (const auto& kf : n.keyframes) {
    std::vector<std::shared_ptr<MapPoint>> replace;
    fused += FuseBySim3(kf, n.corrected.at(kf->id()), match.loop_map_points, options.thresholds,
                        fuse, &replace);
    std::lock_guard<std::mutex> lock(map->update_mutex());
    for (size_t k = 0; k < replace.size(); ++k) {
      const std::shared_ptr<MapPoint>& old_point = replace[k];
      const std::shared_ptr<MapPoint>& loop_point = match.loop_map_points[k];
      if (old_point == nullptr || old_point->IsBad() || loop_point->IsBad()) continue;
      old_point->Replace(loop_point);
      map->EraseMapPoint(old_point->id());
    }
  }
  return fused;
}

// New links of each neighbour after fusion, excluding its old neighbours and the neighbourhood.
std::map<KeyFrameId, std::vector<std::shared_ptr<KeyFrame>>> LoopConnections(
    const Neighbourhood& n) {
  std::map<KeyFrameId, std::vector<std::shared_ptr<KeyFrame>>> connections;
  for (const auto& kf : n.keyframes) {
    const std::vector<KeyFrameId> previous = kf->OrderedCovisibleIds();
    kf->UpdateConnections();
    std::vector<std::shared_ptr<KeyFrame>>& links = connections[kf->id()];
    for (const auto& other : kf->ConnectedKeyFrames()) {
      if (n.ids.count(other->id()) > 0) continue;
      if (std::find(previous.begin(), previous.end(), other->id()) != previous.end()) continue;
      links.push_back(other);
    }
  }
  return connections;
}

// Essential graph over every keyframe, optimised, written back with the points.
PoseGraphResult OptimizeEssentialGraphOfMap(
    const std::shared_ptr<KeyFrame>& current, const LoopMatch& match, const Neighbourhood& n,
    const std::map<KeyFrameId, std::vector<std::shared_ptr<KeyFrame>>>& connections,
    const LoopClosingOptions& options, Map* map);

}  // namespace

LoopCorrectionSummary CorrectLoop(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match,
                                  const LoopClosingOptions& options, Map* map) {
  CHECK(current != nullptr && map != nullptr && match.loop_keyframe != nullptr);
  LoopCorrectionSummary summary;
  current->UpdateConnections();
  Neighbourhood n = CollectNeighbourhood(current, match);
  {
    std::lock_guard<std::mutex> lock(map->update_mutex());
    summary.corrected_points = PropagateSim3(&n);
    summary.fused_points = FuseCurrentMatches(current, match, map);
  }
  summary.corrected_keyframes = static_cast<int>(n.keyframes.size());
  summary.fused_points += FuseLoopPoints(n, match, options, map);
  const auto connections = LoopConnections(n);
  for (const auto& [id, links] : connections) {
    summary.loop_connections += static_cast<int>(links.size());
  }
  summary.pose_graph = OptimizeEssentialGraphOfMap(current, match, n, connections, options, map);
  match.loop_keyframe->AddLoopEdge(current);
  current->AddLoopEdge(match.loop_keyframe);
  map->InformBigChange();
  LOG(INFO) << "loop closed: keyframe " << current->id() << " <-> " << match.loop_keyframe->id()
            << " (" << summary.corrected_keyframes << " keyframes and "
            << summary.corrected_points << " points moved, " << summary.fused_points
            << " fused, " << summary.loop_connections << " loop links, "
            << summary.pose_graph.num_edges << " essential-graph edges)";
  return summary;
}

namespace {

struct EssentialGraph {
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  std::map<KeyFrameId, int> index;
  std::vector<Sim3d> initial;  // kf_from_world before the optimisation (corrected where known)
  std::vector<bool> fixed;
  std::vector<PoseGraphEdge> edges;
  std::set<std::pair<int, int>> inserted;
};

void AddEdge(EssentialGraph* g, int i, int j, const Sim3d& i_from_world, const Sim3d& j_from_world) {
  PoseGraphEdge edge;
  edge.i = i;
  edge.j = j;
  edge.j_from_i = j_from_world * i_from_world.Inverse();
  g->edges.push_back(edge);
  g->inserted.insert(std::minmax(i, j));
}

PoseGraphResult OptimizeEssentialGraphOfMap(
    const std::shared_ptr<KeyFrame>& current, const LoopMatch& match, const Neighbourhood& n,
    const std::map<KeyFrameId, std::vector<std::shared_ptr<KeyFrame>>>& connections,
    const LoopClosingOptions& options, Map* map) {
  EssentialGraph g;
  for (const auto& kf : map->KeyFrames()) {
    if (kf->IsBad()) continue;
    g.index[kf->id()] = static_cast<int>(g.keyframes.size());
    g.keyframes.push_back(kf);
    const auto it = n.corrected.find(kf->id());
    g.initial.push_back(it != n.corrected.end() ? it->second : Sim3d(kf->cam_from_world()));
    g.fixed.push_back(kf == match.loop_keyframe);
  }
  const int min_weight = options.essential_graph_min_weight;
  // Loop connections (measured with the corrected poses).
  for (const auto& [id, links] : connections) {
    const auto ii = g.index.find(id);
    if (ii == g.index.end()) continue;
    const std::shared_ptr<KeyFrame>& kf = g.keyframes[ii->second];
    for (const auto& other : links) {
      const auto jj = g.index.find(other->id());
      if (jj == g.index.end()) continue;
      const bool the_loop = kf == current && other == match.loop_keyframe;
      if (!the_loop && kf->Weight(other->id()) < min_weight) continue;
      AddEdge(&g, ii->second, jj->second, g.initial[ii->second], g.initial[jj->second]);
    }
  }
  // Spanning tree, old loop edges, strong covisibility: measured before the correction.
  auto measured = [&](int k) {
    const auto it = n.uncorrected.find(g.keyframes[k]->id());
    return it != n.uncorrected.end() ? it->second : g.initial[k];
  };
  for (int i = 0; i < static_cast<int>(g.keyframes.size()); ++i) {
    const std::shared_ptr<KeyFrame>& kf = g.keyframes[i];
    const std::shared_ptr<KeyFrame> parent = kf->parent();
    auto add = [&](const std::shared_ptr<KeyFrame>& other) {
      const auto jj = other != nullptr ? g.index.find(other->id()) : g.index.end();
      if (jj == g.index.end()) return;
      AddEdge(&g, i, jj->second, measured(i), measured(jj->second));
    };
    add(parent);
    std::set<KeyFrameId> loop_ids;
    for (const auto& loop : kf->LoopEdges()) {
      loop_ids.insert(loop->id());
      if (loop->id() < kf->id()) add(loop);
    }
    for (const auto& other : kf->CovisiblesByWeight(min_weight)) {
      if (other->IsBad() || other->id() >= kf->id() || other == parent ||
          kf->HasChild(other->id()) || loop_ids.count(other->id()) > 0) {
        continue;
      }
      const auto jj = g.index.find(other->id());
      if (jj == g.index.end() || g.inserted.count(std::minmax(i, jj->second)) > 0) continue;
      add(other);
    }
  }

  std::vector<Sim3d> optimized = g.initial;
  PoseGraphOptions pose_graph = options.pose_graph;
  pose_graph.fix_scale = options.FixScale();
  const PoseGraphResult result = OptimizeEssentialGraph(&optimized, g.fixed, g.edges, pose_graph);

  std::lock_guard<std::mutex> lock(map->update_mutex());
  for (size_t k = 0; k < g.keyframes.size(); ++k) {
    g.keyframes[k]->SetPose(RigidFromSim3(optimized[k]));
  }
  for (const auto& p : map->MapPoints()) {
    if (p->IsBad()) continue;
    KeyFrameId ref = kInvalidKeyFrameId;
    const auto it = n.point_reference.find(p->id());
    if (it != n.point_reference.end()) {
      ref = it->second;
    } else if (const std::shared_ptr<KeyFrame> r = p->reference_keyframe()) {
      ref = r->id();
    }
    const auto k = g.index.find(ref);
    if (k == g.index.end()) continue;
    p->SetPosition(CorrectPointBySim3(g.initial[k->second], optimized[k->second], p->position()));
    p->UpdateNormalAndDepth();
  }
  return result;
}

}  // namespace

}  // namespace dfslam
