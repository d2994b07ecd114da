// Helpers of the System tests: settings files for the rendered TUM-like camera, the committed
// ORB vocabulary, and a short rendered RGB-D sequence kept in memory (rendered once per binary).
#ifndef DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_
#define DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_

#include <memory>
#include <string>
#include <vector>

#include "dfslam/geometry/trajectory.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "testing/test_support.h"

namespace dfslam::system_testing {

inline std::string OrbVocabularyPath() {
  return dfslam::testing::SourceDir() + "/Vocabulary/orb.dfvoc";
}

// The suite's tum_handheld spec cut to `num_frames`.
inline synth::SequenceSpec HandheldSpec(int num_frames) {
  synth::SequenceSpec spec = synth::GetSuiteSequence("tum_handheld");
  spec.num_frames = num_frames;
  return spec;
}

// Writes the ORB-SLAM2 settings of the rendered TUM camera (640x480, RGB-D keys) to `path`, with
// `extra` appended (e.g. "Vocabulary.path: ...\n").
inline void WriteTumSettings(const std::string& path, const std::string& extra = "") {
  dfslam::testing::WriteTextFile(path, synth::MakeOrbSlamSettings(HandheldSpec(1)) + extra);
}

// A rendered sequence in memory: colour images (BGR), TUM depth (CV_16UC1), ground truth.
struct RenderedSequence {
  std::vector<synth::SyntheticFrame> frames;
  Trajectory ground_truth;
};

// Renders the first `num_frames` frames of tum_handheld once per process and keeps them.
inline const RenderedSequence& HandheldSequence(int num_frames) {
  static std::unique_ptr<RenderedSequence> cached;
  if (cached == nullptr || static_cast<int>(cached->frames.size()) != num_frames) {
    cached = std::make_unique<RenderedSequence>();
    const synth::SyntheticSequence sequence(HandheldSpec(num_frames));
    for (int i = 0; i < num_frames; ++i) cached->frames.push_back(sequence.RenderFrame(i));
    cached->ground_truth = sequence.GroundTruth();
  }
  return *cached;
}

}  // namespace dfslam::system_testing

#endif  // DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_
