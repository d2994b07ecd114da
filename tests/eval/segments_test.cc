// Per-map segments: each map of a multi-map run aligned on its own, the pooled ATE and the
// coverage shares, on exactly constructed trajectories.
#include "dfslam/eval/segments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "dfslam/util/error.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

// A run of 600 frames of the loop that lost tracking for good at frame 300 (frames 300..319 have
// no pose) and went on in a new map with its own frame and scale. Map 0: frames 0..299 seen
// through `map0_from_gt`; map 4: frames 320..597 through `map4_from_gt`; map 9: a short-lived
// map of frames 598 and 599. `scale0` and `scale4` are the maps' scales (est per gt metre).
struct TwoMapRun {
  Trajectory gt = testing::LoopTrajectory(600);
  Sim3d map0_from_gt;
  Sim3d map4_from_gt;
  Trajectory estimate;
  std::vector<int> map_ids;

  explicit TwoMapRun(double scale0 = 0.5, double scale4 = 2.0)
      : map0_from_gt(scale0, Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d(1, 2, 0)),
        map4_from_gt(scale4, Eigen::Quaterniond(Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitY())),
                     Eigen::Vector3d(-3, 0, 5)) {
    const Trajectory in_map0 = testing::InOtherWorld(gt, map0_from_gt);
    const Trajectory in_map4 = testing::InOtherWorld(gt, map4_from_gt);
    for (int i = 0; i < 600; ++i) {
      if (i >= 300 && i < 320) continue;
      estimate.push_back(i < 300 ? in_map0[i] : in_map4[i]);
      map_ids.push_back(i < 300 ? 0 : i < 598 ? 4 : 9);
    }
  }
};

AteOptions Sim3Options() {
  AteOptions options;
  options.alignment = AlignmentType::kSim3;
  return options;
}

