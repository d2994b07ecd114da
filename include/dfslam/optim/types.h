// Plain data shared by every optimisation of the SLAM back end (module `optim`).
//
// The optimisers take and return plain vectors of poses, points and observations; the map
// module adapts its KeyFrame / MapPoint classes to these structs. Nothing here is shared
// between threads: each call owns its inputs for its duration.
//
// Conventions (ORB-SLAM2): pixels are UNDISTORTED image coordinates (K * normalized point);
// a residual is measured in pixels and weighted by the inverse variance of the keypoint's
// pyramid level, 1 / sigma^2 with sigma^2 = scale_factor^(2 * octave).
#ifndef DFSLAM_OPTIM_TYPES_H_
#define DFSLAM_OPTIM_TYPES_H_

#include <Eigen/Core>
#include <vector>

namespace dfslam {

// Chi-square quantiles at 95% for 2 (mono: u, v) and 3 (stereo: u, v, u_right) degrees of
// freedom. Used as outlier gates on the squared, information-weighted (unrobustified) error and,
// through their square roots, as Huber kernel widths.
inline constexpr double kChi2Mono = 5.991;
inline constexpr double kChi2Stereo = 7.815;

// One keypoint measurement of a point by a camera in a bundle adjustment.
struct ReprojectionObservation {
  int pose_index = -1;          // index into the poses vector
  int point_index = -1;         // index into the points vector
  Eigen::Vector2d pixel{0, 0};  // undistorted keypoint (u, v) in the left / only image
  // Undistorted x of the same point in the right image of a rectified stereo pair (for RGB-D the
  // virtual right x = u - bf / depth); < 0 means monocular (2-D residual), >= 0 stereo (3-D).
  double right_x = -1.0;
  int octave = 0;  // pyramid level of the keypoint; selects the weight 1 / level_sigma2[octave]

  bool IsStereo() const { return right_x >= 0.0; }
};

// One 2-D/3-D correspondence for motion-only BA: the map point is held fixed.
struct PoseObservation {
  Eigen::Vector2d pixel{0, 0};              // undistorted keypoint (u, v)
  double right_x = -1.0;                    // as in ReprojectionObservation; < 0: monocular
  int octave = 0;                           // pyramid level (weight 1 / level_sigma2[octave])
  Eigen::Vector3d point_in_world{0, 0, 0};  // the matched map point

  bool IsStereo() const { return right_x >= 0.0; }
};

// sigma^2 per pyramid level: level_sigma2[l] = scale_factor^(2 l), l = 0 .. num_levels - 1.
std::vector<double> MakeLevelSigma2(double scale_factor, int num_levels);

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_TYPES_H_
