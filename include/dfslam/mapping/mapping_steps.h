// The stateless steps of local mapping (ORB-SLAM2 LocalMapping), one function per step, so that
// tests and the deterministic mode call them directly without a thread. LocalMapper
// (local_mapping.h) runs them in order for each queued keyframe.
//
//   RecentMapPoints recent;
//   ProcessNewKeyFrame(keyframe, vocabulary, &map, &recent);
//   CullRecentMapPoints(*keyframe, options, &map, &recent);
//   CreateNewMapPoints(keyframe, options, &map, &recent);
//   SearchInNeighbors(keyframe, options, &map);
//   LocalBundleAdjustment(keyframe, options.local_ba, &map);
//   CullKeyFrames(keyframe, options, &map, database);
//
// Every step that makes a point or keyframe bad also removes it from the Map (Map::EraseMapPoint /
// EraseKeyFrame; the objects stay alive while others hold them). Iteration orders are fixed
// (covisibility order, then ids), so the same input gives the same map.
//
// Thread safety: the steps edit the map structure (observations, connections, bad flags) and must
// be called from the one thread that owns structural edits (local mapping, or the caller's thread
// in deterministic mode). LocalBundleAdjustment takes Map::update_mutex() while it writes back.
// The steps read keyframes and points only through their locking accessors, so the tracker may
// read the map concurrently.
#ifndef DFSLAM_MAPPING_MAPPING_STEPS_H_
#define DFSLAM_MAPPING_MAPPING_STEPS_H_

#include <Eigen/Core>
#include <functional>
#include <list>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

// Points created (or first associated) recently, checked by CullRecentMapPoints until they have
// survived three keyframes (ORB-SLAM2 mlpRecentAddedMapPoints). Oldest first.
using RecentMapPoints = std::list<std::shared_ptr<MapPoint>>;

// Returns true to abandon a step early (ORB-SLAM2 CheckNewKeyFrames: a new keyframe is waiting).
using InterruptCheck = std::function<bool()>;

// True for a keyframe that must stay where it is: a map origin (Map::KeyFrameOrigins), keyframe
// id 0, or the keyframe with the smallest id in the map (the first keyframe of the current map).
bool IsOriginKeyFrame(const KeyFrame& keyframe, const Map& map);

// ---- 1. ProcessNewKeyFrame --------------------------------------------------------------------

struct ProcessNewKeyFrameResult {
  int observations_added = 0;   // tracked points that got this keyframe as a new observer
  int recent_points_added = 0;  // points already observed here (made by the tracker) -> recent
  int bad_points_dropped = 0;   // associations to points that went bad meanwhile (cleared
                                // unless clear_bad_links is false)
};

// Computes the keyframe's BoW (if `vocabulary` is not null and it has none), adds this keyframe
// as an observer of every non-bad point the tracker associated with it (then refreshes the
// point's normal, depth range and descriptor) and clears associations to points that went bad
// since the tracker matched them (ORB-SLAM2 leaves them: clear_bad_links = false, and the
// keypoint stays blocked for triangulation); points that already list this keyframe as an
// observer were created by the tracker (stereo / RGB-D) and go to `recent`. Then
// UpdateConnections and Map::AddKeyFrame (a no-op if already added).
ProcessNewKeyFrameResult ProcessNewKeyFrame(const std::shared_ptr<KeyFrame>& keyframe,
                                            const Vocabulary* vocabulary, Map* map,
                                            RecentMapPoints* recent, bool clear_bad_links = true);

// ---- 2. CullRecentMapPoints -------------------------------------------------------------------

// For each recent point, with `current` the keyframe just inserted: drops it from the list if it
// is bad; culls it (SetBadFlag + Map::EraseMapPoint) if FoundRatio() <
// options.recent_point_min_found_ratio, or if current.id() - first_keyframe_id() >= 2 and
// NumObservations() <= 2 (monocular) / 3 (stereo, RGB-D); forgets it (keeps the point) once
// current.id() - first_keyframe_id() >= 3. Returns the number of points culled.
int CullRecentMapPoints(const KeyFrame& current, const LocalMappingOptions& options, Map* map,
                        RecentMapPoints* recent);

// ---- 3. CreateNewMapPoints --------------------------------------------------------------------

// Constants of the triangulation checks (ORB-SLAM2 CreateNewMapPoints).
struct TriangulationChecks {
  double max_cos_parallax = 0.9998;        // monocular pairs need cos(parallax) below this
  double chi2_mono = 5.991;                // reprojection gate (squared px / sigma^2), 2 dof
  double chi2_stereo = 7.8;                // ... with the right-image coordinate, 3 dof
  double scale_consistency = 1.5;          // ratioDist vs ratioOctave within this * scale_factor
  double min_baseline_depth_ratio = 0.01;  // monocular: baseline / median depth of the neighbour
};

// Triangulates keypoint index1 of keyframe1 with index2 of keyframe2 and applies the checks:
// parallax (rays, and the stereo parallax of keypoints with depth: when a stereo parallax is
// larger than the rays', that keyframe's depth unprojection is used instead of TriangulateDlt),
// positive depth in both, reprojection chi-square in both (stereo keypoints with 3 dof), scale
// consistency. Returns the world point or nullopt when a check fails.
std::optional<Eigen::Vector3d> TriangulateMatch(const KeyFrame& keyframe1, int index1,
                                                const KeyFrame& keyframe2, int index2,
                                                const TriangulationChecks& checks = {});

