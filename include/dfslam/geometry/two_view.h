// Two-view geometry for monocular initialisation (ORB-SLAM2 Initializer) and triangulation.
//
//   TwoViewResult r = ReconstructTwoView(K, pixels1, pixels2, {});
//   if (r.success) { r.cam2_from_cam1; r.points_in_cam1[i] where r.triangulated[i]; }
//
// Homography and fundamental matrix are estimated in parallel RANSAC over the same minimal
// 8-point sets (normalised DLT / normalised 8-point with rank-2 enforcement), scored by ORB-SLAM2's
// symmetric transfer chi-square scores (thresholds 5.991 for H and 3.841 for F, sigma in pixels),
// and the homography is chosen when S_H / (S_H + S_F) > h_selection_ratio. The chosen model is
// decomposed (H: Faugeras' 8 motion hypotheses; F: E = K^T F K, 4 hypotheses) and every hypothesis
// is checked by triangulating the inlier matches (positive depth in both views, parallax,
// reprojection error < 4 sigma^2); a solution is accepted only when it is clearly better than the
// second best, triangulates enough points and has enough parallax (ORB-SLAM2's checks against
// low-parallax and ambiguous solutions). The translation has unit norm (monocular scale is free).
//
// Three additions to ORB-SLAM2, each with an option to turn it off (see docs/two_view.md): the
// RANSAC winners are re-fitted on their inliers (refine_iterations), a chosen F is polished on the
// Sampson error before its hypotheses are checked (refine_motion), and H is also chosen when it
// explains most of F's inliers (h_inlier_fraction; F is degenerate on planes). `failure` starts
// with a fixed phrase: "too few matches", "no model found", "degenerate homography",
// "no parallax" (H of a rotating/static camera), "parallax too low", "too few triangulated
// points", "too few good points", "ambiguous motion".
//
// Pure Eigen, stateless, deterministic for a seed. Pixels are UNDISTORTED pixels of one camera K.
#ifndef DFSLAM_GEOMETRY_TWO_VIEW_H_
#define DFSLAM_GEOMETRY_TWO_VIEW_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dfslam/geometry/rigid3.h"

namespace dfslam {

struct TwoViewOptions {
  double sigma = 1.0;               // keypoint noise in pixels (ORB-SLAM2: 1.0, level-0 keypoints)
  int ransac_iterations = 200;      // minimal sets drawn (ORB-SLAM2: 200)
  uint64_t seed = 0;                // RANSAC sampling seed
  double h_selection_ratio = 0.40;  // choose H when S_H / (S_H + S_F) > this (ORB-SLAM2: 0.40)
  // Also choose H when its inliers are at least this fraction of F's: F is degenerate on a
  // (near-)planar scene and then gives a wrong motion that can pass every check; planar scenes
  // score R_H just under 0.40 about 1 time in 10 here. Not in ORB-SLAM2; a value > 1 disables it.
  double h_inlier_fraction = 0.8;
  double min_parallax_deg = 1.0;  // median-ish parallax required (ORB-SLAM2: 1.0)
  // F chosen while the homography explains at least this fraction of F's inliers: F is
  // degenerate for a rotating camera (any epipole fits), so the translation must also show in
  // the homography: d1 / d3 - 1 of K^-1 H K (about |t| / plane depth) must reach
  // tan(min_parallax_deg), else "no parallax". Not in ORB-SLAM2; a value > 1 disables it.
  double rotation_check_support = 1.01;
  int min_triangulated = 50;      // points with good geometry required (ORB-SLAM2: 50)
  // Ambiguity: the second-best hypothesis must have fewer good points than this fraction of the
  // best's (ORB-SLAM2: 0.75 for H, 0.7 for F).
  double ambiguity_ratio_h = 0.75;
  double ambiguity_ratio_f = 0.7;
  // Good points must be at least this fraction of the inliers (ORB-SLAM2: 0.9).
  double min_good_fraction = 0.9;
  // After RANSAC, re-fit the best H and F on all their inliers (normalised DLT / 8-point) and keep
  // the re-fit while it scores higher, up to this many times. 0 = ORB-SLAM2 (minimal-set models
  // only, which with 1 px noise keep only ~70% of the true matches as F inliers).
  int refine_iterations = 5;
  // Polish the motion of a chosen F by Levenberg-Marquardt on the Sampson error of its inliers
  // before the hypotheses are checked (not in ORB-SLAM2, which leaves that to the first BA).
  bool refine_motion = true;
  // Run the H and F RANSAC on two threads (the result is identical either way).
  bool use_threads = true;
  bool Check(std::string* why) const;
};

struct TwoViewResult {
  bool success = false;
  std::string failure;  // why it failed (for logs), empty on success
  bool used_homography = false;
  double score_h = 0.0;
  double score_f = 0.0;
  int num_inliers = 0;                          // inliers of the chosen model (after refinement)
  int num_triangulated = 0;                     // entries with triangulated[i] == true
  double parallax_deg = 0.0;                    // parallax of the accepted solution
  Rigid3d cam2_from_cam1;                       // |translation| = 1
  std::vector<Eigen::Vector3d> points_in_cam1;  // one per match (valid where triangulated)
  std::vector<bool> triangulated;               // one per match
};

// pixels1[i] <-> pixels2[i] are the putative matches (undistorted pixels). Needs >= 8 matches
// (fewer: success false). Throws InvalidArgument for different sizes or invalid options.
TwoViewResult ReconstructTwoView(const Eigen::Matrix3d& K,
                                 const std::vector<Eigen::Vector2d>& pixels1,
                                 const std::vector<Eigen::Vector2d>& pixels2,
                                 const TwoViewOptions& options = {});

// Linear (DLT, SVD) triangulation of one point from two views; projection matrices map world
// points to homogeneous pixels (K [R | t] of cam_from_world). Returns the point in the world
// frame (may be at infinity: check the result is finite and in front of both cameras).
Eigen::Vector3d TriangulateDlt(const Eigen::Matrix<double, 3, 4>& projection1,
                               const Eigen::Matrix<double, 3, 4>& projection2,
                               const Eigen::Vector2d& pixel1, const Eigen::Vector2d& pixel2);

// Normalised-DLT homography (pixels2 ~ H pixels1) from >= 4 matches; and normalised 8-point
// fundamental matrix (x2^T F x1 = 0, rank 2) from >= 8 matches. For RANSAC internals and tests.
Eigen::Matrix3d ComputeHomography(const std::vector<Eigen::Vector2d>& pixels1,
                                  const std::vector<Eigen::Vector2d>& pixels2);
Eigen::Matrix3d ComputeFundamental(const std::vector<Eigen::Vector2d>& pixels1,
                                   const std::vector<Eigen::Vector2d>& pixels2);

}  // namespace dfslam

#endif  // DFSLAM_GEOMETRY_TWO_VIEW_H_
