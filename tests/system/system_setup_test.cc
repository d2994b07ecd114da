// ScaleInitializationToBudget (issue 15): initialisation counts follow the feature budget.
#include <gtest/gtest.h>

#include "dfslam/tracking/tracker.h"
#include "system/system_setup.h"

namespace dfslam {
namespace {

TrackerOptions Scaled(int num_features) {
  TrackerOptions options;
  system_internal::ScaleInitializationToBudget(num_features, &options);
  return options;
}

TEST(ScaleInitializationToBudget, KeepsOrbSlam2CountsForLargeBudgets) {
  for (int n : {2000, 3000}) {
    const TrackerOptions o = Scaled(n);
    EXPECT_EQ(o.min_stereo_init_points, 500);
    EXPECT_EQ(o.min_mono_init_keypoints, 100);
    EXPECT_EQ(o.min_mono_init_matches, 100);
    EXPECT_EQ(o.min_mono_init_points, 100);
  }
  EXPECT_EQ(Scaled(1000).min_mono_init_matches, 100);
}

TEST(ScaleInitializationToBudget, SmallBudgetsKeepTheShares) {
  EXPECT_EQ(Scaled(1000).min_stereo_init_points, 250);
  EXPECT_EQ(Scaled(700).min_stereo_init_points, 175);
  EXPECT_EQ(Scaled(500).min_stereo_init_points, 125);
  EXPECT_EQ(Scaled(300).min_stereo_init_points, 75);
  EXPECT_EQ(Scaled(500).min_mono_init_keypoints, 50);
  EXPECT_EQ(Scaled(300).min_mono_init_matches, 30);
  EXPECT_EQ(Scaled(100).min_mono_init_points, 30);  // never below 30
  std::string why;
  EXPECT_TRUE(Scaled(100).Check(&why)) << why;
}

}  // namespace
}  // namespace dfslam
