// Mining re-observed keypoints from the views of one planar scene (view_synthesis.h or an
// HPatches sequence), and cutting their patches with the runtime detector and patch cutter.
//
// 1. Every view gets its own pyramid and the runtime FAST + quadtree detector (detector.h),
//    exactly as a SLAM frame would.
// 2. Each keypoint of the reference view (view 0) is mapped into view k by the known homography
//    and matched to the nearest keypoint DETECTED in view k that is
//      - within match_radius level pixels of the mapped point (match_radius * ScaleOfLevel(o)
//        level-0 pixels for a detected keypoint of octave o),
//      - at an octave within max_octave_difference of the predicted one (reference octave plus
//        log(local scale of the homography) / log(scale factor)),
//      - oriented within max_angle_difference_deg of the reference angle carried through the
//        homography's local rotation,
//      - with its whole (rotated) patch inside the region that the reference view shows.
//    Matches are one-to-one per view (the closest pair wins).
// 3. A reference keypoint observed in at least min_views views (itself included) is a point;
//    each observation's patch is cut from ITS view's pyramid with ITS detected position, angle
//    and octave (patch.h), which is how a SLAM system sees a re-observation.
#ifndef DFSLAM_TOOLS_MAKE_PATCHES_SCENE_PATCHES_H_
#define DFSLAM_TOOLS_MAKE_PATCHES_SCENE_PATCHES_H_

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/extractor.h"

namespace dfslam {

struct PatchMiningOptions {
  DetectorOptions detector;                // the runtime detector's settings
  double match_radius = 1.5;               // level pixels of the detected keypoint's octave
  int max_octave_difference = 1;           // |detected - predicted octave|, rounded
  double max_angle_difference_deg = 30.0;  // |detected - predicted orientation|
  int min_views = 2;                       // observations per point, reference included
  bool Check(std::string* why) const;
};

// One observation of a point: its view and the keypoint detected there.
struct Observation {
  int view = 0;
  cv::KeyPoint keypoint;
};

struct MinedPoint {
  std::vector<Observation> observations;  // view 0 first, then increasing view
  std::vector<uint8_t> patches;           // observations.size() * 1024, same order
};

struct SceneMiningStats {
  int reference_keypoints = 0;
  std::vector<int> matches_per_view;  // [0] = reference_keypoints
  int points = 0;
  int patches = 0;
};

// `images`: CV_8UC1 views; `view_from_ref[k]` maps reference pixels to view-k pixels
// ([0] = identity). Views may differ in size (HPatches). Deterministic.
std::vector<MinedPoint> MineScenePoints(const std::vector<cv::Mat>& images,
                                        const std::vector<cv::Matx33d>& view_from_ref,
                                        const PatchMiningOptions& options,
                                        SceneMiningStats* stats = nullptr);

}  // namespace dfslam

#endif  // DFSLAM_TOOLS_MAKE_PATCHES_SCENE_PATCHES_H_
