// Scene snapshots of a map, their JSON form for the web pages and the PLY export.
#include "dfslam/viewer/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "dfslam/map/keyframe.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/file.h"

namespace dfslam::viewer {
namespace {

SceneKeyFrame CopyKeyFrame(const KeyFrame& keyframe) {
  SceneKeyFrame k;
  k.id = keyframe.id();
  k.world_from_cam = keyframe.world_from_cam();
  const Camera& camera = keyframe.camera();
  k.fx = camera.fx;
  k.fy = camera.fy;
  k.cx = camera.cx;
  k.cy = camera.cy;
  k.width = camera.width > 0 ? camera.width : static_cast<int>(std::lround(2.0 * camera.cx));
  k.height = camera.height > 0 ? camera.height : static_cast<int>(std::lround(2.0 * camera.cy));
  return k;
}

// Both graphs over the keyframes in `index` (keyframe id -> scene index).
void CopyGraphs(const std::vector<std::shared_ptr<KeyFrame>>& keyframes,
                const std::unordered_map<KeyFrameId, int>& index, const SceneOptions& options,
                Scene* scene) {
  std::set<std::pair<int, int>> essential;
  auto add_essential = [&](int a, int b, int weight) {
    if (a == b) return;
    if (a > b) std::swap(a, b);
    if (essential.insert({a, b}).second) scene->essential.push_back({a, b, weight});
  };
  for (const auto& kf : keyframes) {
    const int a = index.at(kf->id());
    for (const auto& other : kf->ConnectedKeyFrames()) {
      const auto it = index.find(other->id());
      if (it == index.end() || it->second <= a) continue;  // each edge once, from its lower end
      const int weight = kf->Weight(other->id());
      if (weight >= options.covisibility_min_weight)
        scene->covisibility.push_back({a, it->second, weight});
      if (weight >= options.essential_min_weight) add_essential(a, it->second, weight);
    }
    const std::shared_ptr<KeyFrame> parent = kf->parent();
    if (parent != nullptr && index.count(parent->id()) > 0) {
      add_essential(a, index.at(parent->id()), kf->Weight(parent->id()));
    }
    for (const auto& loop : kf->LoopEdges()) {
      if (index.count(loop->id()) > 0) add_essential(a, index.at(loop->id()), 0);
    }
  }
}

void AppendNumber(double value, int decimals, std::string* out) {
  char buffer[48];
  // + 0.0 turns -0 into 0.
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, std::isfinite(value) ? value + 0.0 : 0.0);
  out->append(buffer);
}

// "name":[v0,v1,...] from `count` items, each giving `per_item` numbers through `get`.
template <typename Get>
void AppendArray(const char* name, size_t count, int per_item, int decimals, Get get,
                 std::string* out) {
  out->append("\"").append(name).append("\":[");
  for (size_t i = 0; i < count; ++i) {
    for (int j = 0; j < per_item; ++j) {
      if (i > 0 || j > 0) out->push_back(',');
      AppendNumber(get(i, j), decimals, out);
    }
  }
  out->append("]");
}

void AppendEdges(const char* name, const std::vector<SceneEdge>& edges, std::string* out) {
  AppendArray(
      name, edges.size(), 3, 0,
      [&edges](size_t i, int j) {
        return static_cast<double>(j == 0 ? edges[i].a : j == 1 ? edges[i].b : edges[i].weight);
      },
      out);
}

// world_from_cam as 7 numbers: tx ty tz qx qy qz qw.
double PoseNumber(const Rigid3d& pose, int j) {
  if (j < 3) return pose.translation[j];
  const Eigen::Quaterniond& q = pose.rotation;
  return j == 3 ? q.x() : j == 4 ? q.y() : j == 5 ? q.z() : q.w();
}

}  // namespace

bool SceneOptions::Check(std::string* why) const {
  if (covisibility_min_weight < 1 || essential_min_weight < 1) {
    if (why != nullptr) *why = "SceneOptions: graph weights must be >= 1";
    return false;
  }
  return true;
}

Scene SceneFromMap(const Map& map, const SceneOptions& options) {
  Scene scene;
  std::vector<std::shared_ptr<KeyFrame>> keyframes = map.KeyFrames();
  keyframes.erase(std::remove_if(keyframes.begin(), keyframes.end(),
                                 [](const auto& kf) { return kf == nullptr || kf->IsBad(); }),
                  keyframes.end());
  std::unordered_map<KeyFrameId, int> index;
  for (const auto& kf : keyframes) {
    index[kf->id()] = static_cast<int>(scene.keyframes.size());
    scene.keyframes.push_back(CopyKeyFrame(*kf));
  }
  CopyGraphs(keyframes, index, options, &scene);

  std::unordered_set<const MapPoint*> local;
  for (const auto& p : map.ReferenceMapPoints()) local.insert(p.get());
  for (const auto& p : map.MapPoints()) {
    if (p == nullptr || p->IsBad()) continue;
    ScenePoint point;
    point.position_in_world = p->position().cast<float>();
    point.observations = p->NumObservations();
    point.local = local.count(p.get()) > 0;
    scene.points.push_back(point);
  }
  return scene;
}

