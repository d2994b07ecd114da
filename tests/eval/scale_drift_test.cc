// Scale drift: the Sim3 scales of the first and last third of the matches (split by
// ground-truth path length) against exactly constructed estimates.
#include "dfslam/eval/scale_drift.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

// The synthetic loop enlarged 20 times (a path of about 230 m).
Trajectory LargeLoop(int n) {
  return testing::InOtherWorld(
      testing::LoopTrajectory(n),
      Sim3d(20.0, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()));
}

// Cumulative path length along the positions of `trajectory` (0 at the first pose).
std::vector<double> CumulativeLength(const Trajectory& trajectory) {
  std::vector<double> lengths = {0.0};
  for (size_t i = 1; i < trajectory.size(); ++i) {
    lengths.push_back(lengths.back() + (trajectory[i].world_from_cam.translation -
                                        trajectory[i - 1].world_from_cam.translation)
                                           .norm());
  }
  return lengths;
}

// The estimate of `gt` in a rotated, shifted world whose map scale (est metres per gt metre)
// is `scale_of(path length)` at each pose.
template <typename ScaleOf>
Trajectory GrowingEstimate(const Trajectory& gt, ScaleOf scale_of) {
  const std::vector<double> lengths = CumulativeLength(gt);
  const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  Trajectory estimate;
  for (size_t i = 0; i < gt.size(); ++i) {
    const Sim3d est_from_gt(scale_of(lengths[i]), rotation, Eigen::Vector3d(4, -2, 1));
    estimate.push_back(testing::InOtherWorld({gt[i]}, est_from_gt).front());
  }
  return estimate;
}

std::vector<PoseMatch> AllMatches(int n) {
  std::vector<PoseMatch> matches;
  for (int i = 0; i < n; ++i) matches.push_back({i, i});
  return matches;
}

TEST(ScaleDriftTest, KnownScaleGrowthGivesTheKnownDrift) {
  const Trajectory gt = LargeLoop(900);
  const double total = CumulativeLength(gt).back();
  // The map's scale is 0.5 over the first third, grows linearly by 8% over the middle third and
  // is 0.54 over the last (constant within each third, so each third's Sim3 fit is exact).
  const double c_first = 0.5, c_last = 0.54;
  const Trajectory estimate = GrowingEstimate(gt, [&](double length) {
    const double u = std::clamp((length - total / 3.0) / (total / 3.0), 0.0, 1.0);
    return c_first + (c_last - c_first) * u;
  });
  const ScaleDriftResult drift = ComputeScaleDrift(gt, estimate, AllMatches(900));
  ASSERT_TRUE(drift.valid) << drift.reason;
  EXPECT_TRUE(drift.reason.empty());
  // The alignment scale is gt per estimate metre: 1 / c.
  EXPECT_NEAR(drift.first_scale, 1.0 / c_first, 1e-9);
  EXPECT_NEAR(drift.last_scale, 1.0 / c_last, 1e-9);
  const double ratio = c_first / c_last;
  EXPECT_NEAR(drift.ratio, ratio, 1e-9);
  EXPECT_NEAR(drift.path_m, 2.0 * total / 3.0, 1e-9 * total);
  const double expected = (ratio - 1.0) * 100.0 / (2.0 * total / 3.0 / 100.0);
  EXPECT_NEAR(drift.percent_per_100m, expected, 1e-6 * std::abs(expected));
  EXPECT_LT(drift.percent_per_100m, 0.0);  // the map grows, so the alignment scale shrinks
  // Each third holds about 300 of the evenly spread poses.
  EXPECT_NEAR(drift.first_matched, 300, 30);
  EXPECT_NEAR(drift.last_matched, 300, 30);
}

TEST(ScaleDriftTest, ContinuousLinearGrowthIsMeasuredAtTheThirdsCentres) {
  // Scale growing linearly all along: each third's fit is then an average over the third, close
  // to the value at its centre (L/6, 5L/6) but not exactly it.
  const Trajectory gt = LargeLoop(900);
  const double total = CumulativeLength(gt).back();
  const double growth_per_m = 0.1 / total;  // +10% over the whole path
  const Trajectory estimate =
      GrowingEstimate(gt, [&](double length) { return 1.0 + growth_per_m * length; });
  const ScaleDriftResult drift = ComputeScaleDrift(gt, estimate, AllMatches(900));
  ASSERT_TRUE(drift.valid) << drift.reason;
  const double ratio =
      (1.0 + growth_per_m * total / 6.0) / (1.0 + growth_per_m * 5.0 * total / 6.0);
  EXPECT_NEAR(drift.ratio, ratio, 0.005);
  EXPECT_NEAR(drift.path_m, 2.0 * total / 3.0, 1e-9 * total);
  EXPECT_NEAR(drift.percent_per_100m, (drift.ratio - 1.0) * 1e4 / drift.path_m, 1e-12);
}

