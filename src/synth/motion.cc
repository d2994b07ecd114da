#include "dfslam/synth/motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "synth/seed.h"

namespace dfslam::synth {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr int kShakeTerms = 10;

// Adds `count` terms with periods uniform in [min_period, max_period]; the sum of their
// amplitudes is `amplitude`, so the added wander never exceeds it.
void AddWander(SineSum& s, double amplitude, double min_period, double max_period, int count,
               Random& rng) {
  for (int k = 0; k < count; ++k) {
    s.terms.push_back({amplitude / count, kTwoPi / rng.Uniform(min_period, max_period),
                       rng.Uniform(0.0, kTwoPi)});
  }
}

// Adds terms at integer multiples of a base angular frequency (keeps the sum periodic).
void AddHarmonics(SineSum& s, double amplitude, double omega, const std::vector<int>& multiples,
                  Random& rng) {
  for (int m : multiples) {
    s.terms.push_back({amplitude / multiples.size(), m * omega, rng.Uniform(0.0, kTwoPi)});
  }
}

// Band-limited shake: log-uniform frequencies in [f_min, f_max], amplitude ~ 1/f, total RMS `rms`.
void AddShake(SineSum& s, double rms, double f_min, double f_max, Random& rng) {
  if (rms <= 0.0) return;
  std::vector<SineSum::Term> terms;
  double power = 0.0;
  for (int k = 0; k < kShakeTerms; ++k) {
    const double f = f_min * std::pow(f_max / f_min, rng.Uniform());
    terms.push_back({1.0 / f, kTwoPi * f, rng.Uniform(0.0, kTwoPi)});
    power += 0.5 / (f * f);
  }
  const double scale = rms / std::sqrt(power);
  for (SineSum::Term& t : terms) {
    t.amplitude *= scale;
    s.terms.push_back(t);
  }
}

}  // namespace

const char* MotionTypeName(MotionType type) {
  switch (type) {
    case MotionType::kHandheld:
      return "handheld";
    case MotionType::kLoop:
      return "loop";
    case MotionType::kCorridor:
      return "corridor";
    case MotionType::kRotation:
      return "rotation";
    case MotionType::kFast:
      return "fast";
  }
  return "?";
}

bool MotionOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(speed_scale > 0.0 && speed_scale <= 10.0)) return fail("speed_scale must be in (0, 10]");
  if (!(shake_translation >= 0.0 && shake_translation <= 0.05))
    return fail("shake_translation must be in [0, 0.05] m");
  if (!(shake_rotation >= 0.0 && shake_rotation <= 0.1))
    return fail("shake_rotation must be in [0, 0.1] rad");
  if (!(shake_min_hz > 0.0 && shake_max_hz >= shake_min_hz && shake_max_hz <= 100.0)) {
    return fail("shake band must satisfy 0 < shake_min_hz <= shake_max_hz <= 100");
  }
  if (!(loop_fraction > 0.2 && loop_fraction <= 1.0))
    return fail("loop_fraction must be in (0.2, 1]");
  if (!(eye_height > 0.0)) return fail("eye_height must be > 0");
  return true;
}

double SineSum::Value(double t) const {
  double v = offset + rate * t;
  for (const Term& k : terms) v += k.amplitude * std::sin(k.omega * t + k.phase);
  return v;
}

double SineSum::Derivative(double t) const {
  double v = rate;
  for (const Term& k : terms) v += k.amplitude * k.omega * std::cos(k.omega * t + k.phase);
  return v;
}

double SineSum::SecondDerivative(double t) const {
  double v = 0.0;
  for (const Term& k : terms)
    v -= k.amplitude * k.omega * k.omega * std::sin(k.omega * t + k.phase);
  return v;
}

