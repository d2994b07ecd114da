// Kidnap acceptance test (issue 7) on a rendered sequence: System (RGB-D, deterministic, loop
// closing off so that it cannot interfere) maps the first 50 frames of tum_loop, then the camera
// is "kidnapped" back to frame 8's place (42 frames dropped: 0.4 m and 30 degrees from where it
// was; the motion model fails) and must be back within three frames with a small pose error, for
// ORB and TFeat with the shipped vocabularies. A covered lens (black frames: lost for sure)
// followed by another mapped place must be relocalized within two frames. Then localization-only
// mode tracks a backward pass over the mapped frames without adding keyframes or points, and
// relocalizes after another covered lens.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/synth/sequence.h"
#include "dfslam/system/system.h"
#include "system_test_support.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using dfslam::testing::SourceDir;
using dfslam::testing::TempDir;

constexpr int kMappedFrames = 50;
constexpr int kKidnapTo = 8;  // first frame after the jump

struct LoopPrefix {
  std::vector<synth::SyntheticFrame> frames;
  std::vector<Rigid3d> cam0_from_cam;  // ground truth in the map's frame (the first camera)
};

const LoopPrefix& Prefix() {
  static const LoopPrefix* prefix = [] {
    auto* p = new LoopPrefix;
    synth::SequenceSpec spec = synth::GetSuiteSequence("tum_loop");
    spec.num_frames = kMappedFrames;
    const synth::SyntheticSequence sequence(spec);
    for (int i = 0; i < kMappedFrames; ++i) p->frames.push_back(sequence.RenderFrame(i));
    const Rigid3d cam0_from_world = p->frames[0].world_from_cam.Inverse();
    for (const auto& f : p->frames) p->cam0_from_cam.push_back(cam0_from_world * f.world_from_cam);
    return p;
  }();
  return *prefix;
}

// Position error (m) of a returned cam_from_world against frame i's ground truth.
double Error(const Rigid3d& cam_from_world, int i) {
  return (cam_from_world.Inverse().translation - Prefix().cam0_from_cam[i].translation).norm();
}

std::unique_ptr<System> MakeSystem(DescriptorType type, const TempDir& dir) {
  const std::string settings = dir.File("settings.yaml");
  system_testing::WriteTumSettings(settings);
  SystemOptions options;
  options.settings_path = settings;
  options.sensor = SensorType::kRgbd;
  options.deterministic = true;
  options.loop_closing = false;
  options.descriptor = type;
  if (type == DescriptorType::kOrb) {
    options.vocabulary_path = SourceDir() + "/Vocabulary/orb.dfvoc";
  } else {
    options.vocabulary_path = SourceDir() + "/Vocabulary/tfeat.dfvoc";
    options.descriptor_model = SourceDir() + "/models/tfeat.onnx";
  }
  return std::make_unique<System>(options);
}

cv::Mat Black() { return cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)); }
cv::Mat BlackDepth() { return cv::Mat(480, 640, CV_16UC1, cv::Scalar(0)); }

// Frames from, from + step, ... (before `end`) of the prefix through `track`.
struct Stretch {
  int back_after = -1;       // frames before the first returned pose (-1: none)
  double first_error = 0.0;  // error of that first pose (m)
  int tracked = 0;
  double max_error = 0.0;
};

template <class Track>
Stretch TrackStretch(const Track& track, int from, int end, int step) {
  Stretch s;
  int n = 0;
  for (int i = from; step > 0 ? i < end : i > end; i += step, ++n) {
    const std::optional<Rigid3d> pose = track(i);
    if (!pose) continue;
    const double error = Error(*pose, i);
    if (s.back_after < 0) s.back_after = n, s.first_error = error;
    ++s.tracked;
    s.max_error = std::max(s.max_error, error);
  }
  return s;
}

class KidnapTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(KidnapTest, RelocalizesAfterAJumpBackAndLocalizesWithoutMapping) {
  const LoopPrefix& prefix = Prefix();
  TempDir dir;
  std::unique_ptr<System> slam = MakeSystem(GetParam(), dir);
  double t = 0.0;
  const auto track = [&](int i) {
    t += 1.0 / 30.0;  // the timestamps go on increasing across the jumps
    return slam->TrackRGBD(prefix.frames[i].image, prefix.frames[i].depth_tum, t);
  };
  int mapped_tracked = 0;
  double mapped_max_error = 0.0;
  for (int i = 0; i < kMappedFrames; ++i) {
    const std::optional<Rigid3d> pose = track(i);
    if (!pose) continue;
    ++mapped_tracked;
    mapped_max_error = std::max(mapped_max_error, Error(*pose, i));
  }
  ASSERT_EQ(slam->state(), TrackingState::kOk);
  const SystemStats before = slam->stats();
  ASSERT_EQ(before.relocalizations, 0);

