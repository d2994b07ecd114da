// Option checks and the typed error of the Tracker constructor.
#include <gtest/gtest.h>

#include "dfslam/util/error.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

TEST(TrackerOptionsTest, DefaultsAreValidAndOrbSlam2) {
  TrackerOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  EXPECT_EQ(options.min_inliers, 30);
  EXPECT_EQ(options.min_stereo_init_points, 500);
  EXPECT_EQ(options.min_mono_init_keypoints, 100);
  EXPECT_EQ(options.min_mono_init_matches, 100);
  EXPECT_EQ(options.min_mono_init_points, 100);
  EXPECT_EQ(options.steps.motion_radius, 15.0);
  EXPECT_EQ(options.steps.motion_radius_stereo, 7.0);
  EXPECT_EQ(options.steps.motion_min_matches, 20);
  EXPECT_EQ(options.steps.reference_ratio, 0.7);
  EXPECT_EQ(options.steps.reference_min_matches, 15);
  EXPECT_EQ(options.steps.min_map_inliers, 10);
  EXPECT_EQ(options.steps.local_max_keyframes, 80);
  EXPECT_EQ(options.steps.local_viewing_cos, 0.5);
  EXPECT_EQ(options.steps.local_search.ratio, 0.8);
  EXPECT_EQ(options.steps.local_radius_factor_rgbd, 3.0);
  EXPECT_FALSE(options.steps.visual_odometry_points);
  EXPECT_EQ(options.keyframes.ref_ratio, 0.75);
  EXPECT_EQ(options.keyframes.ref_ratio_single_keyframe, 0.4);
  EXPECT_EQ(options.keyframes.ref_ratio_mono, 0.9);
  EXPECT_EQ(options.init_search.window, 100.0);
  EXPECT_EQ(options.init_ba.num_iterations, TwoViewBundleAdjustmentOptions().num_iterations);
  EXPECT_STREQ(TrackingStateName(TrackingState::kLost), "lost");
}

TEST(TrackerOptionsTest, InvalidOptionsNameTheField) {
  std::string why;
  TrackerOptions options;
  options.sensor = SensorType::kRgbd;  // needs a close-point depth
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("close_point_depth"), std::string::npos) << why;
  options.close_point_depth = 3.0;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.steps.motion_radius = 0.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("steps: motion_radius"), std::string::npos) << why;
  options = TrackerOptions();
  options.keyframes.ref_ratio = 1.5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("keyframes: ref_ratio"), std::string::npos) << why;
  options = TrackerOptions();
  options.fps = 0.0;
  EXPECT_FALSE(options.Check(&why));
  options = TrackerOptions();
  options.thresholds.loose = 10.0;  // below strict
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("thresholds:"), std::string::npos) << why;
}

TEST(TrackerOptionsTest, ConstructorThrowsSettingsError) {
  WorldOptions world;
  world.num_points = 200;
  const SyntheticWorld w(world);
  const std::unique_ptr<Vocabulary> vocabulary = w.TrainVocabulary();
  Map map;
  LocalMappingOptions mapping;
  LocalMapper mapper(&map, vocabulary.get(), nullptr, mapping);
  TrackerOptions options;
  options.min_inliers = -1;
  EXPECT_THROW(Tracker(&map, vocabulary.get(), nullptr, &mapper, options), SettingsError);
  options = TrackerOptions();
  EXPECT_NO_THROW(Tracker(&map, vocabulary.get(), nullptr, &mapper, options));
}

}  // namespace
}  // namespace dfslam::tracking_testing
