// Relocalization of a frame against the whole map (ORB-SLAM2 Tracking::Relocalization), as a
// stateless function the tracker calls while it is lost (and, in localization-only mode, while it
// tracks mostly visual-odometry points):
//
//   1. the frame's BoW vector queries the keyframe database (DetectRelocalizationCandidates);
//   2. per candidate keyframe, in the database's order: BoW search keyframe -> frame (ratio
//      0.75, rotation check), at least min_bow_matches (15) matches;
//   3. EPnP inside RANSAC on those 2-D/3-D matches (own seeded loop around OpenCV's EPnP on
//      undistorted pixels and K; probability 0.99, at least max(10, 50% of the matches) inliers,
//      at most 300 iterations, inlier gate chi2 5.991 * sigma^2 of the keypoint's level), then
//      EPnP again on all inliers;
//   4. motion-only BA from that pose (OptimizePose), at least 10 inliers;
//   5. below 50 inliers: projection search of the candidate's other points and of its 10 best
//      covisibles' (covisible_keyframes; ORB-SLAM2: the candidate's only) (radius 10, distance
//      cap `loose`), BA; if then 30 < inliers < 50, a second search (radius 3, tighter cap), BA;
//   6. accepted with at least min_inliers (50) inliers; the first accepted candidate wins.
//
// Differences from ORB-SLAM2 (docs/tracking.md, "Relocalization"): candidates are tried one after
// the other, each with one full RANSAC run (ORB-SLAM2 interleaves 5 iterations per candidate and
// may try several hypotheses of one candidate); the RANSAC iteration count uses the 4-point
// minimal set (ORB-SLAM2 uses epsilon^3) and stops early once the best hypothesis' inlier ratio
// makes further samples unnecessary. The second search's distance cap sits between `strict` and
// `loose` (fine_distance_fraction; 0.28 gives ORB-SLAM2's 64 bits for ORB's 50 / 100).
//
// Thread safety: stateless. The caller (tracking thread) holds Map::update_mutex(); keyframes and
// points lock themselves; the database takes its own shared lock.
#ifndef DFSLAM_TRACKING_RELOCALIZATION_H_
#define DFSLAM_TRACKING_RELOCALIZATION_H_

#include <cstdint>
#include <memory>
#include <string>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/match/searches.h"
#include "dfslam/optim/pose_optimization.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

struct RelocalizationOptions {
  double bow_ratio = 0.75;        // ratio test of the BoW search (ORB-SLAM2: 0.75)
  bool check_orientation = true;  // rotation histogram in the BoW and projection searches
  int min_bow_matches = 15;       // candidates with fewer BoW matches are skipped (ORB-SLAM2: 15)
  double ransac_probability = 0.99;  // confidence of finding an all-inlier sample (0.99)
  int ransac_min_inliers = 10;       // RANSAC / refinement needs this many inliers (10)
  // ... and at least this share of the BoW matches (ORB-SLAM2 epsilon 0.5); also the inlier
  // ratio assumed for the iteration count.
  double ransac_min_inlier_ratio = 0.5;
  int ransac_max_iterations = 300;  // per candidate (ORB-SLAM2: 300)
  // Reprojection gate: squared pixel error below ransac_chi2 * sigma^2 of the keypoint's level
  // (ORB-SLAM2: 5.991).
  double ransac_chi2 = 5.991;
  int min_pose_inliers = 10;        // inliers needed after the first pose BA (ORB-SLAM2: 10)
  int min_inliers = 50;             // inliers needed to accept (ORB-SLAM2: 50)
  double search_radius = 10.0;      // first projection search window (ORB-SLAM2: 10)
  double fine_search_radius = 3.0;  // second projection search window (ORB-SLAM2: 3)
  // The second search runs when more than this many inliers (and fewer than min_inliers)
  // remain after the first (ORB-SLAM2: 30).
  int fine_search_min_inliers = 30;
  // Distance cap of the second search: strict + fraction * (loose - strict). 0.28 reproduces
  // ORB-SLAM2's 64 for ORB (50 / 100); TFeat 0.6 / 1.2 gives 0.768. The first search uses loose.
  double fine_distance_fraction = 0.28;
  // The projection searches of step 5 also use the points of the candidate's best covisible
  // keyframes of the same map, up to this many (0: the candidate's own points, as ORB-SLAM2).
  int covisible_keyframes = 10;
  uint64_t seed = 7;  // RANSAC samples come from Random(seed + frame index)
  bool Check(std::string* why) const;
};

struct RelocalizationResult {
  bool ok = false;
  int candidates = 0;                  // keyframes the database proposed
  int candidates_matched = 0;          // ... with enough BoW matches
  int candidates_ransac = 0;           // ... whose RANSAC found a pose
  int inliers = 0;                     // inliers of the accepted pose (0 on failure)
  std::shared_ptr<KeyFrame> keyframe;  // the candidate that relocalized the frame (null: none)
};

// Relocalizes `frame` (BoW computed on it if needed) against the keyframes of `map` indexed in
// `database`. On success the frame has the new cam_from_world and associations to the inlier map
// points only (no outlier flags set); on failure every association is cleared and the pose is
// unspecified. Deterministic for a given options.seed, frame index and map. only_map_id >= 0
// keeps only candidates of that map of the multi-map store (Map::active_map_id); -1: every map.
RelocalizationResult Relocalize(const RelocalizationOptions& options,
                                const SearchThresholds& thresholds,
                                const PoseOptimizationOptions& pose_options,
                                const Vocabulary& vocabulary, const KeyFrameDatabase& database,
                                const Map& map, Frame* frame, int only_map_id = -1);

}  // namespace dfslam

#endif  // DFSLAM_TRACKING_RELOCALIZATION_H_
