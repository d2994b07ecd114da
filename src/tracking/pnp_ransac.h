// EPnP inside RANSAC for relocalization (ORB-SLAM2 PnPsolver's role): minimal samples of four
// 2-D/3-D correspondences solved with OpenCV's EPnP (undistorted pixels and K, no distortion),
// inliers by a per-correspondence chi-square gate on the squared reprojection error, the best
// hypothesis refined by EPnP on all its inliers.
//
// Stateless apart from the caller's Random; any thread.
#ifndef DFSLAM_SRC_TRACKING_PNP_RANSAC_H_
#define DFSLAM_SRC_TRACKING_PNP_RANSAC_H_

#include <Eigen/Core>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/util/random.h"

namespace dfslam::tracking {

struct PnpCorrespondence {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // undistorted pixel
  double sigma2 = 1.0;                              // keypoint variance (scale factor^(2 * level))
};

struct PnpRansacOptions {
  double probability = 0.99;      // confidence of drawing one all-inlier sample
  int min_inliers = 10;           // absolute minimum of inliers
  double min_inlier_ratio = 0.5;  // ... and this share of the correspondences
  int max_iterations = 300;       // cap on the samples drawn
  double chi2 = 5.991;            // gate: squared error < chi2 * sigma2
};

struct PnpRansacResult {
  bool ok = false;
  Rigid3d cam_from_world;
  std::vector<bool> inliers;  // one per correspondence
  int num_inliers = 0;
  int iterations = 0;  // samples drawn
};

// Inlier flags of `cam_from_world` (points behind the camera are outliers); returns their count.
int CountPnpInliers(const std::vector<PnpCorrespondence>& correspondences, const Camera& camera,
                    const Rigid3d& cam_from_world, double chi2, std::vector<bool>* inliers);

// EPnP on all of `correspondences` (at least 4); false when OpenCV fails or the result is not
// finite.
bool SolveEpnp(const std::vector<PnpCorrespondence>& correspondences, const Camera& camera,
               Rigid3d* cam_from_world);

// RANSAC: needs max(min_inliers, ceil(min_inlier_ratio * n), 4) inliers; draws
// min(max_iterations, log(1 - p) / log(1 - w^4)) samples with w = the required share, stopping
// earlier once the best hypothesis' own inlier share makes more samples unnecessary.
PnpRansacResult EpnpRansac(const std::vector<PnpCorrespondence>& correspondences,
                           const Camera& camera, const PnpRansacOptions& options, Random* random);

}  // namespace dfslam::tracking

#endif  // DFSLAM_SRC_TRACKING_PNP_RANSAC_H_
