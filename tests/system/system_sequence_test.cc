// System end to end on a rendered RGB-D sequence (tum_handheld, first 60 frames, in memory):
// tracking rate, trajectory semantics, accuracy against the exact ground truth, and
// reproducibility of the deterministic mode.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/system/system.h"
#include "system_test_support.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using dfslam::testing::TempDir;
using system_testing::HandheldSequence;
using system_testing::OrbVocabularyPath;
using system_testing::WriteTumSettings;

constexpr int kFrames = 60;

struct RunResult {
  SystemStats stats;
  Trajectory trajectory;
  std::string file;  // bytes of the saved TUM trajectory
  int poses_returned = 0;
  double max_returned_vs_saved = 0.0;  // |returned - saved| position (m), same frame
};

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int DataLines(const std::string& text) {
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') ++n;
  }
  return n;
}

RunResult RunRgbd(bool deterministic, const TempDir& dir, const std::string& name) {
  const std::string settings = dir.File("settings.yaml");
  WriteTumSettings(settings);
  SystemOptions options;
  options.settings_path = settings;
  options.vocabulary_path = OrbVocabularyPath();
  options.sensor = SensorType::kRgbd;
  options.deterministic = deterministic;

  RunResult result;
  System slam(options);
  std::vector<std::pair<double, Rigid3d>> returned;
  for (const synth::SyntheticFrame& frame : HandheldSequence(kFrames).frames) {
    const std::optional<Rigid3d> cam_from_world =
        slam.TrackRGBD(frame.image, frame.depth_tum, frame.timestamp);
    if (cam_from_world) returned.emplace_back(frame.timestamp, *cam_from_world);
  }
  slam.Shutdown();
  result.stats = slam.stats();
  result.trajectory = slam.FrameTrajectory();
  const std::string path = dir.File(name);
  slam.SaveTrajectory(path, TrajectoryFormat::kTum, /*overwrite=*/false);
  result.file = ReadBytes(path);
  result.poses_returned = static_cast<int>(returned.size());
  // With the map refined after the fact the saved poses move a little from what Track*
  // returned; they must still describe the same frames.
  for (const auto& [t, cam_from_world] : returned) {
    for (const TimedPose& pose : result.trajectory) {
      if (pose.timestamp != t) continue;
      const double d =
          (pose.world_from_cam.translation - cam_from_world.Inverse().translation).norm();
      result.max_returned_vs_saved = std::max(result.max_returned_vs_saved, d);
    }
  }
  return result;
}

eval::AteResult Ate(const Trajectory& estimate) {
  eval::AteOptions options;
  options.alignment = eval::AlignmentType::kSE3;
  options.association.max_difference = 0.005;
  return eval::ComputeAte(HandheldSequence(kFrames).ground_truth, estimate, options);
}

TEST(SystemSequenceTest, DeterministicRgbdTracksAccuratelyAndReproducibly) {
  TempDir dir;
  const RunResult a = RunRgbd(/*deterministic=*/true, dir, "a.txt");
  const RunResult b = RunRgbd(/*deterministic=*/true, dir, "b.txt");

  EXPECT_EQ(a.stats.frames, kFrames);
  EXPECT_GE(a.stats.frames_tracked, 0.95 * kFrames);
  EXPECT_EQ(a.stats.frames_lost, 0);
  EXPECT_EQ(a.stats.num_resets, 0);
  EXPECT_GE(a.stats.num_keyframes, 2);
  EXPECT_GE(a.stats.num_map_points, 300);
  EXPECT_EQ(a.stats.tracking_ms.count, static_cast<size_t>(kFrames));
  EXPECT_GT(a.stats.extraction_ms.median, 0.0);
  EXPECT_LT(a.stats.extraction_ms.median, a.stats.tracking_ms.median);
  // One saved pose per tracked frame, and Track* returned a pose for exactly those frames.
  EXPECT_EQ(static_cast<int>(a.trajectory.size()), a.stats.frames_tracked);
  EXPECT_EQ(DataLines(a.file), a.stats.frames_tracked);
  EXPECT_EQ(a.poses_returned, a.stats.frames_tracked);
  EXPECT_LT(a.max_returned_vs_saved, 0.02);

  // Byte-identical trajectories from two deterministic runs.
  EXPECT_EQ(a.file, b.file);
  EXPECT_EQ(a.stats.num_keyframes, b.stats.num_keyframes);
  EXPECT_EQ(a.stats.num_map_points, b.stats.num_map_points);

  const eval::AteResult ate = Ate(a.trajectory);
  EXPECT_EQ(ate.num_matched, a.stats.frames_tracked);
  EXPECT_LT(ate.errors.rmse, 0.02) << "ATE rmse (m)";
  EXPECT_LT(ate.errors.max, 0.05) << "ATE max (m)";
  RecordProperty("ate_rmse_mm", std::to_string(1e3 * ate.errors.rmse));
  std::printf("deterministic RGB-D: %d/%d tracked, %d keyframes, %d points, ATE rmse %.2f mm "
              "max %.2f mm, tracking %.1f ms median (extraction %.1f ms)\n",
              a.stats.frames_tracked, a.stats.frames, a.stats.num_keyframes,
              a.stats.num_map_points, 1e3 * ate.errors.rmse, 1e3 * ate.errors.max,
              a.stats.tracking_ms.median, a.stats.extraction_ms.median);
}

TEST(SystemSequenceTest, ThreadedRgbdTracks) {
  TempDir dir;
  const RunResult r = RunRgbd(/*deterministic=*/false, dir, "threaded.txt");
  EXPECT_EQ(r.stats.frames, kFrames);
  EXPECT_GE(r.stats.frames_tracked, 0.95 * kFrames);
  EXPECT_EQ(static_cast<int>(r.trajectory.size()), r.stats.frames_tracked);
  EXPECT_EQ(DataLines(r.file), r.stats.frames_tracked);
  const eval::AteResult ate = Ate(r.trajectory);
  EXPECT_LT(ate.errors.rmse, 0.03) << "ATE rmse (m)";
  std::printf("threaded RGB-D: %d/%d tracked, %d keyframes, ATE rmse %.2f mm\n",
              r.stats.frames_tracked, r.stats.frames, r.stats.num_keyframes,
              1e3 * ate.errors.rmse);
}

}  // namespace
}  // namespace dfslam
