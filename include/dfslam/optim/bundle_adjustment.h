// Full bundle adjustment over plain data: camera poses (cam_from_world) and points
// (point_in_world) jointly refined from keypoint observations. One function serves ORB-SLAM2's
// local BA, global BA and the two-view BA of monocular initialisation; the presets below give
// their settings.
//
// Pass 1: `num_iterations` LM iterations, Huber kernel if `robust`. If `second_pass_iterations`
// > 0 (local BA) and the abort flag is not set, observations with chi-square above the gate or
// with the point not in front of the camera are dropped and a second pass of that many
// iterations runs WITHOUT the kernel. Finally every observation is classified (chi-square and
// positive depth) into `observation_outlier`; the caller erases those observations.
//
// Problem set-up: reprojection residuals with analytic (or autodiff) Jacobians, a 7-D pose block
// per camera on the quaternion x R^3 manifold, points in Schur elimination group 0 and poses in
// group 1, DENSE_SCHUR for few free poses and SPARSE_SCHUR (SuiteSparse) beyond (SolverOptions).
// Poses flagged fixed are constant blocks and are never written (bit-identical afterwards). Poses
// and points without any observation are left untouched. Stateless; safe to call from any thread.
#ifndef DFSLAM_OPTIM_BUNDLE_ADJUSTMENT_H_
#define DFSLAM_OPTIM_BUNDLE_ADJUSTMENT_H_

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/optim/solver.h"
#include "dfslam/optim/types.h"

namespace dfslam {

struct BundleAdjustmentOptions {
  int num_iterations = 10;  // LM iterations of the first pass
  bool robust = true;       // Huber kernel (delta = sqrt(chi2 gate)) in the first pass
  // > 0: drop outliers after the first pass and run this many iterations without the kernel.
  int second_pass_iterations = 0;
  double chi2_mono = kChi2Mono;      // outlier gate / Huber delta^2 of 2-D residuals
  double chi2_stereo = kChi2Stereo;  // outlier gate / Huber delta^2 of 3-D residuals
  // Checked at every iteration (and between passes): when it becomes true the solve stops,
  // keeping the best estimate so far, and the second pass is skipped. Not owned; may be null.
  const std::atomic<bool>* abort = nullptr;
  // Called after every LM iteration with the running iteration count (progress, tests).
  std::function<void(int iteration)> on_iteration;
  // Hand-written Jacobians for the reprojection residuals (AnalyticReprojectionError); false:
  // autodiff (ReprojectionError). Same results to rounding; see docs/optimisation.md for speed.
  bool analytic_jacobians = true;
  SolverOptions solver;  // linear solver choice, threads, tolerances

  bool Check(std::string* why) const;
};

// ORB-SLAM2 local BA: 5 robust iterations, outlier removal, 10 more without the kernel.
BundleAdjustmentOptions LocalBundleAdjustmentOptions();
// ORB-SLAM2 global BA (loop closing: 10 iterations; after map merging or init: 20), robust.
BundleAdjustmentOptions GlobalBundleAdjustmentOptions(int num_iterations = 10);
// Two-view BA of monocular initialisation: 20 robust iterations, first pose fixed by the caller.
BundleAdjustmentOptions TwoViewBundleAdjustmentOptions();

struct BundleAdjustmentResult {
  SolveSummary first_pass;   // the first solve
  SolveSummary second_pass;  // the solve without outliers (num_iterations 0 when not run)
  bool aborted = false;      // the abort flag stopped (or prevented) a solve
  int num_free_poses = 0;    // poses optimised (observed and not fixed)
  int num_free_points = 0;   // points optimised (observed at least once)
  int num_residuals = 0;     // observations in the first pass
  int num_outliers = 0;      // observations classified outlier at the end
  double seconds = 0.0;      // wall time of the whole call

  int num_iterations() const { return first_pass.num_iterations + second_pass.num_iterations; }
};

// Refines the non-fixed entries of *poses (cam_from_world) and the observed entries of *points
// (point_in_world). pose_fixed.size() == poses->size(). Observations use undistorted pixels of
// `camera` (stereo ones need camera.bf > 0) and octaves indexing level_sigma2.
// `observation_outlier` (optional) is resized to observations.size() and receives the final
// classification.
BundleAdjustmentResult BundleAdjust(const Camera& camera, const std::vector<double>& level_sigma2,
                                    std::vector<Rigid3d>* poses,
                                    const std::vector<bool>& pose_fixed,
                                    std::vector<Eigen::Vector3d>* points,
                                    const std::vector<ReprojectionObservation>& observations,
                                    std::vector<bool>* observation_outlier,
                                    const BundleAdjustmentOptions& options);

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_BUNDLE_ADJUSTMENT_H_
