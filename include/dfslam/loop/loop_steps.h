// The algorithms of loop closing (ORB-SLAM2 LoopClosing), as stateless steps over the map that
// tests call without threads; LoopCloser (loop_closing.h) is the thread shell around them.
//
//   1. DetectLoop: keyframe-database candidates scoring above the lowest BoW score among the
//      current keyframe's covisibles, kept when consistent over consecutive keyframes.
//   2. ComputeLoopSim3: BoW matches, Sim3 RANSAC, guided matching, Sim3 refinement, projection
//      of the loop neighbourhood's points; the first candidate passing every gate wins.
//   3. CorrectLoop: propagate the Sim3 to the current keyframe's neighbourhood and its points,
//      fuse the loop points, update the covisibility graph, optimise the essential graph, add the
//      loop edge. The caller stops local mapping around it.
//   4. RunGlobalBundleAdjustment / ApplyGlobalBundleAdjustment: a full BA on a snapshot of the
//      map (abortable, no map lock while solving), then the result written back with keyframes and
//      points created meanwhile moved along the spanning tree (local mapping stopped).
//
// Thread safety: the steps read keyframes and points through their locking accessors; CorrectLoop
// and ApplyGlobalBundleAdjustment make structural edits and take Map::update_mutex() for the
// pose / position changes: call them from the loop-closing thread with local mapping stopped.
#ifndef DFSLAM_LOOP_LOOP_STEPS_H_
#define DFSLAM_LOOP_LOOP_STEPS_H_

#include <atomic>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/loop/sim3_solver.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/match/searches.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/optim/pose_graph.h"
#include "dfslam/optim/sim3_optimization.h"
#include "dfslam/util/ids.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

struct LoopClosingOptions {
  SensorType sensor = SensorType::kMonocular;  // stereo / RGB-D fix the scale to 1
  SearchThresholds thresholds;                 // descriptor thresholds (Settings::Matcher())
  // Detection.
  int min_keyframes_between_loops = 10;  // skip keyframes with id < last loop id + this (also the
                                         // first ones of a map; ORB-SLAM2: 10)
  int consistency_threshold = 3;         // consecutive consistent keyframes (ORB-SLAM2: 3)
  // Sim3 estimation.
  double bow_ratio = 0.75;   // kf-kf SearchByBow ratio (ORB-SLAM2: 0.75)
  int min_bow_matches = 20;  // candidates with fewer BoW matches are dropped (ORB-SLAM2: 20)
  Sim3RansacOptions ransac;  // 0.99 / 20 inliers / 300 iterations / 9.21 sigma^2 (ORB-SLAM2)
  double sim3_search_radius = 7.5;  // SearchBySim3 window (ORB-SLAM2: 7.5)
  Sim3OptimizationOptions sim3_optimization;  // chi2 10 (fix_scale set from `sensor`)
  int min_sim3_inliers = 20;          // inliers after OptimizeSim3 (ORB-SLAM2: 20)
  double projection_radius = 10.0;    // projection of the loop neighbourhood (ORB-SLAM2: 10)
  int min_projection_matches = 40;    // total matches after it (ORB-SLAM2: 40)
  // Correction.
  double fuse_radius = 4.0;  // FuseBySim3 window (ORB-SLAM2: 4)
  int essential_graph_min_weight = kEssentialGraphMinCovisibility;  // covisibility edges (100)
  PoseGraphOptions pose_graph;  // 20 iterations (fix_scale set from `sensor`)
  // Global BA after the correction (ORB-SLAM2: always, 10 iterations, in its own thread).
  bool run_global_ba = true;
  int global_ba_iterations = 10;
  bool Check(std::string* why) const;

  bool FixScale() const { return sensor != SensorType::kMonocular; }
};

// ---- 1. Detection -----------------------------------------------------------------------------

// A group of keyframes (a candidate and its connected keyframes) and for how many consecutive
// queries it has been consistent.
struct ConsistentGroup {
  std::set<KeyFrameId> keyframes;
  int consistency = 0;
};

// What detection remembers between keyframes (owned by the loop closer).
struct LoopDetectionState {
  std::vector<ConsistentGroup> groups;  // consistent groups of the previous query
  KeyFrameId last_loop_keyframe = 0;    // current keyframe of the last closed loop
};

struct LoopDetectionResult {
  bool skipped = false;  // too close to the last loop (or too few keyframes): no query made
  double min_score = 0.0;  // lowest BoW score among the covisibles
  int num_candidates = 0;  // database candidates
  // Candidates consistent over consistency_threshold keyframes (the loop candidates).
  std::vector<std::shared_ptr<KeyFrame>> consistent;
};