std::vector<Eigen::Vector3d> CameraCentres(const Trajectory& trajectory) {
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(trajectory.size());
  for (const TimedPose& pose : trajectory) centres.push_back(pose.world_from_cam.translation);
  return centres;
}

std::string SceneToJson(const Scene& scene) {
  const auto& points = scene.points;
  const auto& keyframes = scene.keyframes;
  std::string out = "{";
  AppendArray(
      "points", points.size(), 3, 4,
      [&points](size_t i, int j) { return static_cast<double>(points[i].position_in_world[j]); },
      &out);
  out.append(",");
  AppendArray(
      "point_observations", points.size(), 1, 0,
      [&points](size_t i, int) { return static_cast<double>(points[i].observations); }, &out);
  out.append(",");
  AppendArray(
      "point_local", points.size(), 1, 0,
      [&points](size_t i, int) { return points[i].local ? 1.0 : 0.0; }, &out);
  out.append(",");
  AppendArray(
      "keyframe_poses", keyframes.size(), 7, 5,
      [&keyframes](size_t i, int j) { return PoseNumber(keyframes[i].world_from_cam, j); }, &out);
  out.append(",");
  AppendArray(
      "keyframe_intrinsics", keyframes.size(), 6, 2,
      [&keyframes](size_t i, int j) {
        const SceneKeyFrame& k = keyframes[i];
        const double values[6] = {
            k.fx, k.fy, k.cx, k.cy, static_cast<double>(k.width), static_cast<double>(k.height)};
        return values[j];
      },
      &out);
  out.append(",");
  AppendEdges("covisibility", scene.covisibility, &out);
  out.append(",");
  AppendEdges("essential", scene.essential, &out);
  out.append(",");
  AppendArray(
      "trajectory", scene.trajectory.size(), 3, 4,
      [&scene](size_t i, int j) { return scene.trajectory[i][j]; }, &out);
  out.append(",");
  AppendArray(
      "trajectory_error", scene.trajectory_error.size(), 1, 5,
      [&scene](size_t i, int) { return scene.trajectory_error[i]; }, &out);
  out.append(",");
  AppendArray(
      "ground_truth", scene.ground_truth.size(), 3, 4,
      [&scene](size_t i, int j) { return scene.ground_truth[i][j]; }, &out);
  out.append(",\"current_pose\":");
  if (scene.current_world_from_cam) {
    out.append("[");
    for (int j = 0; j < 7; ++j) {
      if (j > 0) out.push_back(',');
      AppendNumber(PoseNumber(*scene.current_world_from_cam, j), 5, &out);
    }
    out.append("]");
  } else {
    out.append("null");
  }
  out.append("}");
  return out;
}

std::array<uint8_t, 3> PointColour(int observations) {
  const double t = std::clamp((observations - 2) / 8.0, 0.0, 1.0);
  return {static_cast<uint8_t>(std::lround(40 + 215 * t)), static_cast<uint8_t>(std::lround(90)),
          static_cast<uint8_t>(std::lround(255 - 215 * t))};
}

std::string RenderPly(const Scene& scene) {
  const size_t vertices = scene.points.size() + scene.keyframes.size();
  std::string out = "ply\nformat ascii 1.0\n";
  out += "comment dfslam map: " + std::to_string(scene.points.size()) + " map points, then " +
         std::to_string(scene.keyframes.size()) + " keyframe camera centres (white)\n";
  out += "element vertex " + std::to_string(vertices) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  auto vertex = [&out](const Eigen::Vector3d& p, const std::array<uint8_t, 3>& c) {
    char line[128];
    std::snprintf(line, sizeof(line), "%.6f %.6f %.6f %d %d %d\n", p.x() + 0.0, p.y() + 0.0,
                  p.z() + 0.0, c[0], c[1], c[2]);  // + 0.0: no "-0.000000"

    out += line;
  };
  for (const ScenePoint& p : scene.points) {
    vertex(p.position_in_world.cast<double>(), PointColour(p.observations));
  }
  for (const SceneKeyFrame& k : scene.keyframes)
    vertex(k.world_from_cam.translation, {255, 255, 255});
  return out;
}

void WritePly(const std::string& path, const Scene& scene) {
  WriteFileAtomically(path, RenderPly(scene));
}

}  // namespace dfslam::viewer