// Creates points from (index1, index2) matches of keyframe1 and keyframe2 that pass
// TriangulateMatch and whose keypoints are both still free: observations in both keyframes,
// ComputeDistinctiveDescriptor, UpdateNormalAndDepth, Map::AddMapPoint, appended to `recent`
// (may be null). keyframe1 is the point's reference. Returns the number created.
int CreateMapPointsFromMatches(const std::shared_ptr<KeyFrame>& keyframe1,
                               const std::shared_ptr<KeyFrame>& keyframe2,
                               const std::vector<std::pair<int, int>>& matches,
                               const TriangulationChecks& checks, Map* map,
                               RecentMapPoints* recent);

// For each of the keyframe's best covisibles (options.triangulation_neighbours[_mono]): skips
// neighbours too close (stereo: baseline below the neighbour's stereo baseline; monocular:
// baseline / neighbour median depth < 0.01), matches free keypoints by SearchForTriangulation
// with FundamentalFromPoses and creates points with CreateMapPointsFromMatches. Needs the
// keyframe's BoW (ProcessNewKeyFrame computes it); neighbours without BoW are skipped. `interrupt`
// (may be empty) is asked before every neighbour but the first; true stops the step. Returns the
// number of points created.
int CreateNewMapPoints(const std::shared_ptr<KeyFrame>& keyframe,
                       const LocalMappingOptions& options, Map* map, RecentMapPoints* recent,
                       const InterruptCheck& interrupt = {},
                       const TriangulationChecks& checks = {});

// ---- 4. SearchInNeighbors ---------------------------------------------------------------------

// Target keyframes: the best covisibles (options.fuse_neighbours[_mono]) and, of each, its
// options.fuse_second_neighbours best covisibles (non-bad, not the keyframe, each once). Fuses the
// keyframe's points into every target, then every target's points into the keyframe (Fuse,
// radius 3), refreshes the descriptor, normal and depth of the keyframe's points and calls
// UpdateConnections. Returns the number of fused or added observations reported by Fuse.
int SearchInNeighbors(const std::shared_ptr<KeyFrame>& keyframe, const LocalMappingOptions& options,
                      Map* map);

// ---- 5a. LocalBundleAdjustment ----------------------------------------------------------------

// The keyframes and points of one local BA, in the order they enter the problem.
struct LocalBundleAdjustmentWindow {
  // The keyframe and its non-bad covisibility edges (OrderedCovisibles), keyframe first.
  std::vector<std::shared_ptr<KeyFrame>> local_keyframes;
  // Other non-bad observers of the local points, ordered by id; held fixed.
  std::vector<std::shared_ptr<KeyFrame>> fixed_keyframes;
  // Distinct non-bad points of the local keyframes, ordered by id.
  std::vector<std::shared_ptr<MapPoint>> points;
  // One per local keyframe: true for an origin keyframe (IsOriginKeyFrame), held fixed.
  std::vector<bool> local_fixed;
  // Local keyframes that are optimised (local minus origin keyframes).
  int num_free_keyframes = 0;
};

LocalBundleAdjustmentWindow CollectLocalBundleAdjustmentWindow(
    const std::shared_ptr<KeyFrame>& keyframe, const Map& map);

struct LocalBundleAdjustmentSummary {
  bool ran = false;               // false: skipped (no free keyframe, no points, or aborted early)
  int local_keyframes = 0;        // local window size (free and origin)
  int fixed_keyframes = 0;        // fixed observers
  int points = 0;                 // points in the problem
  int observations = 0;           // reprojection residuals
  int observations_erased = 0;    // outlier observations erased after the solve
  int points_erased = 0;          // points that became bad (too few observations) and left the map
  BundleAdjustmentResult result;  // what BundleAdjust reported (when ran)
};

// ORB-SLAM2 Optimizer::LocalBundleAdjustment: collects the window, skips when it has no free
// keyframe (or no point), adapts it to plain data (undistorted keypoints, right x of keypoints with
// depth, octaves; the keyframe's camera and pyramid) and runs BundleAdjust with `options`
// (ORB-SLAM2: LocalBundleAdjustmentOptions(); options.abort stops it). Then, holding
// Map::update_mutex(): erases the observations classified as outliers (both sides; points left
// bad are removed from the map), writes the free poses and the points back and refreshes the
// points' normals and depth ranges. Origin keyframes and fixed observers are never written.
LocalBundleAdjustmentSummary LocalBundleAdjustment(const std::shared_ptr<KeyFrame>& keyframe,
                                                   const BundleAdjustmentOptions& options,
                                                   Map* map);

// ---- 5b. CullKeyFrames ------------------------------------------------------------------------

// ORB-SLAM2 KeyFrameCulling's test: of the keyframe's non-bad points (stereo / RGB-D: only
// keypoints with depth, below options.close_point_depth when that is > 0), more than
// options.redundant_keyframe_ratio are seen by at least options.redundant_min_observers other
// keyframes at a level <= this keypoint's level + 1 (only points with more than that many
// observations are counted as candidates, as ORB-SLAM2).
bool IsRedundantKeyFrame(const KeyFrame& keyframe, const LocalMappingOptions& options);

// Culls the keyframe's redundant covisibles (never an origin keyframe, never `keyframe` itself):
// SetBadFlag, Map::EraseKeyFrame, KeyFrameDatabase::Erase (if `database` is not null); points left
// bad by the culling are removed from the map. Returns the number of keyframes culled.
int CullKeyFrames(const std::shared_ptr<KeyFrame>& keyframe, const LocalMappingOptions& options,
                  Map* map, KeyFrameDatabase* database);

}  // namespace dfslam

#endif  // DFSLAM_MAPPING_MAPPING_STEPS_H_
