// Deterministic mode across Systems in one process (issue 6: "two runs of the same input give
// byte-identical trajectories"). The same rendered tum_handheld prefix runs through a first
// System, then (after a System that tracked other input in between, so that any state kept
// across Systems - caches, OpenCV's global RNG, thread pools, history-dependent containers -
// would show) through a second System, and through that second System again after Reset().
// All three runs must give byte-identical trajectory files (frames and keyframes), bit-equal
// poses and equal map sizes, and the System must leave the caller's images unchanged (the test
// images are a process-wide cache: a write into them made the map-io suite differ between
// --gtest_repeat iterations, 6 vs 9 keyframes).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/system/system.h"
#include "dfslam/util/logging.h"
#include "system_test_support.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using dfslam::testing::TempDir;
using system_testing::HandheldSequence;
using system_testing::OrbVocabularyPath;

constexpr int kCachedFrames = 60;  // the prefix the other System tests render (one cache)

uint64_t InputDigest() { return system_testing::HandheldSequenceDigest(kCachedFrames); }

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Settings of the rendered camera with `features` keypoints per image.
std::string WriteSettings(const TempDir& dir, int features) {
  std::string text = synth::MakeOrbSlamSettings(system_testing::HandheldSpec(1));
  const std::string key = "ORBextractor.nFeatures: 1000";
  const size_t at = text.find(key);
  CHECK(at != std::string::npos);
  text.replace(at, key.size(), "ORBextractor.nFeatures: " + std::to_string(features));
  const std::string path = dir.File("settings_" + std::to_string(features) + ".yaml");
  dfslam::testing::WriteTextFile(path, text);
  return path;
}

struct RunOutput {
  std::string trajectory_file;  // TUM bytes
  std::string keyframe_file;
  Trajectory trajectory;
  SystemStats stats;
};

// Tracks frames `first`, `first + step`, ... (`count` of them; a negative step runs backwards)
// with timestamps 0, 1/30, ... and saves both trajectories. The counters in the stats are this run's.
RunOutput Run(System* slam, SensorType sensor, int first, int step, int count,
              const TempDir& dir, const std::string& name) {
  const auto& frames = HandheldSequence(kCachedFrames).frames;
  const SystemStats before = slam->stats();
  for (int n = 0; n < count; ++n) {
    const synth::SyntheticFrame& f = frames[static_cast<size_t>(first + n * step)];
    const double t = n / 30.0;
    if (sensor == SensorType::kRgbd) {
      slam->TrackRGBD(f.image, f.depth_tum, t);
    } else {
      slam->TrackMonocular(f.image, t);
    }
  }
  RunOutput out;
  out.stats = slam->stats();
  // Counters of this run only (they count since construction, across Reset()).
  out.stats.frames_tracked -= before.frames_tracked;
  out.stats.relocalizations -= before.relocalizations;
  out.stats.loops_detected -= before.loops_detected;
  out.trajectory = slam->FrameTrajectory();
  slam->SaveTrajectory(dir.File(name + ".txt"), TrajectoryFormat::kTum);
  slam->SaveKeyFrameTrajectory(dir.File(name + "_kf.txt"), TrajectoryFormat::kTum);
  out.trajectory_file = ReadBytes(dir.File(name + ".txt"));
  out.keyframe_file = ReadBytes(dir.File(name + "_kf.txt"));
  return out;
}

// Poses bit-equal (the files round to 17 significant digits; this compares the doubles).
bool BitEqual(const Trajectory& a, const Trajectory& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].timestamp != b[i].timestamp) return false;
    const Rigid3d& pa = a[i].world_from_cam;
    const Rigid3d& pb = b[i].world_from_cam;
    if (pa.rotation.coeffs() != pb.rotation.coeffs() || pa.translation != pb.translation) {
      return false;
    }
  }
  return true;
}

void ExpectSame(const RunOutput& a, const RunOutput& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.trajectory_file, b.trajectory_file);
  EXPECT_EQ(a.keyframe_file, b.keyframe_file);
  EXPECT_TRUE(BitEqual(a.trajectory, b.trajectory));
  EXPECT_EQ(a.stats.frames_tracked, b.stats.frames_tracked);
  EXPECT_EQ(a.stats.num_keyframes, b.stats.num_keyframes);
  EXPECT_EQ(a.stats.num_map_points, b.stats.num_map_points);
  EXPECT_EQ(a.stats.relocalizations, b.stats.relocalizations);
  EXPECT_EQ(a.stats.loops_detected, b.stats.loops_detected);
}

