// Option checks of the tracking module and the state names.
#include <cmath>
#include <string>

#include "dfslam/tracking/tracker.h"

namespace dfslam {

namespace {

// Writes "<field> <problem>" into *why and returns false.
bool Fail(std::string* why, const std::string& field, const std::string& problem) {
  if (why != nullptr) *why = field + " " + problem;
  return false;
}

bool Positive(double value) { return std::isfinite(value) && value > 0.0; }
bool Fraction(double value) { return std::isfinite(value) && value >= 0.0 && value <= 1.0; }

// Checks a nested options struct and prefixes its message with `prefix`.
template <class Options>
bool CheckNested(const Options& options, const std::string& prefix, std::string* why) {
  std::string nested;
  if (options.Check(&nested)) return true;
  return Fail(why, prefix, nested);
}

}  // namespace

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kNoImagesYet:
      return "no_images_yet";
    case TrackingState::kNotInitialized:
      return "not_initialized";
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRotationOnly:
      return "rotation_only";
  }
  return "unknown";
}

bool TrackingStepOptions::Check(std::string* why) const {
  if (!Positive(motion_radius)) return Fail(why, "motion_radius", "must be > 0");
  if (!Positive(motion_radius_stereo)) return Fail(why, "motion_radius_stereo", "must be > 0");
  if (motion_min_matches < 0) return Fail(why, "motion_min_matches", "must be >= 0");
  if (!(reference_ratio > 0.0 && reference_ratio <= 1.0)) {
    return Fail(why, "reference_ratio", "must be in (0, 1]");
  }
  if (reference_min_matches < 0) return Fail(why, "reference_min_matches", "must be >= 0");
  if (min_map_inliers < 0) return Fail(why, "min_map_inliers", "must be >= 0");
  if (visual_odometry_min_points < 0) {
    return Fail(why, "visual_odometry_min_points", "must be >= 0");
  }
  if (local_max_keyframes < 1) return Fail(why, "local_max_keyframes", "must be >= 1");
  if (local_neighbours < 0) return Fail(why, "local_neighbours", "must be >= 0");
  if (!(local_viewing_cos >= -1.0 && local_viewing_cos <= 1.0)) {
    return Fail(why, "local_viewing_cos", "must be in [-1, 1]");
  }
  if (!Positive(local_radius_factor_rgbd)) {
    return Fail(why, "local_radius_factor_rgbd", "must be > 0");
  }
  if (!Positive(local_radius_factor_relocalized)) {
    return Fail(why, "local_radius_factor_relocalized", "must be > 0");
  }
  return CheckNested(local_search, "local_search:", why);
}

bool KeyFramePolicyOptions::Check(std::string* why) const {
  if (min_frames < 0) return Fail(why, "min_frames", "must be >= 0");
  if (!Fraction(ref_ratio)) return Fail(why, "ref_ratio", "must be in [0, 1]");
  if (!Fraction(ref_ratio_single_keyframe)) {
    return Fail(why, "ref_ratio_single_keyframe", "must be in [0, 1]");
  }
  if (!Fraction(ref_ratio_mono)) return Fail(why, "ref_ratio_mono", "must be in [0, 1]");
  if (!Fraction(weak_ratio)) return Fail(why, "weak_ratio", "must be in [0, 1]");
  if (min_inliers < 0) return Fail(why, "min_inliers", "must be >= 0");
  if (close_tracked_max < 0) return Fail(why, "close_tracked_max", "must be >= 0");
  if (close_untracked_min < 0) return Fail(why, "close_untracked_min", "must be >= 0");
  if (max_queue < 1) return Fail(why, "max_queue", "must be >= 1");
  if (min_new_points < 0) return Fail(why, "min_new_points", "must be >= 0");
  if (!(busy_mapper_wait_ms >= 0.0 && busy_mapper_wait_ms <= 60000.0)) {
    return Fail(why, "busy_mapper_wait_ms", "must be in [0, 60000]");
  }
  return true;
}

bool RotationOnlyOptions::Check(std::string* why) const {
  if (!(max_seconds >= 0.0) || !std::isfinite(max_seconds)) {
    return Fail(why, "max_seconds", "must be a finite value >= 0");
  }
  if (!Positive(window)) return Fail(why, "window", "must be > 0");
  if (!(ratio > 0.0 && ratio <= 1.0)) return Fail(why, "ratio", "must be in (0, 1]");
  if (min_inliers < 2) return Fail(why, "min_inliers", "must be >= 2");
  if (!Fraction(min_inlier_ratio)) return Fail(why, "min_inlier_ratio", "must be in [0, 1]");
  if (!Positive(chi2)) return Fail(why, "chi2", "must be > 0");
  if (iterations < 1) return Fail(why, "iterations", "must be >= 1");
  return true;
}

bool TrackerOptions::Check(std::string* why) const {
  if (!Positive(fps)) return Fail(why, "fps", "must be > 0");
  if (sensor != SensorType::kMonocular && !Positive(close_point_depth)) {
    return Fail(why, "close_point_depth", "must be > 0 for stereo / RGB-D");
  }
  if (!std::isfinite(close_point_depth) || close_point_depth < 0.0) {
    return Fail(why, "close_point_depth", "must be >= 0");
  }
  if (min_inliers < 0) return Fail(why, "min_inliers", "must be >= 0");
  if (min_inliers_after_relocalization < 0) {
    return Fail(why, "min_inliers_after_relocalization", "must be >= 0");
  }
  if (min_stereo_init_points < 0) return Fail(why, "min_stereo_init_points", "must be >= 0");
  if (min_mono_init_keypoints < 0) return Fail(why, "min_mono_init_keypoints", "must be >= 0");
  if (min_mono_init_matches < 8) return Fail(why, "min_mono_init_matches", "must be >= 8");
  if (min_mono_init_points < 1) return Fail(why, "min_mono_init_points", "must be >= 1");
  if (mono_init_confirmations < 1) return Fail(why, "mono_init_confirmations", "must be >= 1");
  if (!(mono_init_max_direction_change_deg >= 0.0 && mono_init_max_direction_change_deg <= 180.0)) {
    return Fail(why, "mono_init_max_direction_change_deg", "must be in [0, 180]");
  }
  if (reset_max_keyframes < 0) return Fail(why, "reset_max_keyframes", "must be >= 0");
  if (!(lost_seconds_before_new_map >= 0.0) || !std::isfinite(lost_seconds_before_new_map)) {
    return Fail(why, "lost_seconds_before_new_map", "must be a finite value >= 0");
  }
  return CheckNested(thresholds, "thresholds:", why) && CheckNested(two_view, "two_view:", why) &&
         CheckNested(relocalization, "relocalization:", why) &&
         CheckNested(pose, "pose:", why) && CheckNested(init_search, "init_search:", why) &&
         CheckNested(init_ba, "init_ba:", why) && CheckNested(steps, "steps:", why) &&
         CheckNested(keyframes, "keyframes:", why) &&
         CheckNested(rotation_only, "rotation_only:", why);
}

}  // namespace dfslam
