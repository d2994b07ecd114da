// Local-map tracking (ORB-SLAM2 TrackLocalMap with UpdateLocalKeyFrames, UpdateLocalPoints and
// SearchLocalPoints): the keyframes observing the frame's points and their neighbours, the points
// of those keyframes projected into the frame, a projection search, motion-only BA and the
// found / visible statistics.
//
// Stateless functions; the caller holds Map::update_mutex().
#ifndef DFSLAM_SRC_TRACKING_LOCAL_MAP_H_
#define DFSLAM_SRC_TRACKING_LOCAL_MAP_H_

#include <memory>
#include <vector>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map_point.h"
#include "dfslam/tracking/tracker.h"
#include "tracking/pose_adapter.h"

namespace dfslam::tracking {

struct LocalMap {
  // Keyframes observing the frame's points (ascending id), then for each of those, in that
  // order, the first not-yet-included of its `local_neighbours` best covisibles, its first
  // not-yet-included child and its parent, until `local_max_keyframes` are reached.
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  // The keyframe sharing the most points with the frame (ties: smaller id); null if none.
  std::shared_ptr<KeyFrame> reference;
  // Distinct non-bad points of `keyframes`, in keyframe order then keypoint order.
  std::vector<std::shared_ptr<MapPoint>> points;
};

// ORB-SLAM2 UpdateLocalKeyFrames + UpdateLocalPoints. Associations of `frame` to bad points are
// cleared on the way (as ORB-SLAM2). Points in `temporaries` (optional) are ignored: their
// observer is a scratch keyframe outside the map (ORB-SLAM2's temporary points have no
// observations at all).
LocalMap BuildLocalMap(const TrackingStepOptions& options, Frame* frame,
                       const TemporaryPoints* temporaries = nullptr);

// ORB-SLAM2 SearchLocalPoints: the frame's own points count as visible; the other local points
// (minus `skip`, the points discarded as outliers earlier in this frame) that project into the
// frustum (viewing cos >= local_viewing_cos) count as visible and are searched with the
// sensor's radius factor (or `radius_factor` when > 0: right after a relocalization). Returns the
// number of new matches.
int SearchLocalPoints(const TrackerOptions& options, const LocalMap& local_map,
                      const std::vector<std::shared_ptr<MapPoint>>& skip, Frame* frame,
                      double radius_factor = 0.0);

struct LocalMapResult {
  bool ok = false;
  int inliers = 0;      // mapped inliers after the pose BA (ORB-SLAM2 mnMatchesInliers)
  int new_matches = 0;  // matches added by the search
  LocalMap local_map;
};

// ORB-SLAM2 TrackLocalMap: BuildLocalMap, SearchLocalPoints, pose BA, IncreaseFound on the
// inliers; ok when inliers >= min_inliers. Outlier associations stay in the frame, flagged.
// `radius_factor` as for SearchLocalPoints.
LocalMapResult TrackLocalMap(const TrackerOptions& options, int min_inliers,
                             const std::vector<std::shared_ptr<MapPoint>>& skip,
                             const TemporaryPoints& temporaries, Frame* frame,
                             double radius_factor = 0.0);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_LOCAL_MAP_H_
