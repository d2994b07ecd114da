// Loop-closing acceptance on RENDERED images (shortened for CTest): the suite's tum_loop room and
// camera (RGB-D, deterministic System), with the trajectory closing its ellipse at 60% of the
// sequence instead of 90% (the suite's 1.5 s revisit holds only two keyframes, fewer than the 3
// consecutive consistent keyframes detection needs; see docs/loop_closing.md), every 2nd frame
// (ORB) / 3rd frame (TFeat). Loop closing on and off see the same frames; the loop must be
// detected and closed and the ATE must drop by at least 30%. The full-length measurement for both
// descriptors is tools/dfslam_loop_benchmark (numbers in docs/loop_closing.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "dfslam/system/system.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

struct LoopRun {
  double ate = 0.0;
  SystemStats stats;
};

struct Comparison {
  LoopRun on, off;
};

Comparison RunBoth(DescriptorType descriptor, int step, int features) {
  synth::SequenceSpec spec = synth::GetSuiteSequence("tum_loop");
  spec.motion.loop_fraction = 0.6;
  const synth::SyntheticSequence sequence(spec);
  dfslam::testing::TempDir dir;
  const std::string settings = dir.File("tum_loop.yaml");
  dfslam::testing::WriteTextFile(
      settings, synth::MakeOrbSlamSettings(spec) +
                    "ORBextractor.nFeatures: " + std::to_string(features) + "\n");
  const std::string source = dfslam::testing::SourceDir();
  const bool orb = descriptor == DescriptorType::kOrb;
  std::vector<std::unique_ptr<System>> systems;
  for (bool loop : {true, false}) {
    SystemOptions options;
    options.settings_path = settings;
    options.vocabulary_path = source + (orb ? "/Vocabulary/orb.dfvoc" : "/Vocabulary/tfeat.dfvoc");
    options.descriptor = descriptor;
    if (!orb) options.descriptor_model = source + "/models/tfeat.onnx";
    options.sensor = SensorType::kRgbd;
    options.deterministic = true;
    options.loop_closing = loop;
    systems.push_back(std::make_unique<System>(options));
  }
  for (int i = 0; i < spec.num_frames; i += step) {
    const synth::SyntheticFrame frame = sequence.RenderFrame(i);
    for (auto& s : systems) s->TrackRGBD(frame.image, frame.depth_tum, frame.timestamp);
  }
  Comparison c;
  LoopRun* runs[2] = {&c.on, &c.off};
  for (int k = 0; k < 2; ++k) {
    systems[k]->Shutdown();
    eval::AteOptions ate;
    ate.alignment = eval::AlignmentType::kSE3;
    ate.association.max_difference = 0.005;
    runs[k]->ate = eval::ComputeAte(sequence.GroundTruth(), systems[k]->FrameTrajectory(), ate)
                       .errors.rmse;
    runs[k]->stats = systems[k]->stats();
  }
  std::printf("LOOP_RENDERED %s step %d: ATE loop on %.4f m (loops closed %d, keyframes %d), off "
              "%.4f m (keyframes %d)\n",
              DescriptorTypeName(descriptor), step, c.on.ate, c.on.stats.loops_closed,
              c.on.stats.num_keyframes, c.off.ate, c.off.stats.num_keyframes);
  return c;
}

void ExpectLoopGain(const Comparison& c) {
  EXPECT_EQ(c.on.stats.frames_tracked, c.on.stats.frames);
  EXPECT_GE(c.on.stats.loops_detected, 1);
  EXPECT_GE(c.on.stats.loops_closed, 1);
  EXPECT_EQ(c.off.stats.loops_closed, 0);
  EXPECT_GE(c.on.stats.global_ba_completed, 1);
  EXPECT_LT(c.on.ate, 0.7 * c.off.ate) << "loop closing must lower the ATE by >= 30%";
}

TEST(LoopRendered, OrbTumLoopClosesAndLowersAte) {
  ExpectLoopGain(RunBoth(DescriptorType::kOrb, /*step=*/2, /*features=*/1000));
}

TEST(LoopRendered, TFeatTumLoopClosesAndLowersAte) {
  ExpectLoopGain(RunBoth(DescriptorType::kTFeat, /*step=*/3, /*features=*/700));
}

}  // namespace
}  // namespace dfslam
