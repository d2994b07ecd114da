// Essential-graph optimisation (ORB-SLAM2 "OptimizeEssentialGraph", loop correction): a Sim3
// pose graph over keyframes. The caller builds the edges (spanning tree, covisibility with
// weight >= 100, loop edges; kEssentialGraphMinCovisibility) with the measured relative
// similarity j_from_i taken from the poses before correction (or, for edges touching the
// corrected loop neighbourhood, after), fixes the loop keyframe, and afterwards moves every map
// point with CorrectPointBySim3 using its reference keyframe's old and new pose.
//
// Vertices are Sim3 kf_from_world (scale fixed to 1 for stereo / RGB-D: fix_scale); each edge
// contributes the 7-D residual of Sim3EdgeError (dfslam/optim/residuals.h) times its weight, no
// robust kernel. Stateless; safe to call from any thread.
#ifndef DFSLAM_OPTIM_POSE_GRAPH_H_
#define DFSLAM_OPTIM_POSE_GRAPH_H_

#include <atomic>
#include <string>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/optim/solver.h"

namespace dfslam {

// ORB-SLAM2: covisibility edges of the essential graph need at least this many shared points.
inline constexpr int kEssentialGraphMinCovisibility = 100;

struct PoseGraphEdge {
  int i = -1;           // vertex index
  int j = -1;           // vertex index
  Sim3d j_from_i;       // measured similarity from keyframe i to keyframe j
  double weight = 1.0;  // multiplies the residual (sqrt of a scalar information)
};

struct PoseGraphOptions {
  int num_iterations = 20;  // LM iterations (ORB-SLAM2: 20)
  bool fix_scale = false;   // stereo / RGB-D: vertices are rigid (scale held at its value)
  const std::atomic<bool>* abort = nullptr;  // checked every iteration; not owned, may be null
  SolverOptions solver;  // kAuto: dense normal equations up to dense_max_poses, sparse beyond

  bool Check(std::string* why) const;
};

struct PoseGraphResult {
  SolveSummary summary;
  int num_free_vertices = 0;  // vertices optimised (in an edge and not fixed)
  int num_edges = 0;
};

// Refines the non-fixed entries of *kf_from_world; fixed.size() == kf_from_world->size().
// Fixed vertices and vertices in no edge are not written.
PoseGraphResult OptimizeEssentialGraph(std::vector<Sim3d>* kf_from_world,
                                       const std::vector<bool>& fixed,
                                       const std::vector<PoseGraphEdge>& edges,
                                       const PoseGraphOptions& options = {});

// A point moved rigidly with its reference keyframe: new_kf_from_world^-1 * old_kf_from_world *
// point_in_world (ORB-SLAM2's map-point correction after the essential graph).
Eigen::Vector3d CorrectPointBySim3(const Sim3d& old_kf_from_world, const Sim3d& new_kf_from_world,
                                   const Eigen::Vector3d& point_in_world);

// The rigid pose of a corrected Sim3 keyframe pose: rotation R, translation t / s (ORB-SLAM2).
Rigid3d RigidFromSim3(const Sim3d& kf_from_world);

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_POSE_GRAPH_H_
