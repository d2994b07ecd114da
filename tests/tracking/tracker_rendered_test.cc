// RGB-D tracking on rendered images (dfslam::synth "tum_handheld", first 36 frames) with the real
// feature extractor (ORB and TFeat), a vocabulary trained on the sequence's own descriptors and
// the real LocalMapper: the whole tracking path on real keypoints and descriptors.
#include <gtest/gtest.h>

#include <memory>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/extractor.h"
#include "dfslam/synth/sequence.h"
#include "testing/test_support.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

constexpr int kFrames = 36;

struct RenderedSequence {
  Camera camera;
  std::vector<cv::Mat> gray;
  std::vector<cv::Mat> depth;          // CV_16UC1, camera.depth_map_factor
  std::vector<Rigid3d> cam0_from_cam;  // ground truth relative to the first camera
};

RenderedSequence* Render(const char* name, double speed_scale) {
  auto* s = new RenderedSequence;
  synth::SequenceSpec spec = synth::GetSuiteSequence(name);
  spec.num_frames = kFrames;
  spec.motion.speed_scale = speed_scale;
  const synth::SyntheticSequence rendered(spec);
  s->camera = spec.camera;
  Rigid3d cam0_from_world;
  for (int i = 0; i < kFrames; ++i) {
    const synth::SyntheticFrame f = rendered.RenderFrame(i);
    cv::Mat gray;
    if (f.image.channels() == 3) {
      cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    } else {
      gray = f.image;
    }
    s->gray.push_back(gray);
    s->depth.push_back(f.depth_tum);
    if (i == 0) cam0_from_world = f.world_from_cam.Inverse();
    s->cam0_from_cam.push_back(cam0_from_world * f.world_from_cam);
  }
  return s;
}

const RenderedSequence& Sequence() {
  static const RenderedSequence* sequence = Render("tum_handheld", 1.0);
  return *sequence;
}

// Monocular initialisation needs more parallax than the slow hand-held prefix gives.
const RenderedSequence& FastSequence() {
  static const RenderedSequence* sequence = Render("tum_handheld", 2.5);
  return *sequence;
}

// Features of every frame and a vocabulary (k = 8, L = 3) trained on every third frame's.
struct Extracted {
  std::unique_ptr<FeatureExtractor> extractor;
  std::vector<Features> features;
  std::unique_ptr<Vocabulary> vocabulary;
};

Extracted Extract(const RenderedSequence& sequence, DescriptorType type, int num_features) {
  FeatureExtractorOptions extraction;
  extraction.descriptor = type;
  extraction.detector.num_features = num_features;
  extraction.tfeat.model_path = dfslam::testing::SourceDir() + "/models/tfeat.onnx";
  extraction.tfeat.num_threads = 1;
  Extracted out;
  out.extractor = FeatureExtractor::Create(extraction);
  for (const cv::Mat& image : sequence.gray) out.features.push_back(out.extractor->Extract(image));
  std::vector<Descriptors> training;
  for (int i = 0; i < kFrames; i += 3) training.push_back(out.features[i].descriptors);
  VocabularyTrainingOptions vocabulary_options;
  vocabulary_options.branching = 8;
  vocabulary_options.depth = 3;
  vocabulary_options.num_threads = 1;
  out.vocabulary = Vocabulary::Train(type, training, vocabulary_options);
  return out;
}

class RenderedRgbdTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(RenderedRgbdTest, TracksTheHandheldPrefix) {
  const RenderedSequence& sequence = Sequence();
  const Extracted extracted = Extract(sequence, GetParam(), 1000);
  const std::vector<Features>& features = extracted.features;
  const std::unique_ptr<FeatureExtractor>& extractor = extracted.extractor;
  const std::unique_ptr<Vocabulary>& vocabulary = extracted.vocabulary;

