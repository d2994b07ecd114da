// Descriptor searches of the SLAM pipeline (ORB-SLAM2's ORBmatcher), written once for both
// descriptor types: each function dispatches on the descriptor type once per call into a template
// over OrbDistance / TFeatDistance (dfslam/feature/distance.h).
//
//   SearchThresholds th = {DescriptorType::kOrb, 50, 100};   // from Settings::Matcher()
//   int n = SearchLocalMapByProjection(candidates, th, {}, &frame);
//
// Thresholds: every search accepts a best distance below `strict` (ORB-SLAM2 TH_LOW) or `loose`
// (TH_HIGH) as that search does in ORB-SLAM2, and a ratio test best < ratio * second best
// (ORB-SLAM2's per-call mfNNratio; the defaults of each options struct are ORB-SLAM2's values and
// apply to both descriptors unchanged). The rotation-consistency histogram (30 bins of the keypoint
// angle difference, keep the three most populated bins, drop bins below 10% of the best, as
// ORB-SLAM2's ComputeThreeMaxima) is applied where ORB-SLAM2 applies it.
//
// All functions are stateless and thread-compatible: they read frames, keyframes and map points
// through their own (locking) accessors and write only the output arguments documented per
// function. Fuse writes map associations and must be called from the thread that owns
// structural map edits (local mapping or loop closing).
#ifndef DFSLAM_MATCH_SEARCHES_H_
#define DFSLAM_MATCH_SEARCHES_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/ids.h"
#include "dfslam/util/types.h"

