// System map persistence on the rendered tum_handheld prefix (RGB-D, deterministic): a map built
// on a first pass is saved, loaded into a new System and used again: tracking starts lost,
// relocalizes against the loaded map within a few frames and then tracks the second pass close
// to the first pass and to the ground truth; mismatches and misuse are clear errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/map/map_io.h"
#include "dfslam/system/system.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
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

bool PathExistsForTest(const std::string& path) {
  return std::filesystem::exists(path);
}  // the rendered prefix the other system tests use (cached)

SystemOptions RgbdOptions(const std::string& settings) {
  SystemOptions options;
  options.settings_path = settings;
  options.vocabulary_path = OrbVocabularyPath();
  options.sensor = SensorType::kRgbd;
  options.deterministic = true;
  return options;
}

// Camera centre of each returned pose by frame index (nullopt: not tracked).
using Centres = std::vector<std::optional<Eigen::Vector3d>>;

// Tracks frames [first, last). With `noise`, seeded Gaussian pixel noise (sigma 4 grey levels) is
// added so a second pass does not see the first pass's exact images.
Centres Track(System* slam, int first, int last, bool noise = false) {
  const auto& frames = HandheldSequence(kFrames).frames;
  Centres centres(kFrames);
  cv::RNG rng(1234);
  for (int i = first; i < last; ++i) {
    // A deep copy when noise is added: `frames` is the process-wide cache every System test
    // reads, and convertTo into a header sharing the cached pixels would write the noise into
    // it (the next tests, or a --gtest_repeat run, would then see other images).
    cv::Mat image = noise ? frames[i].image.clone() : frames[i].image;
    if (noise) {
      cv::Mat n(image.size(), CV_16SC(image.channels()));
      rng.fill(n, cv::RNG::NORMAL, 0.0, 4.0);
      cv::Mat noisy;
      image.convertTo(noisy, CV_16SC(image.channels()));
      noisy += n;
      noisy.convertTo(image, frames[i].image.type());  // saturating
    }
    const auto pose = slam->TrackRGBD(image, frames[i].depth_tum, frames[i].timestamp);
    if (pose) centres[i] = pose->Inverse().translation;
  }
  return centres;
}

struct PassErrors {
  int first_tracked = -1;  // first frame with a pose
  int tracked = 0;
  double max_vs_first = 0.0;  // m, camera centre against the first pass, same frame
  double max_vs_truth = 0.0;  // m, against the ground truth in the map's world (no alignment)
  double rms_vs_truth = 0.0;  // m, the same as a root mean square over the tracked frames
};

// Ground-truth camera centres in the map's world (the first frame's camera, as the SLAM map).
Eigen::Vector3d TrueCentreInMap(int i) {
  const Trajectory& truth = HandheldSequence(kFrames).ground_truth;
  const Rigid3d map_from_truth = truth[0].world_from_cam.Inverse();
  return map_from_truth * truth[i].world_from_cam.translation;
}

PassErrors Compare(const Centres& second, const Centres& first, int start);

// The first pass runs once per binary: the map it built is saved in a folder the suite keeps.
struct FirstPass {
  TempDir dir;
  std::string settings, map_path;
  Centres centres;
  SystemStats stats;
  uint64_t input_digest = 0;  // of the cached rendered frames after the first pass
};

class SystemMapIoTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    first_ = new FirstPass;
    first_->settings = first_->dir.File("tum.yaml");
    WriteTumSettings(first_->settings);
    first_->map_path = first_->dir.File("room.dfmap");
    System slam(RgbdOptions(first_->settings));
    first_->centres = Track(&slam, 0, kFrames);
    slam.Shutdown();
    first_->stats = slam.stats();
    slam.SaveMap(first_->map_path);
    first_->input_digest = system_testing::HandheldSequenceDigest(kFrames);
  }
  static void TearDownTestSuite() {
    // No test of the suite changed the shared rendered images (the noisy second passes work
    // on copies); otherwise later tests and --gtest_repeat iterations would see other input.
    EXPECT_EQ(system_testing::HandheldSequenceDigest(kFrames), first_->input_digest);
    delete first_;
  }
  void SetUp() override {
    settings_ = first_->settings;
    map_path_ = dir_.File("room.dfmap");
    dfslam::testing::WriteTextFile(map_path_, ReadFileToString(first_->map_path));
    first_pass_ = first_->centres;
    first_stats_ = first_->stats;
  }

  static FirstPass* first_;
  TempDir dir_;
  std::string settings_, map_path_;
  Centres first_pass_;
  SystemStats first_stats_;
};

