// What the live viewer and the offline report draw: a plain copy of a map (points, keyframes,
// covisibility and essential graph) plus a trajectory, taken once and then handed to another
// thread or written out (JSON for the web page, PLY for MeshLab / CloudCompare).
//
//   Scene scene = SceneFromMap(map, {});          // reads the map through its locked accessors
//   scene.trajectory = CameraCentres(trajectory);
//   std::string json = SceneToJson(scene);        // the page's DFSLAM scene object
//   WritePly("room.ply", scene);
//
// Thread safety: SceneFromMap may run in any thread while the SLAM threads change the map (every
// accessor it uses locks); the Scene it returns is owned by the caller.
#ifndef DFSLAM_VIEWER_SCENE_H_
#define DFSLAM_VIEWER_SCENE_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"
#include "dfslam/map/map.h"

namespace dfslam::viewer {

struct ScenePoint {
  Eigen::Vector3f position_in_world = Eigen::Vector3f::Zero();
  int observations = 0;  // keyframes that see it
  bool local = false;    // in the tracker's local map (Map::ReferenceMapPoints)
};

struct SceneKeyFrame {
  KeyFrameId id = kInvalidKeyFrameId;
  Rigid3d world_from_cam;
  // Pinhole intrinsics and image size, for the frustum.
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  int width = 0, height = 0;
};

// An edge between scene.keyframes[a] and scene.keyframes[b] (indices, a < b).
struct SceneEdge {
  int a = 0, b = 0;
  int weight = 0;  // shared points (0 for spanning-tree and loop edges without covisibility)
};

struct Scene {
  std::vector<ScenePoint> points;        // ordered by map point id
  std::vector<SceneKeyFrame> keyframes;  // ordered by keyframe id
  // Covisibility graph: every connection of weight >= SceneOptions::covisibility_min_weight.
  std::vector<SceneEdge> covisibility;
  // Essential graph (ORB-SLAM2): spanning tree + loop edges + connections of weight >=
  // SceneOptions::essential_min_weight.
  std::vector<SceneEdge> essential;
  std::vector<Eigen::Vector3d> trajectory;  // camera centres in the map's world, in time order
  // One ATE per trajectory pose (metres; -1 where no ground-truth pose matched), or empty when
  // there is no ground truth.
  std::vector<double> trajectory_error;
  // Ground-truth camera centres mapped into the map's world (empty without a ground truth).
  std::vector<Eigen::Vector3d> ground_truth;
  std::optional<Rigid3d> current_world_from_cam;  // live viewer: the current camera
};

struct SceneOptions {
  int covisibility_min_weight = 15;  // ORB-SLAM2's connection threshold
  int essential_min_weight = 100;    // ORB-SLAM2's essential-graph threshold
  bool Check(std::string* why) const;
};

// Copies the live (not bad) keyframes and points of `map`, and both graphs.
Scene SceneFromMap(const Map& map, const SceneOptions& options = {});

// Camera centres (world_from_cam translations) of a trajectory.
std::vector<Eigen::Vector3d> CameraCentres(const Trajectory& trajectory);

// The scene as one JSON object (schema in docs/viewer.md): flat number arrays, positions in
// metres with 4 decimals. Non-finite numbers are written as 0.
std::string SceneToJson(const Scene& scene);

// Colour of a map point in the PLY and the page: blue (2 observations) -> red (>= 10).
std::array<uint8_t, 3> PointColour(int observations);

// ASCII PLY with one vertex per map point (x y z red green blue, coloured by PointColour) and one
// per keyframe camera centre (white), and a comment line giving both counts. Throws FileError
// when the file cannot be written (atomically replaced).
void WritePly(const std::string& path, const Scene& scene);
std::string RenderPly(const Scene& scene);

}  // namespace dfslam::viewer

#endif  // DFSLAM_VIEWER_SCENE_H_
