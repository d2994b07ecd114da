// Private pieces of the two-view reconstruction (src/geometry/two_view*.cc): model scoring and
// motion recovery from a homography or a fundamental matrix. Not installed; tests may include it.
#ifndef DFSLAM_SRC_GEOMETRY_TWO_VIEW_INTERNAL_H_
#define DFSLAM_SRC_GEOMETRY_TWO_VIEW_INTERNAL_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dfslam/geometry/two_view.h"

namespace dfslam::two_view_internal {

// Chi-square gates (95%) used by ORB-SLAM2: 2 dof for a point transfer, 1 dof for a point-line
// distance. The fundamental score uses the 2-dof constant so both scores are comparable.
inline constexpr double kChi2TwoDof = 5.991;
inline constexpr double kChi2OneDof = 3.841;
// Points whose rays are closer than this cosine (about 0.36 deg) count as good for the hypothesis
// test even without a reliable depth, but are not reported as triangulated.
inline constexpr double kLowParallaxCos = 0.99998;

// A model scored on all matches: sum over matches of (gate - chi2) in each direction where the
// match passes both gates; inlier flags per match.
struct ModelScore {
  double score = 0.0;
  std::vector<bool> inliers;
  int num_inliers = 0;
};

// Symmetric transfer score of h2_from_1 (pixels2 ~ H pixels1), ORB-SLAM2's CheckHomography.
ModelScore ScoreHomography(const Eigen::Matrix3d& h2_from_1,
                           const std::vector<Eigen::Vector2d>& pixels1,
                           const std::vector<Eigen::Vector2d>& pixels2, double sigma);
// Symmetric epipolar score of F (x2^T F x1 = 0), ORB-SLAM2's CheckFundamental.
ModelScore ScoreFundamental(const Eigen::Matrix3d& f21, const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2, double sigma);

// Result of checking one motion hypothesis by triangulating the inlier matches.
struct HypothesisCheck {
  int num_good = 0;           // inliers that triangulate consistently (any parallax)
  double parallax_deg = 0.0;  // the element min(50, n-1) of the parallaxes sorted descending
  double median_parallax_deg = 0.0;  // the (lower) median parallax of the good points
  std::vector<Eigen::Vector3d> points_in_cam1;  // one per match
  std::vector<bool> triangulated;               // good and with parallax (cos < kLowParallaxCos)
};

// ORB-SLAM2's CheckRT: cam2 = R cam1 + t.
HypothesisCheck CheckMotion(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
                            const Eigen::Matrix3d& K, const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2,
                            const std::vector<bool>& inliers, double max_squared_error);

// A motion hypothesis (cam2 = rotation * cam1 + translation, |translation| = 1).
struct Motion {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
};

// Faugeras' decomposition of K^-1 H K into 8 hypotheses; empty (and *why set) when the singular
// values are too close (no translation visible: pure rotation or a static camera) or degenerate.
std::vector<Motion> DecomposeHomography(const Eigen::Matrix3d& h2_from_1, const Eigen::Matrix3d& K,
                                        std::string* why);
// The 4 hypotheses of the essential matrix E = K^T F K.
std::vector<Motion> DecomposeFundamental(const Eigen::Matrix3d& f21, const Eigen::Matrix3d& K);
// F = K^-T [t]x R K^-1 of a motion.
Eigen::Matrix3d FundamentalFromMotion(const Motion& motion, const Eigen::Matrix3d& K);

// Levenberg-Marquardt on the Huber-robustified Sampson errors (pixels) of the inlier matches over
// the 5-dof essential manifold (rotation and unit translation), starting from `motion`. The
// essential matrix is the same for all 4 hypotheses of one F, so any of them is a valid start.
Motion RefineEpipolarMotion(const Motion& motion, const Eigen::Matrix3d& K,
                            const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2,
                            const std::vector<bool>& inliers, double huber_px, int iterations);

// Checks every hypothesis and applies the acceptance rules (enough good points relative to the
// inliers, parallax, one clear winner with second best < ambiguity_ratio * best). Fills result.
void SelectMotion(const std::vector<Motion>& hypotheses, const Eigen::Matrix3d& K,
                  const std::vector<Eigen::Vector2d>& pixels1,
                  const std::vector<Eigen::Vector2d>& pixels2, const std::vector<bool>& inliers,
                  double ambiguity_ratio, const TwoViewOptions& options, TwoViewResult* result);

}  // namespace dfslam::two_view_internal

#endif  // DFSLAM_SRC_GEOMETRY_TWO_VIEW_INTERNAL_H_
