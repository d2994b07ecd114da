#include "dfslam/eval/association.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "dfslam/util/random.h"

namespace dfslam::eval {
namespace {

Trajectory AtTimes(const std::vector<double>& times) {
  Trajectory t;
  for (double time : times) t.push_back({time, Rigid3d()});
  return t;
}

std::vector<double> Regular(double start, double rate_hz, int n) {
  std::vector<double> times;
  for (int i = 0; i < n; ++i) times.push_back(start + i / rate_hz);
  return times;
}

void ExpectOneToOneWithin(const Association& a, const Trajectory& est, const Trajectory& gt,
                          double max_diff, double offset = 0.0) {
  std::set<int> est_seen, gt_seen;
  for (const PoseMatch& m : a.matches) {
    EXPECT_TRUE(est_seen.insert(m.est_index).second) << "estimate " << m.est_index << " used twice";
    EXPECT_TRUE(gt_seen.insert(m.gt_index).second)
        << "ground truth " << m.gt_index << " used twice";
    EXPECT_LE(std::abs(gt[m.gt_index].timestamp - est[m.est_index].timestamp - offset), max_diff);
  }
  for (size_t k = 1; k < a.matches.size(); ++k) {
    EXPECT_LT(est[a.matches[k - 1].est_index].timestamp, est[a.matches[k].est_index].timestamp);
  }
}

TEST(AssociationTest, JitteredCameraAgainstFastGroundTruth) {
  // Ground truth at 200 Hz, estimate at 30 Hz with +-4 ms jitter: every estimate has a
  // ground-truth pose within 2.5 ms + jitter, and must get exactly the closest one.
  const Trajectory gt = AtTimes(Regular(100.0, 200.0, 2000));
  Random rng(3);
  std::vector<double> est_times = Regular(100.5, 30.0, 250);
  for (double& t : est_times) t += rng.Uniform(-0.004, 0.004);
  const Trajectory est = AtTimes(est_times);
  const Association a = AssociateByTimestamp(est, gt, AssociationOptions{});
  ASSERT_EQ(a.matches.size(), 250u);
  EXPECT_EQ(a.num_unmatched_estimates, 0);
  EXPECT_EQ(a.num_unmatched_ground_truth, 2000 - 250);
  ExpectOneToOneWithin(a, est, gt, 0.02);
  for (const PoseMatch& m : a.matches) {
    EXPECT_LE(std::abs(gt[m.gt_index].timestamp - est[m.est_index].timestamp), 0.0025 + 1e-9);
  }
}

TEST(AssociationTest, GapInGroundTruthLeavesEstimatesUnmatched) {
  // 20 Hz both; ground truth missing from 2.0 s to 3.0 s (inclusive): 21 estimates unmatched.
  std::vector<double> gt_times;
  for (double t : Regular(0.0, 20.0, 100)) {
    if (t < 2.0 - 1e-9 || t > 3.0 + 1e-9) gt_times.push_back(t);
  }
  const Trajectory gt = AtTimes(gt_times);
  const Trajectory est = AtTimes(Regular(0.003, 20.0, 100));
  const Association a = AssociateByTimestamp(est, gt, AssociationOptions{});
  EXPECT_EQ(a.num_unmatched_estimates, 21);
  EXPECT_EQ(a.matches.size(), 79u);
  EXPECT_EQ(a.num_unmatched_ground_truth, 0);
  ExpectOneToOneWithin(a, est, gt, 0.02);
}

TEST(AssociationTest, MaxDifferenceIsRespectedAndConfigurable) {
  const Trajectory gt = AtTimes({0.0, 1.0, 2.0, 3.0});
  const Trajectory est = AtTimes({0.019, 1.021, 2.0, 3.05});
  AssociationOptions options;
  Association a = AssociateByTimestamp(est, gt, options);
  ASSERT_EQ(a.matches.size(), 2u);
  EXPECT_EQ(a.matches[0].est_index, 0);
  EXPECT_EQ(a.matches[1].est_index, 2);
  EXPECT_EQ(a.num_unmatched_estimates, 2);
  options.max_difference = 0.03;
  a = AssociateByTimestamp(est, gt, options);
  EXPECT_EQ(a.matches.size(), 3u);
  options.max_difference = 0.1;
  a = AssociateByTimestamp(est, gt, options);
  EXPECT_EQ(a.matches.size(), 4u);
  EXPECT_EQ(a.num_unmatched_estimates, 0);
}

TEST(AssociationTest, GreedyGivesTheGroundTruthPoseToTheClosestEstimate) {
  // Both estimates are closest to gt 1.0; the closer one (1.002, |dt| 2 ms) gets it and the
  // other (0.996) falls back to gt 1.012 (|dt| 16 ms), as in TUM's associate.py.
  const Trajectory gt = AtTimes({1.0, 1.012});
  const Trajectory est = AtTimes({0.996, 1.002});
  const Association a = AssociateByTimestamp(est, gt, AssociationOptions{});
  ASSERT_EQ(a.matches.size(), 2u);
  EXPECT_EQ(a.matches[0].est_index, 0);
  EXPECT_EQ(a.matches[0].gt_index, 1);
  EXPECT_EQ(a.matches[1].est_index, 1);
  EXPECT_EQ(a.matches[1].gt_index, 0);
  // With a 10 ms tolerance the fallback is out of reach.
  AssociationOptions tight;
  tight.max_difference = 0.01;
  const Association b = AssociateByTimestamp(est, gt, tight);
  ASSERT_EQ(b.matches.size(), 1u);
  EXPECT_EQ(b.matches[0].est_index, 1);
  EXPECT_EQ(b.num_unmatched_estimates, 1);
}

TEST(AssociationTest, TimeOffsetIsAddedToTheEstimate) {
  // Estimate clock runs 10 s behind the ground truth.
  const Trajectory gt = AtTimes(Regular(10.0, 10.0, 50));
  const Trajectory est = AtTimes(Regular(0.0, 10.0, 50));
  AssociationOptions options;
  EXPECT_TRUE(AssociateByTimestamp(est, gt, options).matches.empty());
  options.time_offset = 10.0;
  const Association a = AssociateByTimestamp(est, gt, options);
  EXPECT_EQ(a.matches.size(), 50u);
  ExpectOneToOneWithin(a, est, gt, 0.02, 10.0);
  for (const PoseMatch& m : a.matches) EXPECT_EQ(m.est_index, m.gt_index);
}

TEST(AssociationTest, OptionsCheck) {
  std::string why;
  AssociationOptions options;
  EXPECT_TRUE(options.Check(&why));
  options.max_difference = 0.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("max_difference"), std::string::npos);
  options.max_difference = 0.02;
  options.time_offset = std::nan("");
  EXPECT_FALSE(options.Check(&why));
}

}  // namespace
}  // namespace dfslam::eval
