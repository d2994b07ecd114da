// Smooth synthetic trajectories for the eval tests (header-only, tests/eval only).
#ifndef DFSLAM_TESTS_EVAL_SYNTHETIC_TRAJECTORY_H_
#define DFSLAM_TESTS_EVAL_SYNTHETIC_TRAJECTORY_H_

#include <cmath>

#include "dfslam/geometry/trajectory.h"
#include "dfslam/util/random.h"

namespace dfslam::eval::testing {

// A camera flying a wobbly loop of about 4 m x 3 m (1 m of height change), looking along its
// direction of travel, sampled at `rate_hz` from `t0`.
inline Trajectory LoopTrajectory(int n, double rate_hz = 30.0, double t0 = 1000.0) {
  Trajectory trajectory;
  for (int i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    const double a = 2.0 * M_PI * i / n;
    const Eigen::Vector3d position(2.0 * std::cos(a), 1.5 * std::sin(a),
                                   0.5 * std::sin(2 * a) + 1.0);
    const Eigen::Quaterniond rotation =
        Eigen::AngleAxisd(a + M_PI / 2, Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(0.2 * std::sin(3 * a), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX());
    trajectory.push_back({t0 + t, Rigid3d(rotation, position)});
  }
  return trajectory;
}

// The same trajectory seen from another world frame: est_world_from_cam = est_from_gt * gt pose
// (positions scaled by est_from_gt.scale).
inline Trajectory InOtherWorld(const Trajectory& gt, const Sim3d& est_world_from_gt_world) {
  Trajectory out;
  for (const TimedPose& p : gt) {
    out.push_back(
        {p.timestamp, Rigid3d(est_world_from_gt_world.rotation * p.world_from_cam.rotation,
                              est_world_from_gt_world * p.world_from_cam.translation)});
  }
  return out;
}

// Adds independent Gaussian noise of `sigma` metres to each coordinate of every position.
inline Trajectory WithPositionNoise(const Trajectory& trajectory, double sigma, uint64_t seed) {
  Random rng(seed);
  Trajectory out = trajectory;
  for (TimedPose& p : out) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made other noise).
    const double z = rng.Gaussian(0, sigma), y = rng.Gaussian(0, sigma), x = rng.Gaussian(0, sigma);
    p.world_from_cam.translation += Eigen::Vector3d(x, y, z);
  }
  return out;
}

}  // namespace dfslam::eval::testing

#endif  // DFSLAM_TESTS_EVAL_SYNTHETIC_TRAJECTORY_H_
