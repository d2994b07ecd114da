// Motion-only bundle adjustment (ORB-SLAM2 "PoseOptimization"): refines one camera pose from
// 2-D/3-D correspondences with the points held fixed, and classifies outliers.
//
// Rounds: `num_rounds` solves of `iterations_per_round` LM iterations each, each starting from
// the previous round's pose. After every round every correspondence (including those excluded
// before, so they can come back) is classified by its UNROBUSTIFIED chi-square e^T Omega e
// against chi2_mono / chi2_stereo (a point at or behind the camera is an outlier too); outliers
// are left out of the next round. The Huber kernel (delta = sqrt(chi2)) is used in all rounds
// but the last. Stateless; safe to call from any thread.
#ifndef DFSLAM_OPTIM_POSE_OPTIMIZATION_H_
#define DFSLAM_OPTIM_POSE_OPTIMIZATION_H_

#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/optim/solver.h"
#include "dfslam/optim/types.h"

namespace dfslam {

struct PoseOptimizationOptions {
  int num_rounds = 4;                // optimise / classify rounds (ORB-SLAM2: 4)
  int iterations_per_round = 10;     // LM iterations per round (ORB-SLAM2: 10)
  double chi2_mono = kChi2Mono;      // outlier gate and Huber delta^2 for 2-D residuals
  double chi2_stereo = kChi2Stereo;  // outlier gate and Huber delta^2 for 3-D residuals
  bool robust_last_round = false;    // keep the Huber kernel in the last round (ORB-SLAM2: no)
  // Fewer correspondences than this: no optimisation, num_inliers 0, outliers all false
  // (ORB-SLAM2: 3).
  int min_correspondences = 3;
  // Stop the rounds early once fewer inliers than this remain (ORB-SLAM2 stops below 10 edges).
  int min_inliers_to_continue = 10;
  SolverOptions solver;  // tolerances and threads (the 6x6 system is always solved densely)

  bool Check(std::string* why) const;
};

struct PoseOptimizationResult {
  int num_inliers = 0;      // correspondences classified inlier after the last round
  int num_outliers = 0;     // ... and outlier
  int num_rounds = 0;       // rounds actually run
  int num_iterations = 0;   // LM iterations over all rounds
  double final_cost = 0.0;  // Ceres cost of the last round
  bool optimized = false;   // false when there were too few correspondences
};

// Refines *cam_from_world from `observations` (undistorted pixels of `camera`; stereo ones use
// camera.bf). level_sigma2[octave] is the keypoint variance per pyramid level. `outliers`
// (optional) is resized to observations.size() and receives the final classification.
PoseOptimizationResult OptimizePose(const Camera& camera, const std::vector<double>& level_sigma2,
                                    const std::vector<PoseObservation>& observations,
                                    Rigid3d* cam_from_world, std::vector<bool>* outliers,
                                    const PoseOptimizationOptions& options = {});

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_POSE_OPTIMIZATION_H_
