// Sim3 refinement between two keyframes (ORB-SLAM2 "OptimizeSim3", loop closing): the
// similarity cam1_from_cam2 that aligns the map points matched between keyframe 1 and 2.
//
// Each match contributes two monocular reprojection residuals with the points held fixed:
// point 2 (in camera 2) mapped by cam1_from_cam2 into image 1 against keypoint 1, and point 1
// (in camera 1) mapped by the inverse into image 2 against keypoint 2, each weighted by its
// level's 1 / sigma^2 and robustified by Huber with delta = sqrt(chi2_threshold). After the
// first pass, matches whose either chi-square exceeds chi2_threshold are dropped; if fewer than
// min_inliers remain the call fails (the similarity is left unchanged); otherwise a second pass
// runs (longer if outliers were found) and the final inliers are counted. The scale is fixed to
// 1 for stereo / RGB-D (fix_scale). Stateless; safe to call from any thread.
#ifndef DFSLAM_OPTIM_SIM3_OPTIMIZATION_H_
#define DFSLAM_OPTIM_SIM3_OPTIMIZATION_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/optim/solver.h"

namespace dfslam {

// A map point of keyframe 1 matched to a map point of keyframe 2.
struct Sim3Match {
  Eigen::Vector3d point1_in_cam1{0, 0, 0};  // keyframe 1's map point in camera 1
  Eigen::Vector2d pixel1{0, 0};             // its undistorted keypoint in keyframe 1
  int octave1 = 0;                          // pyramid level of pixel1
  Eigen::Vector3d point2_in_cam2{0, 0, 0};  // keyframe 2's matched map point in camera 2
  Eigen::Vector2d pixel2{0, 0};             // its undistorted keypoint in keyframe 2
  int octave2 = 0;                          // pyramid level of pixel2
};

struct Sim3OptimizationOptions {
  double chi2_threshold = 10.0;  // per-direction gate and Huber delta^2 (ORB-SLAM2 passes 10)
  bool fix_scale = false;        // true for stereo / RGB-D: optimise a rigid transform only
  int first_iterations = 5;      // LM iterations of the first pass
  int second_iterations_with_outliers = 10;    // second pass when the first found outliers
  int second_iterations_without_outliers = 5;  // second pass otherwise
  int min_inliers = 10;                        // fewer inliers after the first pass: failure
  SolverOptions solver;  // tolerances and threads (the 7x7 system is always dense)

  bool Check(std::string* why) const;
};

struct Sim3OptimizationResult {
  int num_inliers = 0;     // final inlier matches (0 on failure)
  bool success = false;    // false: too few inliers, *cam1_from_cam2 unchanged
  int num_iterations = 0;  // LM iterations of both passes
};

// Refines *cam1_from_cam2 (x1 = s R x2 + t). `outliers` (optional) is resized to matches.size()
// and receives the final classification. Both keyframes are images of `camera`.
Sim3OptimizationResult OptimizeSim3(const Camera& camera, const std::vector<double>& level_sigma2,
                                    const std::vector<Sim3Match>& matches, Sim3d* cam1_from_cam2,
                                    std::vector<bool>* outliers,
                                    const Sim3OptimizationOptions& options = {});

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_SIM3_OPTIMIZATION_H_