FirstPass* SystemMapIoTest::first_ = nullptr;

PassErrors Compare(const Centres& second, const Centres& first, int start) {
  PassErrors e;
  for (int i = start; i < kFrames; ++i) {
    if (!second[i]) continue;
    if (e.first_tracked < 0) e.first_tracked = i;
    ++e.tracked;
    if (first[i]) e.max_vs_first = std::max(e.max_vs_first, (*second[i] - *first[i]).norm());
    const double to_truth = (*second[i] - TrueCentreInMap(i)).norm();
    e.max_vs_truth = std::max(e.max_vs_truth, to_truth);
    e.rms_vs_truth += to_truth * to_truth;
  }
  if (e.tracked > 0) e.rms_vs_truth = std::sqrt(e.rms_vs_truth / e.tracked);
  return e;
}

// The acceptance test: map from pass 1, saved, loaded into a new System in localization-only
// mode, second (noisy) pass over the same place from frame 10 on.
TEST_F(SystemMapIoTest, SavedMapLocalisesASecondPass) {
  ASSERT_GE(first_stats_.frames_tracked, kFrames - 2);
  System slam(RgbdOptions(settings_));
  slam.LoadMap(map_path_);
  slam.ActivateLocalizationMode();
  constexpr int kStart = 10;
  const Centres second = Track(&slam, kStart, kFrames, /*noise=*/true);
  const PassErrors e = Compare(second, first_pass_, kStart);
  std::printf(
      "localise: map %d keyframes / %d points; relocalized at frame %d (start %d), "
      "%d / %d tracked, max %.1f mm from pass 1, %.1f mm from truth (rms %.1f mm)\n",
      first_stats_.num_keyframes, first_stats_.num_map_points, e.first_tracked, kStart, e.tracked,
      kFrames - kStart, 1000 * e.max_vs_first, 1000 * e.max_vs_truth, 1000 * e.rms_vs_truth);
  ASSERT_GE(e.first_tracked, kStart);
  EXPECT_LE(e.first_tracked, kStart + 3);
  EXPECT_GE(e.tracked, kFrames - kStart - 4);
  EXPECT_LT(e.max_vs_first, 0.02);
  EXPECT_LT(e.max_vs_truth, 0.03);
  slam.Shutdown();
  // Localization only: the loaded map is unchanged in size.
  EXPECT_EQ(slam.stats().num_keyframes, first_stats_.num_keyframes);
  EXPECT_EQ(slam.stats().num_map_points, first_stats_.num_map_points);
}

TEST_F(SystemMapIoTest, LoadedMapRelocalizesAndMapsOn) {
  ASSERT_GE(first_stats_.frames_tracked, kFrames - 2);
  System slam(RgbdOptions(settings_));
  slam.LoadMap(map_path_);
  EXPECT_EQ(slam.state(), TrackingState::kLost);
  EXPECT_EQ(slam.stats().num_keyframes, first_stats_.num_keyframes);
  EXPECT_EQ(slam.stats().num_map_points, first_stats_.num_map_points);
  // Frames of the same place, from the middle of the first pass on: relocalized at the first
  // frame or within a few, then tracked, close to the first pass and to the ground truth.
  constexpr int kStart = 25;
  const Centres second = Track(&slam, kStart, kFrames, /*noise=*/true);
  const PassErrors e = Compare(second, first_pass_, kStart);
  std::printf(
      "continue: relocalized at frame %d (start %d), %d / %d tracked, max %.1f mm from "
      "pass 1, %.1f mm from truth\n",
      e.first_tracked, kStart, e.tracked, kFrames - kStart, 1000 * e.max_vs_first,
      1000 * e.max_vs_truth);
  ASSERT_GE(e.first_tracked, kStart);
  EXPECT_LE(e.first_tracked, kStart + 3);
  EXPECT_GE(e.tracked, kFrames - kStart - 4);
  EXPECT_LT(e.max_vs_first, 0.03);
  EXPECT_LT(e.max_vs_truth, 0.05);
  slam.Shutdown();
  // Mapping went on from the loaded map (not a new one): it kept the loaded keyframes' poses.
  const SystemStats stats = slam.stats();
  std::printf("continue: %d -> %d keyframes, %d -> %d points\n", first_stats_.num_keyframes,
              stats.num_keyframes, first_stats_.num_map_points, stats.num_map_points);
  EXPECT_GE(stats.num_keyframes, first_stats_.num_keyframes - 2);
  EXPECT_GE(stats.num_map_points, first_stats_.num_map_points / 2);
  EXPECT_EQ(stats.num_resets, 0);
}

