// Stereo / RGB-D map initialisation (ORB-SLAM2 StereoInitialization): the first frame with
// enough depth measurements becomes keyframe 0 at the identity pose, with a map point for every
// keypoint with depth.
//
// Stateless; the caller holds Map::update_mutex().
#ifndef DFSLAM_SRC_TRACKING_STEREO_INITIALIZER_H_
#define DFSLAM_SRC_TRACKING_STEREO_INITIALIZER_H_

#include <memory>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::tracking {

// Number of keypoints of `frame` with a depth measurement.
int CountDepthMeasurements(const Frame& frame);

// With more than `min_points` depth measurements: sets the frame's pose to the identity,
// computes its BoW, makes the keyframe (added to the map, and as the map's origin) and one point
// per measurement (observed by the keyframe, descriptor and normal computed, added to the map,
// set in the frame). Returns the keyframe, or null (map and frame unchanged) with too few.
std::shared_ptr<KeyFrame> InitializeFromDepth(int min_points, const Vocabulary& vocabulary,
                                              Map* map, Frame* frame);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_STEREO_INITIALIZER_H_