// ORB-SLAM2 DetectLoop for `current` (its BoW computed, in `map` and `database`). Candidates newer
// than `current` (keyframes inserted meanwhile) are ignored. Updates *state->groups.
LoopDetectionResult DetectLoop(const std::shared_ptr<KeyFrame>& current, const Map& map,
                               const KeyFrameDatabase& database, const Vocabulary& vocabulary,
                               const LoopClosingOptions& options, LoopDetectionState* state);

// ---- 2. Sim3 ----------------------------------------------------------------------------------

struct LoopMatch {
  std::shared_ptr<KeyFrame> loop_keyframe;
  Sim3d current_from_loop;   // similarity camera(current) <- camera(loop keyframe)
  Sim3d current_from_world;  // the corrected pose of the current keyframe (loop's world)
  // One entry per current keypoint: the loop-side map point matched to it (null: none).
  std::vector<std::shared_ptr<MapPoint>> current_matches;
  // Map points of the loop keyframe and its covisibles (each once), for projection and fusion.
  std::vector<std::shared_ptr<MapPoint>> loop_map_points;
  int bow_matches = 0;
  int sim3_inliers = 0;         // after OptimizeSim3
  int projection_matches = 0;   // total matches after the projection search
};

struct LoopSim3Diagnostics {
  int candidates = 0;
  int with_enough_bow_matches = 0;
  int ransac_successes = 0;
  int refined = 0;  // passed OptimizeSim3
  int best_projection_matches = 0;
};

// ORB-SLAM2 ComputeSim3: tries the candidates in order. nullopt when none passes.
std::optional<LoopMatch> ComputeLoopSim3(const std::shared_ptr<KeyFrame>& current,
                                         const std::vector<std::shared_ptr<KeyFrame>>& candidates,
                                         const LoopClosingOptions& options,
                                         LoopSim3Diagnostics* diagnostics = nullptr);

// ---- 3. Correction ----------------------------------------------------------------------------

struct LoopCorrectionSummary {
  int corrected_keyframes = 0;  // the current keyframe's neighbourhood moved by the Sim3
  int corrected_points = 0;
  int fused_points = 0;         // current matches replaced or added + FuseBySim3 results
  int loop_connections = 0;     // new covisibility links across the loop
  PoseGraphResult pose_graph;
};

// ---- Map merging (multi-map store) ------------------------------------------------------------

// When the loop keyframe of a verified match belongs to another map of the multi-map store
// (Map::active_map_id), moves the current keyframe's whole map into the loop keyframe's map: the
// Sim3 world_loop_from_world_current = corrected^-1 * current pose (scale free for monocular,
// 1 otherwise) is applied to every keyframe pose (rescaled to an SE3) and point of the current
// map, and its keyframes take the loop keyframe's map id (Map::RelabelMap). The loop correction
// that follows (CorrectLoop) then finds the current keyframe already at its corrected pose, fuses
// the duplicated points, links the two maps in the covisibility and essential graphs and
// optimises the merged graph, as ORB-SLAM3 merges maps with its loop-closing machinery. Returns
// the number of keyframes moved (0: both in one map, nothing done). Local mapping must be
// stopped; takes Map::update_mutex().
int MergeMapOfLoop(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match, Map* map);

// ORB-SLAM2 CorrectLoop without the thread handshake: local mapping must be stopped.
LoopCorrectionSummary CorrectLoop(const std::shared_ptr<KeyFrame>& current, const LoopMatch& match,
                                  const LoopClosingOptions& options, Map* map);

// ---- 4. Global BA -----------------------------------------------------------------------------

// A solved snapshot: the keyframes and points that took part and their refined values.
struct GlobalBundleAdjustmentResult {
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  std::vector<Rigid3d> cam_from_world;  // refined, one per keyframe
  std::vector<std::shared_ptr<MapPoint>> points;
  std::vector<Eigen::Vector3d> point_in_world;  // refined, one per point
  BundleAdjustmentResult summary;
  bool aborted = false;
};

// Full BA over every non-bad keyframe and point of `map`; the map's origin keyframes (or the
// smallest id) are fixed. Reads the map without holding update_mutex while solving.
GlobalBundleAdjustmentResult RunGlobalBundleAdjustment(const Map& map,
                                                       const BundleAdjustmentOptions& options);

// Writes a result back under Map::update_mutex(): snapshot keyframes / points get their refined
// values; keyframes created meanwhile are moved with their spanning-tree parent, points created
// meanwhile with their reference keyframe. Local mapping must be stopped. Returns the number of
// keyframes moved along the spanning tree (not in the snapshot).
int ApplyGlobalBundleAdjustment(const GlobalBundleAdjustmentResult& result, Map* map);

}  // namespace dfslam

#endif  // DFSLAM_LOOP_LOOP_STEPS_H_
