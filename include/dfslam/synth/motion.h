// Smooth camera trajectories with exact ground truth.
//
// Every trajectory is an analytic (C-infinity) function of time: a low-frequency path made of a
// few sinusoids (plus a constant velocity for the corridor and the loop's steady turn), and a
// band-limited shake (sums of sinusoids between shake_min_hz and shake_max_hz with a 1/f amplitude
// law) on both position and orientation. The camera looks along yaw / pitch angles that are
// themselves smooth functions of time, so the pose, its velocity and its acceleration exist and
// are bounded everywhere; the pose can be evaluated at any time (motion blur samples sub-frame
// times). Positions stay inside the scene's free space, which keeps the camera clear of geometry.
//
// World frame: z up (as in Scene). Camera frame: x right, y down, z forward.
#ifndef DFSLAM_SYNTH_MOTION_H_
#define DFSLAM_SYNTH_MOTION_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/synth/scene.h"

namespace dfslam::synth {

enum class MotionType {
  kHandheld,  // slow wandering path inside the free space, looking around at the walls
  kLoop,      // an ellipse that returns to its start (same position and heading) before the end
  kCorridor,  // forward along +x through the whole corridor, looking left and right of the axis
  kRotation,  // nearly fixed position, large yaw / pitch sweeps
  kFast,      // like kHandheld but about three times faster in translation and rotation
};

// "handheld", "loop", "corridor", "rotation", "fast".
const char* MotionTypeName(MotionType type);

struct MotionOptions {
  MotionType type = MotionType::kHandheld;
  double speed_scale = 1.0;          // multiplies the speed of the low-frequency path and sweeps
  double shake_translation = 0.002;  // RMS of the positional shake per axis (metres)
  double shake_rotation = 0.004;     // RMS of the rotational shake per axis (radians)
  double shake_min_hz = 1.0;         // band of the shake
  double shake_max_hz = 8.0;
  double loop_fraction = 0.9;  // kLoop: the loop closes at this fraction of the duration
  double eye_height = 1.35;    // preferred camera height (clamped into the free space)
  bool Check(std::string* why) const;
};

// A sum of sinusoids plus a linear term: offset + rate * t + sum_k amp_k sin(omega_k t + phase_k).
struct SineSum {
  struct Term {
    double amplitude = 0.0;
    double omega = 0.0;  // rad/s
    double phase = 0.0;
  };
  double offset = 0.0;
  double rate = 0.0;
  std::vector<Term> terms;
  double Value(double t) const;
  double Derivative(double t) const;
  double SecondDerivative(double t) const;
};

// The trajectory of one sequence. Immutable; thread-safe.
class CameraMotion {
 public:
  // `duration`: length of the sequence in seconds (the loop / corridor are scaled to it).
  // Throws InvalidArgument for invalid options or an empty free space.
  CameraMotion(const MotionOptions& options, const AlignedBox& free_space, double duration,
               uint64_t seed);

  // Pose of the camera at time t (seconds from the start; any real t is valid).
  Rigid3d WorldFromCam(double t) const;
  // Position of the camera centre and its exact time derivatives (world frame).
  Eigen::Vector3d Position(double t) const;
  Eigen::Vector3d Velocity(double t) const;
  Eigen::Vector3d Acceleration(double t) const;
  double duration() const { return duration_; }

 private:
  Eigen::Matrix3d BaseRotation(double t) const;  // look direction from yaw / pitch / roll

  double duration_ = 0.0;
  std::array<SineSum, 3> path_;  // x, y, z of the low-frequency path plus the positional shake
  SineSum yaw_, pitch_, roll_;   // radians; yaw about world z from +x, pitch up positive
  std::array<SineSum, 3> shake_rotation_;  // rotation vector in the camera frame (radians)
};

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_MOTION_H_