  // Kidnap 1: frames 8 .. 19 right after frame 49 (whatever brings the camera back: ORB
  // relocalizes, TFeat's reference-keyframe BoW step may already find the place).
  const Stretch kidnap = TrackStretch(track, kKidnapTo, kKidnapTo + 12, 1);
  const SystemStats kidnapped = slam->stats();
  // Kidnap 2: the lens is covered (3 black frames: lost for sure), then frames 34 .. 41.
  for (int k = 0; k < 3; ++k) {
    t += 1.0 / 30.0;
    EXPECT_FALSE(slam->TrackRGBD(Black(), BlackDepth(), t));
  }
  EXPECT_EQ(slam->state(), TrackingState::kLost);
  const Stretch covered = TrackStretch(track, 34, 42, 1);
  const SystemStats uncovered = slam->stats();
  std::printf(
      "[%s kidnap] mapped %d/%d (max error %.1f mm, %d keyframes, %d points)\n"
      "  jump 49 -> %d: %d lost, back after %d frames (error %.1f mm), %d/12 tracked, max error "
      "%.1f mm, %d relocalizations\n"
      "  covered 3 frames, then 34: back after %d (error %.1f mm), %d/8 tracked, max error %.1f "
      "mm, %d relocalizations\n",
      DescriptorTypeName(GetParam()), mapped_tracked, kMappedFrames, 1e3 * mapped_max_error,
      before.num_keyframes, before.num_map_points, kKidnapTo,
      kidnapped.frames_lost - before.frames_lost, kidnap.back_after, 1e3 * kidnap.first_error,
      kidnap.tracked, 1e3 * kidnap.max_error, kidnapped.relocalizations, covered.back_after,
      1e3 * covered.first_error, covered.tracked, 1e3 * covered.max_error,
      uncovered.relocalizations - kidnapped.relocalizations);
  EXPECT_GE(mapped_tracked, kMappedFrames - 1);
  EXPECT_LT(mapped_max_error, 0.03);
  ASSERT_GE(kidnap.back_after, 0) << "never back after the jump";
  EXPECT_LE(kidnap.back_after, 3);
  EXPECT_LT(kidnap.first_error, 0.03);
  EXPECT_GE(kidnap.tracked, 12 - kidnap.back_after - 1);
  EXPECT_LT(kidnap.max_error, 0.03);
  // After the covered lens only a relocalization can bring it back.
  ASSERT_GE(covered.back_after, 0) << "never relocalized after the covered frames";
  EXPECT_LE(covered.back_after, 2);
  EXPECT_GE(uncovered.relocalizations - kidnapped.relocalizations, 1);
  EXPECT_LT(covered.first_error, 0.03);
  EXPECT_GE(covered.tracked, 8 - covered.back_after - 1);
  EXPECT_LT(covered.max_error, 0.03);

  // Localization only: a backward pass over frames 40 .. 20 maps nothing, then the lens is
  // covered again and the camera reappears at frame 5's place.
  slam->ActivateLocalizationMode();
  EXPECT_TRUE(slam->localization_mode());
  const SystemStats localizing = slam->stats();
  const Stretch backward = TrackStretch(track, 40, 19, -2);
  t += 1.0 / 30.0;
  EXPECT_FALSE(slam->TrackRGBD(Black(), BlackDepth(), t));
  const Stretch reappeared = TrackStretch(track, 5, 8, 1);
  const SystemStats localized = slam->stats();
  std::printf(
      "[%s localization] %d/11 tracked, max error %.1f mm; covered, then 5: back after %d "
      "(error %.1f mm); keyframes %d -> %d, points %d -> %d, relocalizations %d -> %d\n",
      DescriptorTypeName(GetParam()), backward.tracked, 1e3 * backward.max_error,
      reappeared.back_after, 1e3 * reappeared.first_error, localizing.num_keyframes,
      localized.num_keyframes, localizing.num_map_points, localized.num_map_points,
      localizing.relocalizations, localized.relocalizations);
  EXPECT_EQ(backward.tracked, 11);
  EXPECT_LT(backward.max_error, 0.03);
  EXPECT_EQ(localized.num_keyframes, localizing.num_keyframes);
  EXPECT_EQ(localized.num_map_points, localizing.num_map_points);
  ASSERT_GE(reappeared.back_after, 0);
  EXPECT_LE(reappeared.back_after, 2);
  EXPECT_LT(reappeared.max_error, 0.03);
  EXPECT_GT(localized.relocalizations, localizing.relocalizations);

  slam->DeactivateLocalizationMode();
  EXPECT_FALSE(slam->localization_mode());
  slam->Shutdown();
}

// Threaded mode: activation waits for the local-mapping thread to stop (no deadlock), the map
// does not grow while localizing, and mapping resumes after deactivation.
TEST(KidnapThreadedTest, LocalizationModeStopsAndReleasesTheMappingThread) {
  const LoopPrefix& prefix = Prefix();
  TempDir dir;
  const std::string settings = dir.File("settings.yaml");
  system_testing::WriteTumSettings(settings);
  SystemOptions options;
  options.settings_path = settings;
  options.vocabulary_path = SourceDir() + "/Vocabulary/orb.dfvoc";
  options.sensor = SensorType::kRgbd;
  options.deterministic = false;
  System slam(options);
  double t = 0.0;
  for (int i = 0; i < 20; ++i) {
    t += 1.0 / 30.0;
    slam.TrackRGBD(prefix.frames[i].image, prefix.frames[i].depth_tum, t);
  }
  slam.ActivateLocalizationMode();
  slam.ActivateLocalizationMode();  // idempotent
  const SystemStats on = slam.stats();
  int tracked = 0;
  for (int i = 19; i >= 0; i -= 2) {
    t += 1.0 / 30.0;
    tracked += slam.TrackRGBD(prefix.frames[i].image, prefix.frames[i].depth_tum, t) ? 1 : 0;
  }
  const SystemStats localized = slam.stats();
  EXPECT_EQ(tracked, 10);
  EXPECT_EQ(localized.num_keyframes, on.num_keyframes);
  EXPECT_EQ(localized.num_map_points, on.num_map_points);
  slam.DeactivateLocalizationMode();
  EXPECT_FALSE(slam.localization_mode());
  for (int i = 20; i < kMappedFrames; ++i) {
    t += 1.0 / 30.0;
    slam.TrackRGBD(prefix.frames[i].image, prefix.frames[i].depth_tum, t);
  }
  slam.Shutdown();
  EXPECT_GT(slam.stats().num_keyframes, on.num_keyframes);
  EXPECT_GE(slam.stats().frames_tracked, 55);
}

INSTANTIATE_TEST_SUITE_P(Descriptors, KidnapTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam
