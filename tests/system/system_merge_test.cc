// Map merge of the multi-map store in a whole System run (issue 15) on a rendered sequence: the
// suite's tum_loop room and ellipse (closing at 60% of the sequence, as the loop-closing test),
// deterministic, loop closing on, every 2nd frame. The lens is covered (black frames) for
// kBlackFrom..kBlackTo while the camera moves on to a part of the ellipse the first map never saw:
// relocalization fails there, so after Tracking.lostSecondsBeforeNewMap a second map starts. When
// the ellipse comes back to its start, place recognition finds a keyframe of the first map and
// the loop closer merges the second map into it (Sim3 monocular, SE3 RGB-D). The run ends with one
// active map holding every pose, nearly every frame after the black stretch tracked, and a small ATE
// under one alignment of the whole trajectory (Sim3 for monocular, SE3 for RGB-D). Monocular and
// RGB-D. The new monocular map only survives because the keyframe policy counts the keyframes of
// the active map, not of every map (a 2-keyframe map beside an 18-keyframe one never made a
// third keyframe: its reference-point count needed 3 observations).
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "dfslam/system/system.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

constexpr int kStep = 2;
constexpr int kBlackFrom = 60;  // frames kBlackFrom .. kBlackTo - 1 are black (3 s at 30 Hz)
constexpr int kBlackTo = 150;

struct MergeRun {
  SystemStats stats;
  double ate = 0.0;                 // SE3-aligned ATE of the final trajectory (m)
  int tracked_after_black = 0;      // frames from kBlackTo on with a pose
  int frames_after_black = 0;
  std::set<int> final_map_ids;      // map ids of the trajectory's poses at the end
};

MergeRun RunLoop(bool black, SensorType sensor) {
  synth::SequenceSpec spec = synth::GetSuiteSequence("tum_loop");
  spec.motion.loop_fraction = 0.6;
  const synth::SyntheticSequence sequence(spec);
  dfslam::testing::TempDir dir;
  const std::string settings = dir.File("tum_loop.yaml");
  dfslam::testing::WriteTextFile(settings, synth::MakeOrbSlamSettings(spec));
  SystemOptions options;
  options.settings_path = settings;
  options.vocabulary_path = dfslam::testing::SourceDir() + "/Vocabulary/orb.dfvoc";
  options.descriptor = DescriptorType::kOrb;
  options.sensor = sensor;
  options.deterministic = true;
  options.loop_closing = true;
  System system(options);
  MergeRun run;
  for (int i = 0; i < spec.num_frames; i += kStep) {
    const synth::SyntheticFrame frame = sequence.RenderFrame(i);
    const bool covered = black && i >= kBlackFrom && i < kBlackTo;
    const cv::Mat image =
        covered ? cv::Mat(frame.image.size(), frame.image.type(), cv::Scalar::all(0)) : frame.image;
    const cv::Mat depth = covered ? cv::Mat(frame.depth_tum.size(), frame.depth_tum.type(),
                                            cv::Scalar(0))
                                  : frame.depth_tum;
    const std::optional<Rigid3d> pose =
        sensor == SensorType::kRgbd ? system.TrackRGBD(image, depth, frame.timestamp)
                                    : system.TrackMonocular(image, frame.timestamp);
    if (covered) continue;
    if (i >= kBlackTo) {
      ++run.frames_after_black;
      if (pose) ++run.tracked_after_black;
    }
  }
  system.Shutdown();
  run.stats = system.stats();
  for (int id : system.FrameTrajectoryMapIds()) run.final_map_ids.insert(id);
  eval::AteOptions ate;
  ate.alignment =
      sensor == SensorType::kRgbd ? eval::AlignmentType::kSE3 : eval::AlignmentType::kSim3;
  ate.association.max_difference = 0.005;
  run.ate = eval::ComputeAte(sequence.GroundTruth(), system.FrameTrajectory(), ate).errors.rmse;
  std::printf("MAP_MERGE black %d: maps created %d, merges %d, active map %d, loops closed %d, "
              "keyframes %d, tracked after the black stretch %d / %d, final map ids %zu, "
              "ATE %.4f m\n",
              black ? 1 : 0, run.stats.maps_created, run.stats.map_merges, run.stats.active_map,
              run.stats.loops_closed, run.stats.num_keyframes, run.tracked_after_black,
              run.frames_after_black, run.final_map_ids.size(), run.ate);
  return run;
}

class SystemMapMerge : public ::testing::TestWithParam<SensorType> {};

// Measured (deterministic, this commit): without the black stretch one map, ATE 0.0049 m
// (monocular, Sim3) / 0.0043 m (RGB-D); with it two maps, one merge (monocular scale 1.04),
// ATE 0.0043 / 0.0063 m, 148 / 150 and 150 / 150 frames tracked after it.
TEST_P(SystemMapMerge, CoveredLensStartsANewMapThatIsMergedBackAtTheLoop) {
  const MergeRun run = RunLoop(/*black=*/true, GetParam());
  EXPECT_EQ(run.stats.maps_created, 2) << "the black stretch must start a second map";
  EXPECT_EQ(run.stats.map_merges, 1) << "the loop back to the start must merge the maps";
  EXPECT_EQ(run.stats.active_map, 0) << "the merged map keeps the first map's id";
  EXPECT_EQ(run.final_map_ids, std::set<int>{0}) << "after the merge every pose is in one map";
  EXPECT_GE(run.stats.loops_closed, 1);
  EXPECT_GE(run.tracked_after_black, run.frames_after_black - 6);
  EXPECT_LT(run.ate, 0.015) << "one alignment of the merged trajectory";
}

INSTANTIATE_TEST_SUITE_P(Sensors, SystemMapMerge,
                         ::testing::Values(SensorType::kMonocular, SensorType::kRgbd),
                         [](const ::testing::TestParamInfo<SensorType>& info) {
                           return info.param == SensorType::kMonocular ? "Monocular" : "Rgbd";
                         });

}  // namespace
}  // namespace dfslam