  const SearchThresholds thresholds = Thresholds(GetParam());
  const double close_depth = 40.0 * sequence.camera.Baseline();  // TUM ThDepth 40
  Map map;
  LocalMappingOptions mapping;
  mapping.sensor = SensorType::kRgbd;
  mapping.thresholds = thresholds;
  mapping.close_point_depth = close_depth;
  LocalMapper mapper(&map, vocabulary.get(), nullptr, mapping);
  TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, GetParam());
  options.close_point_depth = close_depth;
  Tracker tracker(&map, vocabulary.get(), nullptr, &mapper, options);

  int tracked = 0;
  double max_error = 0.0, final_error = 0.0;
  for (int i = 0; i < kFrames; ++i) {
    Frame frame = Frame::Rgbd(i, i / 30.0, features[i], sequence.camera, extractor->level_scales(),
                              sequence.depth[i]);
    const std::optional<Rigid3d> pose = tracker.Track(std::move(frame));
    mapper.ProcessQueue();
    if (!pose) continue;
    ++tracked;
    const double error =
        (pose->Inverse().translation - sequence.cam0_from_cam[i].translation).norm();
    max_error = std::max(max_error, error);
    if (i == kFrames - 1) final_error = error;
  }
  const double travelled = sequence.cam0_from_cam.back().translation.norm();
  std::printf(
      "[%s rendered] %d / %d frames tracked, final error %.4f m, max %.4f m, %.3f m from "
      "the start, %zu keyframes, %zu points\n",
      DescriptorTypeName(GetParam()), tracked, kFrames, final_error, max_error, travelled,
      map.NumKeyFrames(), map.NumMapPoints());
  EXPECT_EQ(tracked, kFrames);
  EXPECT_LT(max_error, 0.02);
  EXPECT_GE(map.NumKeyFrames(), 2u);
}

// Monocular on rendered images (hand-held prefix at 2.5x speed, 1000 features). Initialisation
// matches keypoints of every pyramid level (TrackerOptions::init_search.max_level); with ORB-SLAM2's
// level-0-only search neither descriptor initialised reliably here (docs/tracking.md).
TEST_P(RenderedRgbdTest, MonocularInitialisesAndTracks) {
  const RenderedSequence& sequence = FastSequence();
  const Extracted extracted = Extract(sequence, GetParam(), 1000);
  const std::vector<Features>& features = extracted.features;
  const std::unique_ptr<FeatureExtractor>& extractor = extracted.extractor;
  const std::unique_ptr<Vocabulary>& vocabulary = extracted.vocabulary;
  Map map;
  LocalMappingOptions mapping;
  mapping.sensor = SensorType::kMonocular;
  mapping.thresholds = Thresholds(GetParam());
  LocalMapper mapper(&map, vocabulary.get(), nullptr, mapping);
  Tracker tracker(&map, vocabulary.get(), nullptr, &mapper,
                  RigTrackerOptions(SensorType::kMonocular, GetParam()));
  Camera camera = sequence.camera;
  int initialised_at = -1, tracked = 0;
  double scale = 0.0, max_error = 0.0;
  for (int i = 0; i < kFrames; ++i) {
    const std::optional<Rigid3d> pose = tracker.Track(
        Frame::Monocular(i, i / 30.0, features[i], camera, extractor->level_scales()));
    mapper.ProcessQueue();
    if (!pose) continue;
    ++tracked;
    if (initialised_at < 0) {
      initialised_at = i;
      scale = sequence.cam0_from_cam[i].translation.norm() / pose->Inverse().translation.norm();
    }
    const double error =
        (pose->Inverse().translation * scale - sequence.cam0_from_cam[i].translation).norm();
    max_error = std::max(max_error, error);
  }
  std::printf(
      "[%s rendered mono] initialised at frame %d, %d / %d frames tracked, max error "
      "%.4f m (scale from the initial pair), %zu keyframes, %zu points\n",
      DescriptorTypeName(GetParam()), initialised_at, tracked, kFrames, max_error,
      map.NumKeyFrames(), map.NumMapPoints());
  ASSERT_GE(initialised_at, 0);
  EXPECT_LE(initialised_at, 20);
  EXPECT_GE(tracked, kFrames - initialised_at - 8);
  EXPECT_LT(max_error, 0.08);
}

INSTANTIATE_TEST_SUITE_P(Descriptors, RenderedRgbdTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam::tracking_testing