TEST_F(SystemMapIoTest, MismatchesAndMisuseAreClearErrors) {
  // Saving never replaces an existing file unless asked.
  {
    System slam(RgbdOptions(settings_));
    const std::string before = ReadFileToString(map_path_);
    EXPECT_THROW(slam.SaveMap(map_path_), FileError);
    EXPECT_TRUE(ReadFileToString(map_path_) == before);
    slam.LoadMap(map_path_);
    // A System with a map refuses a second load.
    EXPECT_THROW(slam.LoadMap(map_path_), InvalidArgument);
    // Saving the loaded map (overwrite) gives the same file.
    slam.SaveMap(map_path_, /*overwrite=*/true);
    EXPECT_TRUE(ReadFileToString(map_path_) == before);
  }
  // Another camera (fx) is a SettingsError naming the file and the field; the System stays
  // usable and empty.
  const std::string other = dir_.File("other.yaml");
  std::string text = ReadFileToString(settings_);
  const size_t at = text.find("Camera.fx:");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find('\n', at) - at, "Camera.fx: 600.0");
  dfslam::testing::WriteTextFile(other, text);
  System slam(RgbdOptions(other));
  try {
    slam.LoadMap(map_path_);
    ADD_FAILURE() << "loaded";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find(map_path_), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("camera fx"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slam.stats().num_keyframes, 0);
  // A TFeat run (shipped TFeat vocabulary) refuses the ORB map: ModelError naming both types.
  const std::string tfeat_vocabulary = dfslam::testing::SourceDir() + "/Vocabulary/tfeat.dfvoc";
  if (PathExistsForTest(tfeat_vocabulary)) {
    SystemOptions options = RgbdOptions(settings_);
    options.vocabulary_path = tfeat_vocabulary;
    options.descriptor = DescriptorType::kTFeat;
    options.descriptor_model = dfslam::testing::SourceDir() + "/models/tfeat.onnx";
    System tfeat(options);
    try {
      tfeat.LoadMap(map_path_);
      ADD_FAILURE() << "loaded";
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("orb descriptors, the run uses tfeat"),
                std::string::npos)
          << e.what();
    }
  }
  // Another vocabulary (an ORB one trained here) is a ModelError.
  {
    std::vector<Descriptors> images;
    auto extractor_options = FeatureExtractorOptions();
    auto extractor = FeatureExtractor::Create(extractor_options);
    for (int i = 0; i < 4; ++i) {
      cv::Mat gray;
      cv::cvtColor(HandheldSequence(kFrames).frames[static_cast<size_t>(10 * i)].image, gray,
                   cv::COLOR_BGR2GRAY);
      images.push_back(extractor->Extract(gray).descriptors);
    }
    VocabularyTrainingOptions training;
    training.branching = 8;
    training.depth = 2;
    training.num_threads = 1;
    const std::string other_vocabulary = dir_.File("other.dfvoc");
    Vocabulary::Train(DescriptorType::kOrb, images, training)->Save(other_vocabulary, false);
    SystemOptions options = RgbdOptions(settings_);
    options.vocabulary_path = other_vocabulary;
    System other_slam(options);
    try {
      other_slam.LoadMap(map_path_);
      ADD_FAILURE() << "loaded";
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("another vocabulary"), std::string::npos) << e.what();
    }
  }
  // A truncated file is a FileError.
  const std::string bytes = ReadFileToString(map_path_);
  const std::string cut = dir_.File("cut.dfmap");
  dfslam::testing::WriteTextFile(cut, bytes.substr(0, bytes.size() / 2));
  System fresh(RgbdOptions(settings_));
  EXPECT_THROW(fresh.LoadMap(cut), FileError);
  EXPECT_THROW(fresh.LoadMap(dir_.File("missing.dfmap")), FileError);
}

// Threaded mode: SaveMap while local mapping (and loop closing) run in their threads gives a
// file that loads (self-consistent), and the System goes on tracking.
TEST_F(SystemMapIoTest, SavingWhileThreadsRunGivesALoadableFile) {
  SystemOptions options = RgbdOptions(settings_);
  options.deterministic = false;
  System slam(options);
  Track(&slam, 0, 20);
  const std::string path = dir_.File("running.dfmap");
  slam.SaveMap(path);
  const Centres rest = Track(&slam, 20, 40);
  slam.Shutdown();
  EXPECT_TRUE(rest[39].has_value());
  System loader(RgbdOptions(settings_));
  EXPECT_NO_THROW(loader.LoadMap(path));
  EXPECT_GE(loader.stats().num_keyframes, 1);
  EXPECT_GT(loader.stats().num_map_points, 100);
}

