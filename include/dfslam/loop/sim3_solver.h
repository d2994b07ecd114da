// Closed-form similarity between two sets of 3-D points and its RANSAC wrapper (ORB-SLAM2
// Sim3Solver, used by loop closing to align the current keyframe with a loop candidate).
//
// AlignPoints solves min sum |p1 - (s R p2 + t)|^2 in closed form (Horn 1987 / Umeyama 1991:
// SVD of the cross-covariance of the centred sets, reflection-corrected; scale from the variances
// of the rotated sets, or held at 1 with fix_scale for stereo / RGB-D).
//
// EstimateSim3Ransac draws 3 correspondences per hypothesis (seeded), fits cam1_from_cam2 with
// AlignPoints, and counts as inliers the correspondences whose point 2 reprojects into image 1
// AND whose point 1 reprojects into image 2 within their chi-square gates (9.21 * sigma^2 of the
// keypoint's level, as ORB-SLAM2). The iteration count adapts to the best inlier ratio seen
// (probability `probability`), capped by max_iterations. The best hypothesis is refitted on all
// its inliers and the refit kept when it has at least as many inliers.
//
// Stateless; safe to call from any thread.
#ifndef DFSLAM_LOOP_SIM3_SOLVER_H_
#define DFSLAM_LOOP_SIM3_SOLVER_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"

namespace dfslam {

// Chi-square 99% quantile for 2 degrees of freedom (ORB-SLAM2 Sim3Solver: 9.210).
inline constexpr double kSim3Chi2 = 9.21;

// One matched map point pair (points in their own camera frames, undistorted pixels).
struct Sim3Correspondence {
  Eigen::Vector3d point1_in_cam1{0, 0, 0};
  Eigen::Vector3d point2_in_cam2{0, 0, 0};
  Eigen::Vector2d pixel1{0, 0};  // keypoint of point 1 in image 1
  Eigen::Vector2d pixel2{0, 0};  // keypoint of point 2 in image 2
  double sigma2_1 = 1.0;         // level sigma^2 of pixel1
  double sigma2_2 = 1.0;         // level sigma^2 of pixel2
};

struct Sim3RansacOptions {
  double probability = 0.99;  // success probability for the adaptive iteration count
  int min_inliers = 20;       // fewer inliers: failure (ORB-SLAM2 loop closing: 20)
  int max_iterations = 300;   // hypothesis cap (ORB-SLAM2: 300)
  double chi2 = kSim3Chi2;    // per-image gate on squared pixel error / sigma^2
  bool fix_scale = false;     // stereo / RGB-D: rigid transform (scale 1)
  uint64_t seed = 0;          // RANSAC sampling seed
  bool Check(std::string* why) const;
};

struct Sim3RansacResult {
  bool success = false;
  Sim3d cam1_from_cam2;       // valid when success
  std::vector<bool> inliers;  // one per correspondence (empty on failure)
  int num_inliers = 0;
  int num_iterations = 0;  // hypotheses drawn
};

// Closed-form cam1_from_cam2 from >= 3 pairs (p1 ~ s R p2 + t). nullopt when the points are
// degenerate (sizes differ, fewer than 3, or collinear / coincident).
std::optional<Sim3d> AlignPoints(const std::vector<Eigen::Vector3d>& points1,
                                 const std::vector<Eigen::Vector3d>& points2, bool fix_scale);

// Number of correspondences passing both reprojection gates under cam1_from_cam2; `inliers`
// (optional) receives the classification.
int CountSim3Inliers(const Camera& camera, const std::vector<Sim3Correspondence>& matches,
                     const Sim3d& cam1_from_cam2, double chi2, std::vector<bool>* inliers);

// RANSAC over `matches` (both keyframes are images of `camera`).
Sim3RansacResult EstimateSim3Ransac(const Camera& camera,
                                    const std::vector<Sim3Correspondence>& matches,
                                    const Sim3RansacOptions& options = {});

}  // namespace dfslam

#endif  // DFSLAM_LOOP_SIM3_SOLVER_H_
