// Place recognition with the shipped vocabularies (Vocabulary/orb.dfvoc, Vocabulary/tfeat.dfvoc
// with models/tfeat.onnx) on a rendered loop that is driven twice: every frame of the second pass
// is a query against a database of the first-pass frames, and the best answer must be the frame
// the camera was at one loop earlier (within a few frames).
//
// Two loops, with seeds no shipped vocabulary was trained or evaluated on (Vocabulary/README.md
// lists the seeds used), rendered in memory at a low frame rate to keep the test fast (a
// subsample): the suite's tum_loop room and trajectory (colour RGB-D camera, seed 201) at 3 Hz
// instead of 30 Hz, 81 frames, and euroc_loop (gray camera, left image only, seed 202) at 2 Hz
// instead of 20 Hz, 71 frames. One loop is 40.5 / 35.5 frames, so the second-pass frames fall
// half-way between first-pass frames: no query has a pixel-identical twin (the shake and the
// sensor noise also differ between passes).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/util/timer.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

// One rendered double loop.
struct LoopDefinition {
  const char* sequence;  // suite sequence giving the room, camera and motion type
  uint64_t seed;         // not a training or evaluation seed of Vocabulary/
  double rate_hz;        // frames per second (the suite: 30 / 20)
  double loop_seconds;   // one loop; rate_hz * loop_seconds ends in .5 (half-frame offset)
};
constexpr LoopDefinition kTumLoop = {"tum_loop", 201, 3.0, 13.5};       // suite: 13.5 s loop
constexpr LoopDefinition kEurocLoop = {"euroc_loop", 202, 2.0, 17.75};  // suite: 18 s loop
// Frames (at the loop's rate) between the answer and the true position: 0.5 accepts only the two
// frames around it, 1.5 also their neighbours (tum: 0.5 s, ~0.25 m and ~13 degrees along the loop;
// euroc: 0.75 s, ~0.28 m and ~16 degrees).
constexpr double kTolerance = 1.5;
constexpr double kExact = 0.5;
constexpr int kFeatures = 1000;  // per frame, as the SLAM system's default

// First and second pass of the loop as grayscale images.
struct LoopFrames {
  std::vector<cv::Mat> gray;
  int first_pass = 0;          // frames 0 .. first_pass - 1 form the database
  double period_frames = 0.0;  // frame q of the second pass sees what frame q - period saw
};

synth::SequenceSpec LoopSpec(const LoopDefinition& loop) {
  synth::SequenceSpec spec = synth::GetSuiteSequence(loop.sequence);
  spec.seed = loop.seed;
  spec.rate_hz = loop.rate_hz;
  spec.stereo = false;              // the left image is all place recognition needs
  spec.motion.loop_fraction = 0.5;  // the second half repeats the first
  spec.motion_duration = 2.0 * loop.loop_seconds;
  spec.num_frames = static_cast<int>(std::floor(2.0 * loop.loop_seconds * loop.rate_hz));
  // Exposure ramps and steps and a drifting gradient as in tum_illumination, so that the two
  // passes also differ photometrically.
  spec.photometric.illumination_strength = 1.0;
  spec.photometric.gradient_strength = 0.3;
  spec.photometric.gain = 0.85;
  return spec;
}

LoopFrames RenderLoop(const LoopDefinition& definition) {
  const synth::SyntheticSequence sequence(LoopSpec(definition));
  LoopFrames loop;
  loop.period_frames = definition.loop_seconds * definition.rate_hz;
  loop.first_pass = static_cast<int>(std::ceil(loop.period_frames));
  for (int i = 0; i < sequence.num_frames(); ++i) {
    cv::Mat image = sequence.RenderFrame(i).image, gray;
    if (image.channels() == 3) {
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    } else {
      gray = image;
    }
    loop.gray.push_back(gray);
  }
  return loop;
}

// Covisibility of a first-pass database as a map would see it: neighbours in time (no loop
// closure yet, so the two ends of the pass are not connected).
class TemporalCovisibility : public CovisibilityProvider {
 public:
  explicit TemporalCovisibility(int size) : size_(size) {}
  std::vector<KeyFrameId> BestCovisibles(KeyFrameId id, int n) const override {
    std::vector<KeyFrameId> result;
    for (int d = 1; d <= 2 && static_cast<int>(result.size()) < n; ++d) {
      for (const int64_t other : {static_cast<int64_t>(id) - d, static_cast<int64_t>(id) + d}) {
        if (other >= 0 && other < size_ && static_cast<int>(result.size()) < n)
          result.push_back(static_cast<KeyFrameId>(other));
      }
    }
    return result;
  }
  bool IsConnected(KeyFrameId a, KeyFrameId b) const override {
    return a != b && std::abs(static_cast<int64_t>(a) - static_cast<int64_t>(b)) <= 2;
  }

 private:
  int size_;
};

struct RecognitionResult {
  int queries = 0;
  int top1_correct = 0;      // best plain L1 score is the true first-pass frame (within tolerance)
  int database_correct = 0;  // first KeyFrameDatabase relocalization candidate is
  int top1_exact = 0;        // best plain L1 score is one of the two frames around the truth
  double load_ms = 0.0;
  double Rate() const { return queries ? static_cast<double>(top1_correct) / queries : 0.0; }
  double DatabaseRate() const {
    return queries ? static_cast<double>(database_correct) / queries : 0.0;
  }
};