// The acceptance test with TFeat (float descriptors, L2 thresholds, the shipped TFeat
// vocabulary): its own first pass (60 frames) builds and saves the map, a new System loads it in
// localization-only mode and tracks the noisy second pass from frame 10 on. TFeat extraction is
// ~4x ORB's: 700 features and 45 frames (first pass 0-44, second pass 10-44).
TEST(SystemMapIoTFeatTest, SavedMapLocalisesASecondPass) {
  const std::string source = dfslam::testing::SourceDir();
  const std::string vocabulary = source + "/Vocabulary/tfeat.dfvoc";
  if (!PathExistsForTest(vocabulary)) GTEST_SKIP() << "no shipped TFeat vocabulary " << vocabulary;
  constexpr int kTFeatFrames = 45;
  TempDir dir;
  const std::string settings = dir.File("tum.yaml");
  std::string text = synth::MakeOrbSlamSettings(system_testing::HandheldSpec(1));
  const std::string features_key = "ORBextractor.nFeatures: 1000";
  ASSERT_NE(text.find(features_key), std::string::npos);
  text.replace(text.find(features_key), features_key.size(), "ORBextractor.nFeatures: 700");
  dfslam::testing::WriteTextFile(settings, text);
  SystemOptions options = RgbdOptions(settings);
  options.vocabulary_path = vocabulary;
  options.descriptor = DescriptorType::kTFeat;
  options.descriptor_model = source + "/models/tfeat.onnx";
  const uint64_t digest = system_testing::HandheldSequenceDigest(kFrames);

  const std::string map_path = dir.File("room_tfeat.dfmap");
  Centres first;
  SystemStats first_stats;
  {
    System slam(options);
    first = Track(&slam, 0, kTFeatFrames);
    slam.Shutdown();
    first_stats = slam.stats();
    slam.SaveMap(map_path);
  }
  ASSERT_GE(first_stats.frames_tracked, kTFeatFrames - 2);
  ASSERT_GE(first_stats.num_keyframes, 3);

  System slam(options);
  slam.LoadMap(map_path);
  EXPECT_EQ(slam.state(), TrackingState::kLost);
  EXPECT_EQ(slam.stats().num_keyframes, first_stats.num_keyframes);
  EXPECT_EQ(slam.stats().num_map_points, first_stats.num_map_points);
  slam.ActivateLocalizationMode();
  constexpr int kStart = 10;
  const Centres second = Track(&slam, kStart, kTFeatFrames, /*noise=*/true);
  const PassErrors e = Compare(second, first, kStart);
  const PassErrors pass1 = Compare(first, first, 0);  // the first pass against the truth
  std::printf(
      "TFeat localise: map %d keyframes / %d points (pass 1: max %.1f mm, rms %.1f mm from "
      "truth); relocalized at frame %d (start %d), %d / %d tracked, max %.1f mm from pass 1, "
      "%.1f mm from truth (rms %.1f mm), %d relocalizations\n",
      first_stats.num_keyframes, first_stats.num_map_points, 1000 * pass1.max_vs_truth,
      1000 * pass1.rms_vs_truth, e.first_tracked, kStart, e.tracked, kTFeatFrames - kStart,
      1000 * e.max_vs_first, 1000 * e.max_vs_truth, 1000 * e.rms_vs_truth,
      slam.stats().relocalizations);
  ASSERT_GE(e.first_tracked, kStart);
  EXPECT_LE(e.first_tracked, kStart + 3);
  EXPECT_GE(e.tracked, kTFeatFrames - kStart - 4);
  EXPECT_LT(e.max_vs_first, 0.02);
  EXPECT_LT(e.max_vs_truth, 0.03);
  slam.Shutdown();
  // Localization only: no keyframe or point was added (or culled) in the loaded map.
  EXPECT_EQ(slam.stats().num_keyframes, first_stats.num_keyframes);
  EXPECT_EQ(slam.stats().num_map_points, first_stats.num_map_points);
  EXPECT_EQ(slam.stats().num_resets, 0);
  EXPECT_EQ(system_testing::HandheldSequenceDigest(kFrames), digest);
}

}  // namespace
}  // namespace dfslam