struct Case {
  SensorType sensor = SensorType::kRgbd;
  DescriptorType descriptor = DescriptorType::kOrb;
  int features = 1000;
  int frames = 40;
  int disturbing_frames = 30;  // the System in between: frames backwards from the last cached
};

// System 1, a disturbing System on other input, System 2, and System 2 again after Reset().
void CheckAcrossSystems(const Case& c, const std::string& vocabulary, const std::string& model,
                        RunOutput* first) {
  TempDir dir;
  SystemOptions options;
  options.settings_path = WriteSettings(dir, c.features);
  options.vocabulary_path = vocabulary;
  options.sensor = c.sensor;
  options.descriptor = c.descriptor;
  options.descriptor_model = model;
  options.deterministic = true;
  const uint64_t digest = InputDigest();
  RunOutput a, b, after_reset;
  {
    System slam(options);
    a = Run(&slam, c.sensor, 0, 1, c.frames, dir, "a");
  }
  if (c.disturbing_frames > 0) {
    System other(options);
    Run(&other, c.sensor, kCachedFrames - 1, -1, c.disturbing_frames, dir, "other");
  }
  {
    System slam(options);
    b = Run(&slam, c.sensor, 0, 1, c.frames, dir, "b");
    slam.Reset();
    after_reset = Run(&slam, c.sensor, 0, 1, c.frames, dir, "c");
  }
  EXPECT_EQ(InputDigest(), digest) << "a System wrote into the caller's images";
  ExpectSame(a, b, "second System");
  ExpectSame(a, after_reset, "after Reset()");
  std::printf("%s %s, %d frames: %d tracked, %d keyframes, %d points (three runs identical: %s)\n",
              c.descriptor == DescriptorType::kOrb ? "ORB" : "TFeat",
              c.sensor == SensorType::kRgbd ? "RGB-D" : "monocular", c.frames,
              a.stats.frames_tracked, a.stats.num_keyframes, a.stats.num_map_points,
              a.trajectory_file == b.trajectory_file &&
                      a.trajectory_file == after_reset.trajectory_file
                  ? "yes"
                  : "NO");
  *first = a;
}

TEST(SystemDeterminismTest, OrbRgbdIsIdenticalAcrossSystemsAndAfterReset) {
  Case c;
  RunOutput a;
  CheckAcrossSystems(c, OrbVocabularyPath(), "", &a);
  // The runs compared did real work: every frame tracked, mapping made keyframes and points.
  EXPECT_EQ(a.stats.frames_tracked, c.frames);
  EXPECT_GE(a.stats.num_keyframes, 3);
  EXPECT_GE(a.stats.num_map_points, 500);
}

TEST(SystemDeterminismTest, OrbMonocularIsIdenticalAcrossSystemsAndAfterReset) {
  Case c;
  c.sensor = SensorType::kMonocular;
  RunOutput a;
  CheckAcrossSystems(c, OrbVocabularyPath(), "", &a);
  // Monocular initialises after a few frames (two-view RANSAC, seeded) and then tracks.
  EXPECT_GE(a.stats.frames_tracked, c.frames / 2);
  EXPECT_GE(a.stats.num_keyframes, 2);
}

TEST(SystemDeterminismTest, TFeatRgbdIsIdenticalAcrossSystemsAndAfterReset) {
  const std::string vocabulary = dfslam::testing::SourceDir() + "/Vocabulary/tfeat.dfvoc";
  if (!std::ifstream(vocabulary).good()) GTEST_SKIP() << "no shipped TFeat vocabulary";
  Case c;
  c.descriptor = DescriptorType::kTFeat;
  c.features = 600;
  c.frames = 30;  // TFeat extraction is ~4x ORB's
  c.disturbing_frames = 8;
  RunOutput a;
  CheckAcrossSystems(c, vocabulary, dfslam::testing::SourceDir() + "/models/tfeat.onnx", &a);
  EXPECT_EQ(a.stats.frames_tracked, c.frames);
  EXPECT_GE(a.stats.num_keyframes, 2);
  EXPECT_GE(a.stats.num_map_points, 300);
}

}  // namespace
}  // namespace dfslam