CameraMotion::CameraMotion(const MotionOptions& o, const AlignedBox& free_space, double duration,
                           uint64_t seed)
    : duration_(duration) {
  std::string why;
  if (!o.Check(&why)) throw InvalidArgument("MotionOptions: " + why);
  if (!(duration > 0.0)) throw InvalidArgument("CameraMotion: duration must be positive");
  const Eigen::Vector3d half = 0.5 * (free_space.max - free_space.min);
  if (!(half.minCoeff() > 0.0)) throw InvalidArgument("CameraMotion: the scene has no free space");
  Random rng(internal::MixSeed(seed, internal::kStreamMotion));
  const Eigen::Vector3d centre = free_space.Centre();
  const double z_amp = std::min(0.15, 0.8 * half.z());
  const double eye =
      std::clamp(o.eye_height, free_space.min.z() + z_amp, free_space.max.z() - z_amp);
  for (int a = 0; a < 3; ++a) path_[a].offset = centre[a];
  path_[2].offset = eye;
  const double s = o.speed_scale;
  switch (o.type) {
    case MotionType::kHandheld:
    case MotionType::kFast: {
      const double f = (o.type == MotionType::kFast ? 3.0 : 1.0) * s;
      AddWander(path_[0], 0.85 * half.x(), 8.0 / f, 16.0 / f, 3, rng);
      AddWander(path_[1], 0.85 * half.y(), 8.0 / f, 16.0 / f, 3, rng);
      AddWander(path_[2], z_amp, 6.0 / f, 12.0 / f, 2, rng);
      yaw_.offset = rng.Uniform(0.0, kTwoPi);
      AddWander(yaw_, 1.3, 10.0 / f, 20.0 / f, 3, rng);
      pitch_.offset = -0.12;
      AddWander(pitch_, 0.15, 5.0 / f, 10.0 / f, 2, rng);
      AddWander(roll_, 0.05, 4.0 / f, 8.0 / f, 2, rng);
      break;
    }
    case MotionType::kRotation: {
      for (int a = 0; a < 3; ++a)
        AddWander(path_[a], std::min(0.01, half[a]), 6.0 / s, 12.0 / s, 2, rng);
      yaw_.offset = rng.Uniform(0.0, kTwoPi);
      AddWander(yaw_, 1.2, 6.0 / s, 10.0 / s, 2, rng);
      pitch_.offset = -0.1;
      AddWander(pitch_, 0.25, 5.0 / s, 8.0 / s, 2, rng);
      AddWander(roll_, 0.05, 4.0 / s, 8.0 / s, 2, rng);
      break;
    }
    case MotionType::kLoop: {
      // Ellipse x = cx + a cos(w t), y = cy + b sin(w t); heading turns with the position angle.
      // Every other term is a harmonic of w, so the pose at t = 2 pi / w equals the pose at 0.
      const double omega = kTwoPi / (o.loop_fraction * duration);
      path_[0].terms.push_back({0.9 * half.x(), omega, M_PI / 2});
      path_[1].terms.push_back({0.9 * half.y(), omega, 0.0});
      AddHarmonics(path_[2], z_amp, omega, {2, 3}, rng);
      yaw_.offset = rng.Uniform(-0.4, 0.4);
      yaw_.rate = omega;
      AddHarmonics(yaw_, 0.3, omega, {3, 5}, rng);
      pitch_.offset = -0.1;
      AddHarmonics(pitch_, 0.1, omega, {2, 4}, rng);
      AddHarmonics(roll_, 0.04, omega, {3, 4}, rng);
      break;
    }
    case MotionType::kCorridor: {
      const double x0 = free_space.min.x() + 0.1, x1 = free_space.max.x() - 0.1;
      path_[0].offset = x0;
      path_[0].rate = (x1 - x0) / duration;  // the whole free length, whatever the speed scale
      AddWander(path_[1], 0.8 * half.y(), 6.0, 12.0, 2, rng);
      AddWander(path_[2], std::min(0.1, z_amp), 6.0, 12.0, 2, rng);
      yaw_.offset = 0.0;
      AddWander(yaw_, 0.6, 8.0 / s, 14.0 / s, 2, rng);
      pitch_.offset = -0.05;
      AddWander(pitch_, 0.1, 5.0 / s, 10.0 / s, 2, rng);
      AddWander(roll_, 0.04, 4.0 / s, 8.0 / s, 2, rng);
      break;
    }
  }
  for (int a = 0; a < 3; ++a) {
    AddShake(path_[a], o.shake_translation, o.shake_min_hz, o.shake_max_hz, rng);
    AddShake(shake_rotation_[a], o.shake_rotation, o.shake_min_hz, o.shake_max_hz, rng);
  }
}

Eigen::Matrix3d CameraMotion::BaseRotation(double t) const {
  const double yaw = yaw_.Value(t), pitch = pitch_.Value(t), roll = roll_.Value(t);
  const Eigen::Vector3d forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                std::sin(pitch));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw),
                              0.0);  // forward x world-up, normalised
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_look;
  world_from_look << right, down, forward;
  return world_from_look * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Rigid3d CameraMotion::WorldFromCam(double t) const {
  const Eigen::Vector3d shake(shake_rotation_[0].Value(t), shake_rotation_[1].Value(t),
                              shake_rotation_[2].Value(t));
  Eigen::Matrix3d r = BaseRotation(t);
  const double angle = shake.norm();
  if (angle > 0.0) r = r * Eigen::AngleAxisd(angle, shake / angle).toRotationMatrix();
  return Rigid3d(Eigen::Quaterniond(r), Position(t));
}

Eigen::Vector3d CameraMotion::Position(double t) const {
  return {path_[0].Value(t), path_[1].Value(t), path_[2].Value(t)};
}

Eigen::Vector3d CameraMotion::Velocity(double t) const {
  return {path_[0].Derivative(t), path_[1].Derivative(t), path_[2].Derivative(t)};
}

Eigen::Vector3d CameraMotion::Acceleration(double t) const {
  return {path_[0].SecondDerivative(t), path_[1].SecondDerivative(t), path_[2].SecondDerivative(t)};
}

}  // namespace dfslam::synth