// Frames between database frame k and the (fractional) first-pass position x on the closed loop.
double LoopDistance(int k, double x, double period) {
  const double d = std::fmod(std::abs(k - x), period);
  return std::min(d, period - d);
}

RecognitionResult Recognise(const LoopFrames& loop, DescriptorType type,
                            const std::string& vocabulary_path) {
  RecognitionResult result;
  Timer timer;
  const auto vocabulary = Vocabulary::Load(vocabulary_path, type);
  result.load_ms = timer.ElapsedMs();

  FeatureExtractorOptions options;
  options.descriptor = type;
  options.detector.num_features = kFeatures;
  options.tfeat.model_path = testing::SourceDir() + "/models/tfeat.onnx";
  const auto extractor = FeatureExtractor::Create(options);
  std::vector<BowVector> bows(loop.gray.size());
  for (size_t i = 0; i < loop.gray.size(); ++i) {
    vocabulary->Transform(extractor->Extract(loop.gray[i]).descriptors, &bows[i], nullptr, 0);
  }

  KeyFrameDatabase database(vocabulary->size());
  for (int k = 0; k < loop.first_pass; ++k) database.Add(static_cast<KeyFrameId>(k), bows[k]);
  const TemporalCovisibility covisibility(loop.first_pass);
  for (int q = loop.first_pass; q < static_cast<int>(bows.size()); ++q) {
    const double truth = q - loop.period_frames;  // fractional first-pass position
    int best = 0;
    double best_score = -1.0;
    for (int k = 0; k < loop.first_pass; ++k) {
      const double score = vocabulary->Score(bows[q], bows[k]);
      if (score > best_score) {
        best_score = score;
        best = k;
      }
    }
    ++result.queries;
    result.top1_correct += LoopDistance(best, truth, loop.period_frames) <= kTolerance;
    result.top1_exact += LoopDistance(best, truth, loop.period_frames) <= kExact;
    const auto candidates = database.DetectRelocalizationCandidates(bows[q], covisibility);
    result.database_correct +=
        !candidates.empty() &&
        LoopDistance(static_cast<int>(candidates[0].id), truth, loop.period_frames) <= kTolerance;
  }
  return result;
}

class PlaceRecognitionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const LoopDefinition* definition : {&kTumLoop, &kEurocLoop}) {
      Timer timer;
      auto& loop = definition == &kTumLoop ? tum_loop_ : euroc_loop_;
      loop = std::make_unique<LoopFrames>(RenderLoop(*definition));
      std::printf("rendered %zu frames of %s (seed %llu, %.0f Hz) in %.1f s\n", loop->gray.size(),
                  definition->sequence, static_cast<unsigned long long>(definition->seed),
                  definition->rate_hz, timer.ElapsedSeconds());
    }
  }
  static void TearDownTestSuite() {
    tum_loop_.reset();
    euroc_loop_.reset();
  }

  static void Check(const LoopFrames& loop, DescriptorType type, const std::string& name) {
    const std::string path = testing::SourceDir() + "/Vocabulary/" + name + ".dfvoc";
    ASSERT_TRUE(std::filesystem::exists(path)) << path << " is part of the checkout";
    Timer timer;
    const RecognitionResult r = Recognise(loop, type, path);
    std::printf(
        "%s: top-1 within %.1f frames %d / %d (%.1f%%), within %.1f %d; database first "
        "candidate %d (%.1f%%); load %.1f ms; %.1f s\n",
        name.c_str(), kTolerance, r.top1_correct, r.queries, 100.0 * r.Rate(), kExact, r.top1_exact,
        r.database_correct, 100.0 * r.DatabaseRate(), r.load_ms, timer.ElapsedSeconds());
    RecordProperty(name + "_top1", std::to_string(r.Rate()));
    RecordProperty(name + "_load_ms", std::to_string(r.load_ms));
    EXPECT_EQ(r.queries, static_cast<int>(loop.gray.size()) - loop.first_pass);
    EXPECT_GE(r.Rate(), 0.90) << name;
    EXPECT_GE(r.DatabaseRate(), 0.90) << name;
  }

  static std::unique_ptr<LoopFrames> tum_loop_, euroc_loop_;
};

std::unique_ptr<LoopFrames> PlaceRecognitionTest::tum_loop_;
std::unique_ptr<LoopFrames> PlaceRecognitionTest::euroc_loop_;

TEST_F(PlaceRecognitionTest, OrbVocabularyFindsTheFirstPassOfTheTumLoop) {
  Check(*tum_loop_, DescriptorType::kOrb, "orb");
}

TEST_F(PlaceRecognitionTest, TFeatVocabularyFindsTheFirstPassOfTheTumLoop) {
  Check(*tum_loop_, DescriptorType::kTFeat, "tfeat");
}

TEST_F(PlaceRecognitionTest, OrbVocabularyFindsTheFirstPassOfTheEurocLoop) {
  Check(*euroc_loop_, DescriptorType::kOrb, "orb");
}

TEST_F(PlaceRecognitionTest, TFeatVocabularyFindsTheFirstPassOfTheEurocLoop) {
  Check(*euroc_loop_, DescriptorType::kTFeat, "tfeat");
}

}  // namespace
}  // namespace dfslam