TEST(ScaleDriftTest, ConstantScaleHasNoDrift) {
  const Trajectory gt = LargeLoop(300);
  const Trajectory estimate = GrowingEstimate(gt, [](double) { return 0.25; });
  const ScaleDriftResult drift = ComputeScaleDrift(gt, estimate, AllMatches(300));
  ASSERT_TRUE(drift.valid);
  EXPECT_NEAR(drift.first_scale, 4.0, 1e-9);
  EXPECT_NEAR(drift.last_scale, 4.0, 1e-9);
  EXPECT_NEAR(drift.percent_per_100m, 0.0, 1e-9);
}

TEST(ScaleDriftTest, TooFewPosesInAThirdIsNotAvailableWithAReason) {
  const Trajectory gt = LargeLoop(300);
  const Trajectory estimate = GrowingEstimate(gt, [](double) { return 1.0; });
  // Four matches spread over the loop: two fall in the first third, one in the last.
  const std::vector<PoseMatch> matches = {{0, 0}, {50, 50}, {150, 150}, {290, 290}};
  const ScaleDriftResult drift = ComputeScaleDrift(gt, estimate, matches);
  EXPECT_FALSE(drift.valid);
  EXPECT_EQ(drift.reason,
            "the first third has 2 matched pose(s), need 3; the last third has 1 matched "
            "pose(s), need 3");
  EXPECT_TRUE(std::isnan(drift.first_scale));
  EXPECT_TRUE(std::isnan(drift.percent_per_100m));
  EXPECT_TRUE(std::isfinite(drift.path_m));

  const ScaleDriftResult none = ComputeScaleDrift(gt, estimate, {});
  EXPECT_FALSE(none.valid);
  EXPECT_EQ(none.reason, "no matched poses");
  Trajectory still(10, gt.front());
  const ScaleDriftResult stationary = ComputeScaleDrift(still, still, AllMatches(10));
  EXPECT_EQ(stationary.reason, "the matched ground truth does not move (path length 0)");
  // An estimate that stands still while the ground truth moves: no scale for either third.
  const ScaleDriftResult frozen =
      ComputeScaleDrift(gt, Trajectory(300, gt.front()), AllMatches(300));
  EXPECT_FALSE(frozen.valid);
  EXPECT_EQ(frozen.reason.rfind("the first third cannot be aligned: ", 0), 0u) << frozen.reason;
  EXPECT_NE(frozen.reason.find("; the last third cannot be aligned: "), std::string::npos);
}

TEST(ScaleDriftTest, ReportedOnlyForSim3Runs) {
  const Trajectory gt = LargeLoop(300);
  const Trajectory estimate = GrowingEstimate(gt, [](double) { return 0.5; });
  EvaluationOptions options;
  options.alignment = AlignmentType::kSim3;
  const EvaluationReport sim3 = EvaluateTrajectories(gt, {{"mono", "", estimate}}, options);
  ASSERT_TRUE(sim3.results[0].scale_drift.has_value());
  EXPECT_NEAR(sim3.results[0].scale_drift->first_scale, 2.0, 1e-9);
  const std::string json = FormatReportJson(sim3);
  EXPECT_NE(json.find("\"scale_drift\": {\n        \"valid\": true,\n        \"reason\": null"),
            std::string::npos)
      << json;
  EXPECT_NE(FormatReportTable(sim3).find("scale drift [%/100m]"), std::string::npos);

  options.alignment = AlignmentType::kSE3;
  const EvaluationReport se3 = EvaluateTrajectories(gt, {{"stereo", "", gt}}, options);
  EXPECT_FALSE(se3.results[0].scale_drift.has_value());
  EXPECT_EQ(FormatReportJson(se3).find("scale_drift"), std::string::npos);
  EXPECT_EQ(FormatReportTable(se3).find("scale drift"), std::string::npos);
}

}  // namespace
}  // namespace dfslam::eval
