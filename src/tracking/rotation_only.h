// Rotation-only tracking for a monocular tracker that lost the map (docs/tracking.md,
// "Rotation-only frames"). A hand-held camera that turns in place into a part of the scene the map
// has no points of loses track: the local mapper cannot triangulate what it sees (too little
// parallax), so the tracked points run out within a few frames. Such a motion is close to a pure
// rotation, and a pure rotation is measurable without any map point: keypoints of the last frame
// with a pose, moved by the rotation (the infinite homography K R K^-1), land on their matches in
// the current frame. This step matches the two frames around the predicted positions and fits a
// rotation to the matched bearings by RANSAC (two-point Kabsch samples, the refit on all
// inliers). The caller holds the camera centre fixed.
//
// Stateless apart from the caller's Random; any thread.
#ifndef DFSLAM_SRC_TRACKING_ROTATION_ONLY_H_
#define DFSLAM_SRC_TRACKING_ROTATION_ONLY_H_

#include <Eigen/Geometry>
#include <vector>

#include "dfslam/map/frame_features.h"
#include "dfslam/match/searches.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/util/random.h"

namespace dfslam::tracking {

struct RotationOnlyResult {
  bool ok = false;
  Eigen::Quaterniond cam2_from_cam1 = Eigen::Quaterniond::Identity();
  int matches = 0;  // keypoint matches between the two frames
  int inliers = 0;  // matches the rotation reprojects within the chi-square gate
  double rms_px = 0.0;  // RMS reprojection error of the inliers (pixels)
};

// Matches `frame1`'s keypoints into `frame2` around the positions that `predicted` (cam2 from
// cam1) gives them, fits a rotation and accepts it when it has at least options.min_inliers
// inliers and options.min_inlier_ratio of the matches. Both frames must share the camera.
RotationOnlyResult EstimateRotationOnly(const FrameFeatures& frame1, const FrameFeatures& frame2,
                                        const Eigen::Quaterniond& predicted,
                                        const SearchThresholds& thresholds,
                                        const RotationOnlyOptions& options, Random* random);

// Fits cam2_from_cam1 to unit bearing pairs (bearing2 ~ R bearing1) in the least-squares sense
// (Kabsch). At least two pairs that are not parallel.
Eigen::Quaterniond FitRotation(const std::vector<Eigen::Vector3d>& bearings1,
                               const std::vector<Eigen::Vector3d>& bearings2);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_ROTATION_ONLY_H_
