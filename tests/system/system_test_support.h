// Helpers of the System tests: settings files for the rendered TUM-like camera, the committed
// ORB vocabulary, and a short rendered RGB-D sequence kept in memory (rendered once per binary).
#ifndef DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_
#define DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/geometry/trajectory.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "testing/test_support.h"

namespace dfslam::system_testing {

inline std::string OrbVocabularyPath() {
  return dfslam::testing::SourceDir() + "/Vocabulary/orb.dfvoc";
}

// The suite's tum_handheld spec cut to `num_frames`; with `stereo`, a right camera (baseline
// bf / fx = 7.6 cm) is rendered too (the left images are the same either way).
inline synth::SequenceSpec HandheldSpec(int num_frames, bool stereo = false) {
  synth::SequenceSpec spec = synth::GetSuiteSequence("tum_handheld");
  spec.num_frames = num_frames;
  spec.stereo = stereo;
  return spec;
}

// Writes the ORB-SLAM2 settings of the rendered TUM camera (640x480, RGB-D keys; with `stereo`
// also the identity LEFT/RIGHT rectification block and ThDepth 35) to `path`, with `extra`
// appended (e.g. "Vocabulary.path: ...\n").
inline void WriteTumSettings(const std::string& path, const std::string& extra = "",
                             bool stereo = false) {
  dfslam::testing::WriteTextFile(path, synth::MakeOrbSlamSettings(HandheldSpec(1, stereo)) + extra);
}

// A rendered stereo sequence in memory: colour images (BGR) of both cameras, TUM depth of the
// left one (CV_16UC1), ground truth of the left camera.
struct RenderedSequence {
  std::vector<synth::SyntheticFrame> frames;
  Trajectory ground_truth;
};

// Renders the first `num_frames` stereo frames of tum_handheld once per process and keeps them.
inline const RenderedSequence& HandheldSequence(int num_frames) {
  static std::unique_ptr<RenderedSequence> cached;
  if (cached == nullptr || static_cast<int>(cached->frames.size()) != num_frames) {
    cached = std::make_unique<RenderedSequence>();
    const synth::SyntheticSequence sequence(HandheldSpec(num_frames, /*stereo=*/true));
    for (int i = 0; i < num_frames; ++i) cached->frames.push_back(sequence.RenderFrame(i));
    cached->ground_truth = sequence.GroundTruth();
  }
  return *cached;
}

// FNV-1a digest of every pixel of the cached HandheldSequence(num_frames) (colour, right image,
// TUM depth). The cache is shared by every test of the binary (and by --gtest_repeat
// iterations): a test that writes into a cv::Mat header sharing its pixels changes the input of
// all later tests; suites compare this digest before and after.
inline uint64_t HandheldSequenceDigest(int num_frames) {
  uint64_t h = 1469598103934665603ull;
  auto add = [&h](const cv::Mat& m) {
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    const auto* p = c.ptr<uint8_t>();
    const size_t n = c.total() * c.elemSize();
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  for (const auto& frame : HandheldSequence(num_frames).frames) {
    add(frame.image);
    add(frame.right_image);
    add(frame.depth_tum);
  }
  return h;
}

}  // namespace dfslam::system_testing

#endif  // DFSLAM_TESTS_SYSTEM_SYSTEM_TEST_SUPPORT_H_
