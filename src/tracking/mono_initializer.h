// Monocular map initialisation (ORB-SLAM2 MonocularInitialization + CreateInitialMapMonocular):
// a reference frame, initialisation matches against each later frame, two-view reconstruction
// (dfslam/geometry/two_view.h), a two-view BA with the first pose fixed, and the scale set so
// that the median scene depth of the first keyframe is 1.
//
// The state between frames (reference frame, last match positions) is a plain struct the Tracker
// owns; the functions are stateless. Nothing reaches the map until every check has passed, so a
// rejected attempt leaves the map (and its id counters) untouched. The caller holds
// Map::update_mutex().
#ifndef DFSLAM_SRC_TRACKING_MONO_INITIALIZER_H_
#define DFSLAM_SRC_TRACKING_MONO_INITIALIZER_H_

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/two_view.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::tracking {

struct MonoInitializerState {
  std::optional<Frame> reference;                 // the first frame of the pair
  std::vector<Eigen::Vector2d> previous_matched;  // last position of each reference keypoint
  std::vector<int> matches;                       // reference keypoint -> current keypoint / -1
  // Successful two-view reconstructions against `reference` on consecutive frames so far, and
  // the unit translation of the last one (TrackerOptions::mono_init_confirmations).
  int consecutive_reconstructions = 0;
  Eigen::Vector3d last_translation = Eigen::Vector3d::Zero();
  void Clear();
};

enum class MonoInitStatus {
  kReferenceSet,  // the frame became the reference frame
  kNoReference,   // too few keypoints for a reference frame
  kRestart,       // too few keypoints or matches: the reference is dropped
  kNotYet,        // reconstruction failed (e.g. too little parallax): keep the reference
  kRejected,      // reconstructed, but the refined map is unusable: the reference is dropped
  kInitialized,   // two keyframes and their points are in the map
};
const char* MonoInitStatusName(MonoInitStatus status);

// The refined two-view geometry, in the reference camera's frame, scaled to median depth 1.
struct TwoViewMap {
  Rigid3d cam2_from_cam1;
  std::vector<std::pair<int, int>> pairs;  // (reference keypoint, current keypoint) per point
  std::vector<Eigen::Vector3d> points;     // one per pair
};

struct MonoInitResult {
  MonoInitStatus status = MonoInitStatus::kNoReference;
  std::string detail;  // why it stopped (logs, tests)
  int num_matches = 0;
  int num_points = 0;
  std::shared_ptr<KeyFrame> initial;  // kInitialized: the reference frame's keyframe (origin)
  std::shared_ptr<KeyFrame> current;  // ... and the current frame's
};

// Two-view BA (options.init_ba, first pose fixed) over the triangulated matches of `two_view`,
// drops points with an outlier observation, checks the median depth and that at least
// options.min_mono_init_points remain, and scales to median depth 1. nullopt (with *why) if not.
std::optional<TwoViewMap> RefineTwoView(const TrackerOptions& options, const Frame& reference,
                                        const Frame& current,
                                        const std::vector<std::pair<int, int>>& pairs,
                                        const TwoViewResult& two_view, std::string* why);

// Puts a refined two-view map into `map`: both keyframes (BoW computed, connections updated,
// the first one as origin) and the points; sets the poses and the current frame's associations.
MonoInitResult CreateInitialMap(const Vocabulary& vocabulary, const TwoViewMap& two_view_map,
                                Frame reference, Map* map, Frame* current);

// One frame of monocular initialisation.
MonoInitResult StepMonocularInitialization(const TrackerOptions& options,
                                           const Vocabulary& vocabulary,
                                           MonoInitializerState* state, Map* map, Frame* current);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_MONO_INITIALIZER_H_
