// System end to end on a rendered sequence (tum_handheld, first 60 frames, rendered once in
// memory with a right camera): RGB-D (deterministic and threaded) and stereo; tracking rate,
// trajectory semantics, accuracy against the exact ground truth, and reproducibility of the
// deterministic mode.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/system/system.h"
#include "dfslam/vocabulary/vocabulary.h"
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
  int keyframe_poses = 0;              // KeyFrameTrajectory() size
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

RunResult RunSystem(SensorType sensor, bool deterministic, const TempDir& dir,
                    const std::string& name, int num_frames = kFrames) {
  const std::string settings = dir.File(name + ".yaml");
  WriteTumSettings(settings, "", /*stereo=*/sensor == SensorType::kStereo);
  SystemOptions options;
  options.settings_path = settings;
  options.vocabulary_path = OrbVocabularyPath();
  options.sensor = sensor;
  options.deterministic = deterministic;

  RunResult result;
  System slam(options);
  std::vector<std::pair<double, Rigid3d>> returned;
  const std::vector<synth::SyntheticFrame>& frames = HandheldSequence(kFrames).frames;
  for (int i = 0; i < num_frames; ++i) {
    const synth::SyntheticFrame& frame = frames[i];
    std::optional<Rigid3d> cam_from_world;
    switch (sensor) {
      case SensorType::kRgbd:
        cam_from_world = slam.TrackRGBD(frame.image, frame.depth_tum, frame.timestamp);
        break;
      case SensorType::kStereo:
        cam_from_world = slam.TrackStereo(frame.image, frame.right_image, frame.timestamp);
        break;
      case SensorType::kMonocular:
        cam_from_world = slam.TrackMonocular(frame.image, frame.timestamp);
        break;
    }
    if (cam_from_world) returned.emplace_back(frame.timestamp, *cam_from_world);
  }
  slam.Shutdown();
  result.stats = slam.stats();
  result.trajectory = slam.FrameTrajectory();
  result.keyframe_poses = static_cast<int>(slam.KeyFrameTrajectory().size());
  const std::string path = dir.File(name + ".txt");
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

eval::AteResult Ate(const Trajectory& estimate,
                    eval::AlignmentType alignment = eval::AlignmentType::kSE3) {
  eval::AteOptions options;
  options.alignment = alignment;
  options.association.max_difference = 0.005;
  return eval::ComputeAte(HandheldSequence(kFrames).ground_truth, estimate, options);
}

TEST(SystemSequenceTest, DeterministicRgbdTracksAccuratelyAndReproducibly) {
  TempDir dir;
  const RunResult a = RunSystem(SensorType::kRgbd, /*deterministic=*/true, dir, "a");
  const RunResult b = RunSystem(SensorType::kRgbd, /*deterministic=*/true, dir, "b");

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
  EXPECT_EQ(a.keyframe_poses, a.stats.num_keyframes);
  EXPECT_LT(a.max_returned_vs_saved, 0.02);

  // Keyframe flow (docs/system.md): inline local mapping is idle before every frame, so nothing
  // is refused, waited for or dropped; the mapper processed the initial keyframe plus every
  // inserted one, and the map holds those it did not cull.
  EXPECT_EQ(a.stats.keyframes_refused_busy, 0);
  EXPECT_EQ(a.stats.keyframes_after_wait, 0);
  EXPECT_EQ(a.stats.tracker_wait_seconds, 0.0);
  EXPECT_EQ(a.stats.keyframes_dropped, 0);
  EXPECT_EQ(a.stats.local_ba_interrupted, 0);
  EXPECT_EQ(a.stats.keyframes_processed, a.stats.keyframes_inserted + 1);
  EXPECT_EQ(a.stats.num_keyframes, a.stats.keyframes_processed - a.stats.keyframes_culled);
  EXPECT_GE(a.stats.local_ba_runs, a.stats.keyframes_processed - 3);
  EXPECT_EQ(a.stats.keyframes_inserted, b.stats.keyframes_inserted);

  // Byte-identical trajectories from two deterministic runs.
  EXPECT_EQ(a.file, b.file);
  EXPECT_EQ(a.stats.num_keyframes, b.stats.num_keyframes);
  EXPECT_EQ(a.stats.num_map_points, b.stats.num_map_points);

  const eval::AteResult ate = Ate(a.trajectory);
  EXPECT_EQ(ate.num_matched, a.stats.frames_tracked);
  // Measured 2.7 mm / 6.1 mm (docs/system.md); about three times that as the bound.
  EXPECT_LT(ate.errors.rmse, 0.008) << "ATE rmse (m)";
  EXPECT_LT(ate.errors.max, 0.02) << "ATE max (m)";
  std::printf(
      "deterministic RGB-D: %d/%d tracked, %d keyframes, %d points, ATE rmse %.2f mm "
      "max %.2f mm, tracking %.1f ms median (extraction %.1f ms), saved vs returned <= %.2f mm\n",
      a.stats.frames_tracked, a.stats.frames, a.stats.num_keyframes, a.stats.num_map_points,
      1e3 * ate.errors.rmse, 1e3 * ate.errors.max, a.stats.tracking_ms.median,
      a.stats.extraction_ms.median, 1e3 * a.max_returned_vs_saved);
}

TEST(SystemSequenceTest, ThreadedRgbdTracks) {
  TempDir dir;
  const RunResult r = RunSystem(SensorType::kRgbd, /*deterministic=*/false, dir, "threaded");
  EXPECT_EQ(r.stats.frames, kFrames);
  EXPECT_GE(r.stats.frames_tracked, 0.95 * kFrames);
  EXPECT_EQ(static_cast<int>(r.trajectory.size()), r.stats.frames_tracked);
  EXPECT_EQ(DataLines(r.file), r.stats.frames_tracked);
  // Every keyframe handed over was processed or dropped by the end (Shutdown drains the
  // queue); the default Tracking.busyMapperWaitMs 0 never waits.
  EXPECT_EQ(r.stats.keyframes_processed + r.stats.keyframes_dropped,
            r.stats.keyframes_inserted + 1);
  EXPECT_EQ(r.stats.tracker_wait_seconds, 0.0);
  EXPECT_EQ(r.stats.keyframes_after_wait, 0);
  const eval::AteResult ate = Ate(r.trajectory);
  EXPECT_LT(ate.errors.rmse, 0.01) << "ATE rmse (m)";
  std::printf("threaded RGB-D: %d/%d tracked, %d keyframes, ATE rmse %.2f mm\n",
              r.stats.frames_tracked, r.stats.frames, r.stats.num_keyframes, 1e3 * ate.errors.rmse);
}

TEST(SystemSequenceTest, ThreadedResetDropsTheMapAndReinitialises) {
  TempDir dir;
  WriteTumSettings(dir.File("settings.yaml"));
  SystemOptions options;
  options.settings_path = dir.File("settings.yaml");
  options.vocabulary_path = OrbVocabularyPath();
  options.sensor = SensorType::kRgbd;
  options.deterministic = false;
  System slam(options);
  const auto& frames = HandheldSequence(kFrames).frames;
  for (int i = 0; i < 10; ++i) {
    slam.TrackRGBD(frames[i].image, frames[i].depth_tum, frames[i].timestamp);
  }
  ASSERT_EQ(slam.state(), TrackingState::kOk);
  ASSERT_GE(slam.stats().num_keyframes, 1);
  slam.Reset();  // threaded: waits for the local-mapping thread to drop its queue
  EXPECT_EQ(slam.state(), TrackingState::kNoImagesYet);
  EXPECT_EQ(slam.stats().num_keyframes, 0);
  EXPECT_EQ(slam.stats().num_map_points, 0);
  EXPECT_TRUE(slam.FrameTrajectory().empty());
  EXPECT_TRUE(slam.KeyFrameTrajectory().empty());
  // After a reset the timestamps may start over; the map is rebuilt from the next frame.
  for (int i = 0; i < 10; ++i) {
    slam.TrackRGBD(frames[i + 20].image, frames[i + 20].depth_tum, frames[i].timestamp);
  }
  slam.Shutdown();
  const SystemStats stats = slam.stats();
  EXPECT_EQ(stats.frames, 20);
  EXPECT_EQ(stats.num_resets, 1);
  EXPECT_GE(stats.frames_tracked, 19);
  const Trajectory trajectory = slam.FrameTrajectory();
  EXPECT_GE(trajectory.size(), 9u);  // only frames after the reset
  EXPECT_LE(trajectory.size(), 10u);
  // The new map's world frame is the first post-reset camera.
  EXPECT_LT(trajectory.front().world_from_cam.translation.norm(), 1e-9);
}

TEST(SystemSequenceTest, DeterministicStereoTracksAccuratelyAndReproducibly) {
  // The settings carry an (identity) LEFT/RIGHT block, so the pair goes through the rectifier,
  // then the two extractors, the pyramids and ComputeStereoMatches.
  TempDir dir;
  const RunResult a = RunSystem(SensorType::kStereo, /*deterministic=*/true, dir, "stereo_a");
  const RunResult b = RunSystem(SensorType::kStereo, /*deterministic=*/true, dir, "stereo_b");
  EXPECT_EQ(a.stats.frames, kFrames);
  EXPECT_GE(a.stats.frames_tracked, 0.95 * kFrames);
  EXPECT_EQ(a.stats.num_resets, 0);
  EXPECT_GE(a.stats.num_map_points, 300);  // stereo depth reached the map
  EXPECT_EQ(static_cast<int>(a.trajectory.size()), a.stats.frames_tracked);
  EXPECT_EQ(DataLines(a.file), a.stats.frames_tracked);
  EXPECT_EQ(a.file, b.file);
  const eval::AteResult ate = Ate(a.trajectory);
  EXPECT_LT(ate.errors.rmse, 0.008) << "ATE rmse (m)";
  EXPECT_LT(ate.errors.max, 0.02) << "ATE max (m)";
  std::printf(
      "deterministic stereo: %d/%d tracked, %d keyframes, %d points, ATE rmse %.2f mm "
      "max %.2f mm, tracking %.1f ms median (extraction %.1f ms)\n",
      a.stats.frames_tracked, a.stats.frames, a.stats.num_keyframes, a.stats.num_map_points,
      1e3 * ate.errors.rmse, 1e3 * ate.errors.max, a.stats.tracking_ms.median,
      a.stats.extraction_ms.median);
}

TEST(SystemSequenceTest, ThreadedStereoTracks) {
  // Threaded mode extracts the right image on a second thread.
  constexpr int kStereoFrames = 15;
  TempDir dir;
  const RunResult r =
      RunSystem(SensorType::kStereo, /*deterministic=*/false, dir, "stereo", kStereoFrames);
  EXPECT_EQ(r.stats.frames, kStereoFrames);
  EXPECT_EQ(r.stats.frames_tracked, kStereoFrames);
  EXPECT_EQ(static_cast<int>(r.trajectory.size()), r.stats.frames_tracked);
  EXPECT_LT(Ate(r.trajectory).errors.rmse, 0.008) << "ATE rmse (m)";
}

TEST(SystemSequenceTest, TFeatRgbdTracks) {
  // The descriptor override switches extractor, vocabulary type and thresholds together. A small
  // TFeat vocabulary (k = 10, L = 3) is trained here on a few frames so the test does not depend
  // on a shipped TFeat vocabulary. TFeat extraction is slow (~250 ms per 1000 keypoints here), so
  // 700 features and 36 frames: more than Camera.fps frames, so at least one keyframe after the
  // first is made and mapped with float descriptors.
  constexpr int kTFeatFrames = 36;
  constexpr int kTFeatFeatures = 700;
  const std::string model = dfslam::testing::SourceDir() + "/models/tfeat.onnx";
  const auto& frames = HandheldSequence(kFrames).frames;
  FeatureExtractorOptions extractor_options;
  extractor_options.descriptor = DescriptorType::kTFeat;
  extractor_options.tfeat.model_path = model;
  extractor_options.detector.num_features = kTFeatFeatures;
  auto extractor = FeatureExtractor::Create(extractor_options);
  std::vector<Descriptors> training;
  for (int i = 0; i < kTFeatFrames; i += 12) {
    cv::Mat gray;
    cv::cvtColor(frames[i].image, gray, cv::COLOR_RGB2GRAY);
    training.push_back(extractor->Extract(gray).descriptors);
  }
  VocabularyTrainingOptions training_options;
  training_options.branching = 10;
  training_options.depth = 3;
  training_options.num_threads = 1;
  TempDir dir;
  Vocabulary::Train(DescriptorType::kTFeat, training, training_options)
      ->Save(dir.File("tfeat.dfvoc"), /*overwrite=*/false);

  std::string settings = synth::MakeOrbSlamSettings(system_testing::HandheldSpec(1));
  const std::string features_key = "ORBextractor.nFeatures: 1000";
  ASSERT_NE(settings.find(features_key), std::string::npos);
  settings.replace(settings.find(features_key), features_key.size(),
                   "ORBextractor.nFeatures: " + std::to_string(kTFeatFeatures));
  dfslam::testing::WriteTextFile(dir.File("settings.yaml"), settings);
  SystemOptions options;
  options.settings_path = dir.File("settings.yaml");
  options.vocabulary_path = dir.File("tfeat.dfvoc");
  options.sensor = SensorType::kRgbd;
  options.descriptor = DescriptorType::kTFeat;
  options.descriptor_model = model;
  options.deterministic = true;
  System slam(options);
  EXPECT_EQ(slam.descriptor_type(), DescriptorType::kTFeat);
  for (int i = 0; i < kTFeatFrames; ++i) {
    slam.TrackRGBD(frames[i].image, frames[i].depth_tum, frames[i].timestamp);
  }
  slam.Shutdown();
  const SystemStats stats = slam.stats();
  EXPECT_GE(stats.frames_tracked, 0.95 * kTFeatFrames);
  EXPECT_GE(stats.num_keyframes, 2);
  EXPECT_GE(stats.num_map_points, 300);
  const Trajectory trajectory = slam.FrameTrajectory();
  EXPECT_EQ(static_cast<int>(trajectory.size()), stats.frames_tracked);
  const eval::AteResult ate = Ate(trajectory);
  EXPECT_LT(ate.errors.rmse, 0.008) << "ATE rmse (m)";
  std::printf(
      "deterministic TFeat RGB-D: %d/%d tracked, %d keyframes, %d points, ATE rmse %.2f "
      "mm, tracking %.1f ms median (extraction %.1f ms)\n",
      stats.frames_tracked, stats.frames, stats.num_keyframes, stats.num_map_points,
      1e3 * ate.errors.rmse, stats.tracking_ms.median, stats.extraction_ms.median);
}

}  // namespace
}  // namespace dfslam