TEST(SegmentsTest, EachMapAlignedAloneHasZeroErrorWhileOneAlignmentDoesNot) {
  const TwoMapRun run;
  const AteResult single = ComputeAte(run.gt, run.estimate, Sim3Options());
  EXPECT_GT(single.errors.rmse, 0.5);  // one Sim3 cannot fit two maps

  const SegmentedAteResult result =
      ComputeSegmentedAte(run.gt, run.estimate, run.map_ids, single.association, Sim3Options());
  ASSERT_EQ(result.segments.size(), 3u);
  const SegmentResult& map0 = result.segments[0];
  const SegmentResult& map4 = result.segments[1];
  EXPECT_EQ(map0.map_id, 0);
  EXPECT_EQ(map4.map_id, 4);
  EXPECT_EQ(map0.num_poses, 300);
  EXPECT_EQ(map0.num_matched, 300);
  EXPECT_EQ(map4.num_poses, 278);
  EXPECT_EQ(map4.num_matched, 278);
  EXPECT_TRUE(map0.evaluated);
  EXPECT_TRUE(map4.evaluated);
  EXPECT_LT(map0.errors.rmse, 1e-9);
  EXPECT_LT(map0.errors.max, 1e-9);
  EXPECT_LT(map4.errors.rmse, 1e-9);
  // Each map's alignment is the inverse of how it sees the ground truth.
  EXPECT_NEAR(map0.gt_world_from_est_world.scale, 2.0, 1e-9);
  EXPECT_NEAR(map4.gt_world_from_est_world.scale, 0.5, 1e-9);
  EXPECT_LT((map4.gt_world_from_est_world.ToMatrix() - run.map4_from_gt.Inverse().ToMatrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  EXPECT_DOUBLE_EQ(map0.share_of_matched, 300.0 / 580.0);
  EXPECT_DOUBLE_EQ(map4.share_of_matched, 278.0 / 580.0);
  ASSERT_TRUE(map0.scale_drift.has_value());
  EXPECT_NEAR(map0.scale_drift->percent_per_100m, 0.0, 1e-6);

  // The two-pose map is listed, not aligned, and left out of the pooled ATE.
  const SegmentResult& map9 = result.segments[2];
  EXPECT_EQ(map9.map_id, 9);
  EXPECT_EQ(map9.num_matched, 2);
  EXPECT_FALSE(map9.evaluated);
  EXPECT_EQ(map9.reason, "2 matched pose(s), need 3; left out of the pooled ATE");
  EXPECT_TRUE(std::isnan(map9.errors.rmse));
  EXPECT_FALSE(map9.scale_drift.has_value());

  EXPECT_EQ(result.num_evaluated, 2);
  EXPECT_EQ(result.num_pooled, 578);
  EXPECT_EQ(result.pooled.count, 578);
  EXPECT_LT(result.pooled.rmse, 1e-9);
  ASSERT_EQ(result.per_pose.size(), 578u);
  EXPECT_EQ(result.per_pose.front().est_index, 0);
  EXPECT_EQ(result.per_pose.back().est_index, 577);
  // 580 estimated frames; the ground truth has 600 frames within the estimate's time span.
  EXPECT_EQ(result.num_estimated, 580);
  EXPECT_EQ(result.num_ground_truth_in_span, 600);
  EXPECT_DOUBLE_EQ(result.coverage_of_estimated, 578.0 / 580.0);
  EXPECT_DOUBLE_EQ(result.coverage_of_ground_truth, 578.0 / 600.0);
  // The per-map aligned estimate lies on the ground truth.
  EXPECT_LT((result.aligned_estimate[400].world_from_cam.translation -
             run.gt[420].world_from_cam.translation)
                .norm(),
            1e-9);
}

TEST(SegmentsTest, Se3AlignsEveryMapWithoutScale) {
  const TwoMapRun run(1.0, 1.0);
  AteOptions options;  // SE3
  const AteResult single = ComputeAte(run.gt, run.estimate, options);
  const SegmentedAteResult result =
      ComputeSegmentedAte(run.gt, run.estimate, run.map_ids, single.association, options);
  EXPECT_GT(single.errors.rmse, 0.5);
  EXPECT_LT(result.pooled.rmse, 1e-9);
  EXPECT_EQ(result.segments[0].gt_world_from_est_world.scale, 1.0);
  EXPECT_FALSE(result.segments[0].scale_drift.has_value());
}

TEST(SegmentsTest, MapIdsMustMatchTheEstimate) {
  const TwoMapRun run;
  const AteResult single = ComputeAte(run.gt, run.estimate, Sim3Options());
  std::vector<int> short_ids(run.map_ids.begin(), run.map_ids.end() - 1);
  EXPECT_THROW(
      ComputeSegmentedAte(run.gt, run.estimate, short_ids, single.association, Sim3Options()),
      InvalidArgument);
  std::vector<int> negative = run.map_ids;
  negative[5] = -1;
  EXPECT_THROW(
      ComputeSegmentedAte(run.gt, run.estimate, negative, single.association, Sim3Options()),
      InvalidArgument);
}

TEST(SegmentsTest, ReportKeepsTheSingleAlignmentAndAddsSegments) {
  const TwoMapRun run;
  EvaluationOptions options;
  options.alignment = AlignmentType::kSim3;
  LabeledTrajectory with_ids{"mono", "mono.txt", run.estimate, run.map_ids, "mono_maps.txt"};
  const EvaluationReport report = EvaluateTrajectories(run.gt, {with_ids}, options, "gt.txt");
  const EvaluationResult& r = report.results[0];
  ASSERT_TRUE(r.segments.has_value());
  EXPECT_GT(r.ate.errors.rmse, 0.5);  // the ordinary ATE is still the single alignment
  EXPECT_LT(r.segments->pooled.rmse, 1e-9);
  EXPECT_EQ(r.map_ids_path, "mono_maps.txt");

  const std::string json = FormatReportJson(report);
  EXPECT_NE(json.find("\"segments\": {\n        \"map_ids_path\": \"mono_maps.txt\",\n"
                      "        \"maps\": 3,\n        \"aligned_maps\": 2,\n"
                      "        \"pooled_poses\": 578,"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"map_id\": 9,\n            \"poses\": 2,\n            \"matched\": 2,"),
            std::string::npos);
  EXPECT_NE(json.find("\"aligned\": false,\n            \"reason\": \"2 matched pose(s)"),
            std::string::npos);
  const std::string table = FormatReportTable(report);
  EXPECT_NE(table.find("maps of mono (mono_maps.txt): 3 maps, 2 aligned separately\n"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("poses in aligned maps: 578 = 99.7% of 580 estimated poses, 96.3% of 600 "
                       "ground-truth poses in the estimate's time span\n"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("map 9: 2 matched pose(s), need 3; left out of the pooled ATE\n"),
            std::string::npos);

  // Without map ids the report has no segments at all.
  const EvaluationReport plain =
      EvaluateTrajectories(run.gt, {{"mono", "mono.txt", run.estimate}}, options, "gt.txt");
  EXPECT_FALSE(plain.results[0].segments.has_value());
  EXPECT_EQ(FormatReportJson(plain).find("segments"), std::string::npos);
  EXPECT_EQ(FormatReportTable(plain).find("maps of"), std::string::npos);
}

}  // namespace
}  // namespace dfslam::eval