namespace dfslam {

// Descriptor distance thresholds of the configured descriptor (Settings::Matcher()).
struct SearchThresholds {
  DescriptorType type = DescriptorType::kOrb;
  double strict = 50.0;  // ORB-SLAM2 TH_LOW (Hamming bits for ORB, L2 for TFeat)
  double loose = 100.0;  // ORB-SLAM2 TH_HIGH (>= strict)
  bool Check(std::string* why) const;
};

// Rotation-consistency histogram (ORB-SLAM2 HISTO_LENGTH = 30, ComputeThreeMaxima).
constexpr int kRotationHistogramBins = 30;

// ---------------------------------------------------------------------------------------------
// Tracking

// A local map point predicted visible in the current frame (Frame::ProjectInFrustum).
struct ProjectedMapPoint {
  std::shared_ptr<MapPoint> point;
  FrustumProjection projection;
};

struct LocalMapSearchOptions {
  double ratio = 0.8;          // ratio test (ORB-SLAM2 Tracking::SearchLocalPoints: 0.8)
  double radius_factor = 1.0;  // window multiplier: 1, 3 for RGB-D, 5 just after relocalization
  // Window radius before radius_factor and the level scale: this when viewing_cos > 0.998, else
  // wide_radius (ORB-SLAM2 RadiusByViewingCos: 2.5 / 4.0).
  double narrow_radius = 2.5;
  double wide_radius = 4.0;
  bool Check(std::string* why) const;
};

// Matches each candidate to the frame keypoint with the least distance (below `loose`) among the
// keypoints in its window (levels predicted_level-1 .. predicted_level), skipping keypoints that
// already have a map point with observations; stereo keypoints must also agree in right x within
// the same radius. Ratio test only when best and second best are on the same level (ORB-SLAM2).
// Sets frame->SetMapPoint for the matches; returns their number. No rotation check.
int SearchLocalMapByProjection(const std::vector<ProjectedMapPoint>& candidates,
                               const SearchThresholds& thresholds,
                               const LocalMapSearchOptions& options, Frame* frame);

struct FrameToFrameSearchOptions {
  // Window (level-0 pixels, times the last keypoint's level scale); ORB-SLAM2: 15 monocular,
  // 7 stereo / RGB-D.
  double radius = 15.0;
  bool check_orientation = true;  // rotation histogram (ORB-SLAM2: true)
  bool Check(std::string* why) const;
};

// Motion-model search (ORB-SLAM2 SearchByProjection(Frame&, const Frame&, th, mono)): projects
// the last frame's non-outlier map points with `current`'s (predicted) pose and matches them in a
// window (below `loose`). For stereo / RGB-D, a camera moving clearly forward (backward) searches
// only levels >= (<=) the last keypoint's level, as ORB-SLAM2. Sets current->SetMapPoint; returns
// the number of matches.
int SearchByProjection(const Frame& last, const SearchThresholds& thresholds,
                       const FrameToFrameSearchOptions& options, Frame* current);

struct KeyFrameProjectionSearchOptions {
  double radius = 10.0;         // window (times the level scale); ORB-SLAM2 relocalization: 10 / 3
  double max_distance = 100.0;  // descriptor distance cap (ORB-SLAM2 passes ORBdist 100 / 64)
  bool check_orientation = true;
  bool Check(std::string* why) const;
};

// Relocalization search (ORB-SLAM2 SearchByProjection(Frame&, KeyFrame*, set, th, ORBdist)):
// projects the keyframe's map points not in `already_found` with current's pose, inside the
// point's scale-invariance range. Sets current->SetMapPoint; returns the number of matches.
int SearchByProjection(const KeyFrame& keyframe,
                       const std::unordered_set<MapPointId>& already_found,
                       const SearchThresholds& thresholds,
                       const KeyFrameProjectionSearchOptions& options, Frame* current);

struct BowSearchOptions {
  double ratio = 0.7;  // ORB-SLAM2: 0.7 reference-keyframe tracking, 0.75 relocalization / loop
  bool check_orientation = true;
  bool Check(std::string* why) const;
};

// BoW-guided search (ORB-SLAM2 SearchByBoW(KeyFrame*, Frame&, vector<MapPoint*>&)): for features
// under the same vocabulary node (feature vectors; both must have BoW), the keyframe's non-bad map
// points are matched to frame keypoints below `strict` with the ratio test. Returns one entry per
// frame keypoint (null: no match) in *matches and the number of matches. Does not modify `frame`.
int SearchByBow(const KeyFrame& keyframe, const Frame& frame, const SearchThresholds& thresholds,
                const BowSearchOptions& options, std::vector<std::shared_ptr<MapPoint>>* matches);

// Keyframe-to-keyframe BoW search (loop closing: ORB-SLAM2 SearchByBoW(KeyFrame*, KeyFrame*,
// vector<MapPoint*>&)): matches map points of keyframe1 to map points of keyframe2.
// (*matches)[i1] is keyframe2's point matched to keyframe1's keypoint i1 (null: none).
int SearchByBow(const KeyFrame& keyframe1, const KeyFrame& keyframe2,
                const SearchThresholds& thresholds, const BowSearchOptions& options,
                std::vector<std::shared_ptr<MapPoint>>* matches);

// ---------------------------------------------------------------------------------------------
// Initialisation and stereo

struct InitializationSearchOptions {
  double ratio = 0.9;     // ORB-SLAM2 monocular initialisation: 0.9
  double window = 100.0;  // search radius around the previous match position (pixels)
  bool check_orientation = true;
  // Keypoints of octave <= max_level take part, each matched to keypoints of its own octave
  // (ORB-SLAM2: 0, level-0 keypoints only; the window is not scaled).
  int max_level = 0;
  bool Check(std::string* why) const;
};

// Monocular initialisation search (ORB-SLAM2 SearchForInitialization): level-0 keypoints of `f1`
// (octave 0 only) matched to keypoints of `f2` (octave 0) within `window` of
// (*previous_matched)[i1] (the last position where i1 was found; initially f1's own keypoints),
// best below `strict`, ratio test, mutual uniqueness (the better of two claims wins), rotation
// check. (*matches12)[i1] = index in f2 or -1; *previous_matched is updated with the new positions
// (an empty *previous_matched is first filled with f1's undistorted keypoints; otherwise it must
// have one entry per f1 keypoint). Returns the number of matches.
int SearchForInitialization(const FrameFeatures& f1, const FrameFeatures& f2,
                            const SearchThresholds& thresholds,
                            const InitializationSearchOptions& options,
                            std::vector<Eigen::Vector2d>* previous_matched,
                            std::vector<int>* matches12);

struct StereoMatchOptions {
  // Right keypoints must lie within this many pixels (times the level scale) of the left row
  // (ORB-SLAM2: 2).
  double row_tolerance = 2.0;
  // Sub-pixel refinement: SAD over an 11x11 window (half width 5) along +-5 pixels at the
  // keypoint's level, then a parabola through the best three costs (ORB-SLAM2
  // ComputeStereoMatches).
  int sad_half_window = 5;
  int sad_search_half_range = 5;
  // Matches whose SAD is above median * outlier_factor (ORB-SLAM2: 1.5 * 1.4) are rejected.
  double outlier_factor = 2.1;
  double min_depth_baselines = 1.0;  // disparity <= bf / (this * baseline): minZ = baseline
  bool Check(std::string* why) const;
};

// Stereo correspondences of a rectified pair (ORB-SLAM2 Frame::ComputeStereoMatches): for each left
// keypoint, the right keypoint on the same rows (within the level's tolerance), on the same or an
// adjacent level, with disparity in [0, bf / min_depth], with the least descriptor distance below
// the midpoint (strict + loose) / 2; refined to sub-pixel by SAD on the pyramid level images.
// Outputs one right x (undistorted = rectified pixels) and depth per left keypoint, -1 where none;
// these feed Frame::Stereo. `left_pyramid` / `right_pyramid` are the pyramids the keypoints were
// detected on (rebuild with ImagePyramid if needed).
struct StereoMatches {
  std::vector<double> right_x;
  std::vector<double> depth;
  int num_matches = 0;
};
StereoMatches ComputeStereoMatches(const Features& left, const ImagePyramid& left_pyramid,
                                   const Features& right, const ImagePyramid& right_pyramid,
                                   const Camera& camera, const SearchThresholds& thresholds,
                                   const StereoMatchOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Local mapping

struct TriangulationSearchOptions {
  // Ratio test (ours: ORB-SLAM2 LocalMapping::CreateNewMapPoints builds its matcher with 0.6
  // but SearchForTriangulation never applies it); 1 switches it off.
  double ratio = 0.6;
  // Rotation histogram; ORB-SLAM2 CreateNewMapPoints builds this matcher with checkOri = false.
  bool check_orientation = false;
  // Keypoints of keyframe2 (when neither keypoint has depth) whose squared distance to the
  // epipole is below this times their level's scale factor are skipped (ORB-SLAM2: 100 *
  // mvScaleFactors[octave]).
  double epipole_min_distance2 = 100.0;
  bool only_stereo = false;  // match only keypoints with depth in both (ORB-SLAM2 bOnlyStereo)
  bool Check(std::string* why) const;
};

// Epipolar-constrained BoW search for new points (ORB-SLAM2 SearchForTriangulation): keypoints
// of keyframe1 and keyframe2 that have no map point yet, under the same vocabulary node, below
// `strict`, whose keypoint in keyframe2 lies within the chi-square 95% (3.84 * sigma^2) band of
// the epipolar line of fundamental2_from_1 (x2^T F x1 = 0, undistorted pixels); the ratio test
// (best < ratio * second best among the epipolar-consistent candidates of the node) is ours:
// ORB-SLAM2 has none here, ratio = 1 switches it off. Both keyframes must have BoW.
// Returns (index1, index2) pairs ordered by index1.
std::vector<std::pair<int, int>> SearchForTriangulation(
    const KeyFrame& keyframe1, const KeyFrame& keyframe2,
    const Eigen::Matrix3d& fundamental2_from_1, const SearchThresholds& thresholds,
    const TriangulationSearchOptions& options = {});

// The fundamental matrix mapping points of keyframe1 to epipolar lines in keyframe2 (undistorted
// pixels; both keyframes share `camera`).
Eigen::Matrix3d FundamentalFromPoses(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                     const Camera& camera);

struct FuseOptions {
  double radius = 3.0;  // window (times the level scale); ORB-SLAM2 local mapping: 3, loop: 4
  bool Check(std::string* why) const;
};

// Fuse (ORB-SLAM2 Fuse(KeyFrame*, vector<MapPoint*>, th)): projects each non-bad point not yet
// seen by `keyframe` into it (positive depth, inside the image, inside the scale-invariance range,
// viewing angle < 60 degrees), looks in the window at the predicted level for the keypoint with
// the least distance below `strict` whose reprojection error passes chi-square (5.99 mono, 7.8
// stereo), and then either replaces (the point with more observations survives: MapPoint::Replace)
// or adds the observation (Associate). Returns the number of points fused or added. Writes map
// associations: call only from the thread that owns structural edits. `map` receives
// EraseMapPoint for replaced points.
int Fuse(const std::shared_ptr<KeyFrame>& keyframe,
         const std::vector<std::shared_ptr<MapPoint>>& points, const SearchThresholds& thresholds,
         const FuseOptions& options, Map* map);

// ---------------------------------------------------------------------------------------------
// Loop closing (issue 7; src/match/sim3_search.cc). A similarity cam_from_world (Sim3d) projects
// a world point as its rigid part would (R, t / s): projections are scale-invariant, distances
// are measured from the camera centre -R^T t / s, as ORB-SLAM2.

struct Sim3SearchOptions {
  double radius = 7.5;  // window (times the level scale); ORB-SLAM2 SearchBySim3: 7.5
  bool Check(std::string* why) const;
};

// Guided matching with a similarity (ORB-SLAM2 SearchBySim3): keyframe1's map points not yet in
// *matches are projected into keyframe2 with cam1_from_cam2^-1, keyframe2's points not yet matched
// into keyframe1 with cam1_from_cam2 (positive depth, inside the image, inside the point's
// scale-invariance range measured in the target camera; window at the predicted level and the
// one below; best below `loose`); a pair is added where both directions chose each other.
// *matches has keyframe1.size() entries ((*matches)[i1] = keyframe2's point, as the keyframe-
// keyframe SearchByBow) and is extended in place; returns the number of pairs added.
int SearchBySim3(const KeyFrame& keyframe1, const KeyFrame& keyframe2, const Sim3d& cam1_from_cam2,
                 const SearchThresholds& thresholds, const Sim3SearchOptions& options,
                 std::vector<std::shared_ptr<MapPoint>>* matches);

struct Sim3ProjectionSearchOptions {
  double radius = 10.0;  // window (times the level scale); ORB-SLAM2 loop closing: 10
  bool Check(std::string* why) const;
};

// Projection search with a similarity pose (ORB-SLAM2 SearchByProjection(KeyFrame*, Scw,
// vpPoints, vpMatched, th)): each non-bad point of `points` not already in *matches is projected
// into `keyframe` with cam_from_world (scale-invariance range, viewing angle < 60 degrees) and
// matched to the keypoint with the least distance below `strict` at the predicted level or the
// one below whose entry in *matches is still empty. *matches has keyframe.size() entries; returns
// the number of matches added.
int SearchByProjection(const KeyFrame& keyframe, const Sim3d& cam_from_world,
                       const std::vector<std::shared_ptr<MapPoint>>& points,
                       const SearchThresholds& thresholds,
                       const Sim3ProjectionSearchOptions& options,
                       std::vector<std::shared_ptr<MapPoint>>* matches);

// Loop fusion (ORB-SLAM2 Fuse(KeyFrame*, Scw, vpPoints, th, vpReplacePoint)): projects `points`
// into `keyframe` with the (corrected) similarity cam_from_world, tests as Fuse above (without the
// reprojection gate, as ORB-SLAM2 here), and for the best keypoint below `strict` either records
// the keyframe's live point there in (*replace)[k] (k: index into `points`; the caller then
// replaces it by points[k] under Map::update_mutex()) or associates points[k] with the keypoint.
// *replace is resized to points.size(). Returns the number of points fused or added. Writes map
// associations: call only from the thread that owns structural edits (loop closing).
int FuseBySim3(const std::shared_ptr<KeyFrame>& keyframe, const Sim3d& cam_from_world,
               const std::vector<std::shared_ptr<MapPoint>>& points,
               const SearchThresholds& thresholds, const FuseOptions& options,
               std::vector<std::shared_ptr<MapPoint>>* replace);

}  // namespace dfslam

#endif  // DFSLAM_MATCH_SEARCHES_H_
