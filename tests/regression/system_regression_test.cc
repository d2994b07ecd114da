// System-level regression test: short prefixes of rendered suite sequences (exact ground truth)
// run through dfslam::System in deterministic mode (RGB-D) with ORB and with TFeat; the ATE
// (SE3 alignment, RMSE) of each run must not exceed the committed baseline plus its tolerance
// (tests/regression/baseline.txt), and on the illumination sequence TFeat must not be worse than
// ORB by more than the tolerance (the DF-SLAM claim this project tests).
//
// The frames are rendered in memory (dfslam::synth), which gives the same images and depth as
// `dfslam_synth --sequence NAME --frames N` written to PNG and read back, so a failure can be
// reproduced with the rgbd_tum example (docs/benchmarks.md "Regression test").
//
// The TFeat part needs Vocabulary/tfeat.dfvoc; without it that part is skipped with a message.
//
// SystemRegressionReal: the same check on real images, the first 30 of the 51 stereo frames of
// KITTI 06 (ORB and TFeat) and 01 (ORB) in
// ../shared/data/kitti_snippets with the shipped settings (Examples/Stereo/KITTI04-12.yaml,
// KITTI00-02.yaml), deterministic, against poses.txt; skipped with a message without that folder
// (a fresh checkout has none).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/io/datasets.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "dfslam/system/system.h"
#include "dfslam/util/timer.h"
#include "dfslam/util/types.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

// Frames run per sequence (a prefix of the suite sequence; the baseline says the same).
constexpr int kHandheldFrames = 100;
constexpr int kIlluminationFrames = 100;
// Frames of the real KITTI snippets run (of 51): every frame there becomes a keyframe, so the
// whole snippet took over 300 s on a loaded 2-core machine.
constexpr int kKittiFrames = 30;
// Every run must track at least this fraction of the frames and initialise this early.
constexpr double kMinTrackedRatio = 0.9;
constexpr int kMaxInitFrame = 2;

struct BaselineEntry {
  int frames = 0;
  double ate = 0.0;        // RMSE after SE3 alignment, metres
  double tolerance = 0.0;  // accepted increase, metres
};

// The committed baseline, or $DFSLAM_REGRESSION_BASELINE (to try other values).
std::string BaselinePath() {
  const char* env = std::getenv("DFSLAM_REGRESSION_BASELINE");
  return env != nullptr && *env != '\0' ? env : DFSLAM_REGRESSION_BASELINE;
}

// "sequence descriptor frames ate tolerance" per line, '#' comments.
std::map<std::string, BaselineEntry> ReadBaseline() {
  std::map<std::string, BaselineEntry> entries;
  std::ifstream in(BaselinePath());
  EXPECT_TRUE(in.good()) << "cannot read " << BaselinePath();
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string sequence, descriptor;
    BaselineEntry e;
    if (!(fields >> sequence >> descriptor >> e.frames >> e.ate >> e.tolerance)) {
      ADD_FAILURE() << BaselinePath() << ": malformed line '" << line << "'";
      continue;
    }
    sequence += ' ';
    sequence += descriptor;
    entries[sequence] = e;
  }
  return entries;
}

std::string VocabularyPath(DescriptorType type) {
  return testing::SourceDir() + "/Vocabulary/" + DescriptorTypeName(type) + ".dfvoc";
}

bool FileExists(const std::string& path) { return std::ifstream(path).good(); }

// $DFSLAM_REGRESSION_PRECISION (fp32, bf16, int8, auto) as a Descriptor.precision line, to run
// the suite with a reduced-precision TFeat; "" (the default, fp32) otherwise.
std::string PrecisionLine() {
  const char* env = std::getenv("DFSLAM_REGRESSION_PRECISION");
  return env != nullptr && *env != '\0' ? std::string("Descriptor.precision: ") + env + "\n" : "";
}

// A rendered prefix of a suite sequence, held in memory, with its settings file.
class RenderedSequence {
 public:
  RenderedSequence(const std::string& name, int frames) : name_(name) {
    synth::SequenceSpec spec = synth::GetSuiteSequence(name);
    spec.num_frames = frames;
    const synth::SyntheticSequence sequence(spec);
    for (int i = 0; i < frames; ++i) frames_.push_back(sequence.RenderFrame(i));
    ground_truth_ = sequence.GroundTruth();
    settings_path_ = dir_.File("settings.yaml");
    testing::WriteTextFile(settings_path_, synth::MakeOrbSlamSettings(spec) + PrecisionLine());
  }
  const std::string& name() const { return name_; }
  const std::vector<synth::SyntheticFrame>& frames() const { return frames_; }
  const Trajectory& ground_truth() const { return ground_truth_; }
  const std::string& settings_path() const { return settings_path_; }

 private:
  std::string name_;
  testing::TempDir dir_;
  std::vector<synth::SyntheticFrame> frames_;
  Trajectory ground_truth_;
  std::string settings_path_;
};

struct RunResult {
  double ate = 0.0;  // RMSE, SE3 alignment
  int frames = 0;
  int tracked = 0;
  int init_frame = -1;
  int keyframes = 0;
  double median_ms = 0.0;
};

RunResult RunRgbd(const RenderedSequence& sequence, DescriptorType descriptor) {
  SystemOptions options;
  options.settings_path = sequence.settings_path();
  options.vocabulary_path = VocabularyPath(descriptor);
  options.sensor = SensorType::kRgbd;
  options.descriptor = descriptor;
  options.descriptor_model = testing::SourceDir() + "/models/tfeat.onnx";
  options.deterministic = true;
  System slam(options);
  RunResult result;
  for (const synth::SyntheticFrame& frame : sequence.frames()) {
    slam.TrackRGBD(frame.image, frame.depth_tum, frame.timestamp);
    if (result.init_frame < 0 && slam.state() == TrackingState::kOk)
      result.init_frame = frame.index;
  }
  slam.Shutdown();
  const SystemStats stats = slam.stats();
  result.frames = stats.frames;
  result.tracked = stats.frames_tracked;
  result.keyframes = stats.num_keyframes;
  result.median_ms = stats.tracking_ms.median;
  eval::AteOptions ate_options;
  ate_options.alignment = eval::AlignmentType::kSE3;
  result.ate =
      eval::ComputeAte(sequence.ground_truth(), slam.FrameTrajectory(), ate_options).errors.rmse;
  // One parseable line per run: how tests/regression/baseline.txt was measured.
  std::printf(
      "REGRESSION %s %s frames %d ate %.6f tracked %d init %d keyframes %d median_ms %.1f\n",
      sequence.name().c_str(), DescriptorTypeName(descriptor), result.frames, result.ate,
      result.tracked, result.init_frame, result.keyframes, result.median_ms);
  std::fflush(stdout);
  return result;
}

// Checks a run of `n` frames against the baseline entry `key` ("sequence descriptor").
void CheckAgainstBaseline(const std::string& key, const RunResult& r, int n,
                          const std::map<std::string, BaselineEntry>& baseline,
                          BaselineEntry* entry_out) {
  EXPECT_EQ(r.frames, n);
  EXPECT_GE(r.tracked, kMinTrackedRatio * n) << key << ": tracked " << r.tracked << " of " << n;
  EXPECT_GE(r.init_frame, 0) << key << ": never initialised";
  EXPECT_LE(r.init_frame, kMaxInitFrame) << key << ": initialised late";
  const auto it = baseline.find(key);
  if (it == baseline.end()) {
    ADD_FAILURE() << key << ": no entry in " << BaselinePath() << " (measured ATE " << r.ate
                  << " m over " << n << " frames)";
    return;
  }
  *entry_out = it->second;
  EXPECT_EQ(it->second.frames, n) << key << ": the baseline was measured on another frame count";
  EXPECT_LE(r.ate, it->second.ate + it->second.tolerance)
      << key << ": ATE " << r.ate << " m exceeds the baseline " << it->second.ate
      << " m + tolerance " << it->second.tolerance << " m (" << BaselinePath() << ")";
  if (r.ate < it->second.ate - it->second.tolerance) {
    std::printf("NOTE: %s: ATE %.6f m is well below the baseline %.6f m; consider updating %s\n",
                key.c_str(), r.ate, it->second.ate, BaselinePath().c_str());
  }
}

// Runs one descriptor on the sequence and checks it against its baseline entry.
RunResult RunAndCheck(const RenderedSequence& sequence, DescriptorType descriptor,
                      const std::map<std::string, BaselineEntry>& baseline,
                      BaselineEntry* entry_out) {
  const RunResult r = RunRgbd(sequence, descriptor);
  CheckAgainstBaseline(sequence.name() + " " + DescriptorTypeName(descriptor), r,
                       static_cast<int>(sequence.frames().size()), baseline, entry_out);
  return r;
}

void RunSequence(const std::string& name, int frames, bool compare_tfeat_to_orb) {
  const std::map<std::string, BaselineEntry> baseline = ReadBaseline();
  Timer render_timer;
  const RenderedSequence sequence(name, frames);
  std::printf("rendered %s (%d frames) in %.1f s\n", name.c_str(), frames,
              render_timer.ElapsedSeconds());

  BaselineEntry orb_entry, tfeat_entry;
  const RunResult orb = RunAndCheck(sequence, DescriptorType::kOrb, baseline, &orb_entry);
  if (!FileExists(VocabularyPath(DescriptorType::kTFeat))) {
    GTEST_SKIP() << "ORB part checked; TFeat part skipped: "
                 << VocabularyPath(DescriptorType::kTFeat)
                 << " does not exist yet (the TFeat vocabulary is trained separately)";
  }
  const RunResult tfeat = RunAndCheck(sequence, DescriptorType::kTFeat, baseline, &tfeat_entry);
  if (compare_tfeat_to_orb) {
    EXPECT_LE(tfeat.ate, orb.ate + tfeat_entry.tolerance)
        << name << ": TFeat ATE " << tfeat.ate << " m is worse than ORB's " << orb.ate
        << " m by more than the tolerance " << tfeat_entry.tolerance << " m";
  }
}

TEST(SystemRegression, TumHandheldRgbd) { RunSequence("tum_handheld", kHandheldFrames, false); }

TEST(SystemRegression, TumIlluminationRgbdTFeatNotWorseThanOrb) {
  RunSequence("tum_illumination", kIlluminationFrames, true);
}

// A real KITTI stereo snippet (../shared/data/kitti_snippets/<seq>) with the shipped settings,
// deterministic; ATE with SE3 alignment against poses.txt at the times of times.txt.
RunResult RunKittiStereo(const std::string& name, const std::string& dir,
                         const std::string& settings, DescriptorType descriptor) {
  SystemOptions options;
  options.settings_path = testing::SourceDir() + "/Examples/Stereo/" + settings;
  options.vocabulary_path = VocabularyPath(descriptor);
  options.sensor = SensorType::kStereo;
  options.descriptor = descriptor;
  options.descriptor_model = testing::SourceDir() + "/models/tfeat.onnx";
  options.deterministic = true;
  const KittiReader reader(dir, /*stereo=*/true);
  System slam(options);
  RunResult result;
  for (size_t i = 0; i < std::min<size_t>(reader.size(), kKittiFrames); ++i) {
    const DatasetFrame frame = reader.Read(i);
    slam.TrackStereo(frame.image, frame.second, frame.timestamp);
    if (result.init_frame < 0 && slam.state() == TrackingState::kOk)
      result.init_frame = static_cast<int>(i);
  }
  slam.Shutdown();
  const SystemStats stats = slam.stats();
  result.frames = stats.frames;
  result.tracked = stats.frames_tracked;
  result.keyframes = stats.num_keyframes;
  result.median_ms = stats.tracking_ms.median;
  const Trajectory ground_truth = ReadKittiTrajectory(dir + "/poses.txt", dir + "/times.txt");
  eval::AteOptions ate_options;
  ate_options.alignment = eval::AlignmentType::kSE3;
  result.ate = eval::ComputeAte(ground_truth, slam.FrameTrajectory(), ate_options).errors.rmse;
  std::printf(
      "REGRESSION %s %s frames %d ate %.6f tracked %d init %d keyframes %d median_ms %.1f\n",
      name.c_str(), DescriptorTypeName(descriptor), result.frames, result.ate, result.tracked,
      result.init_frame, result.keyframes, result.median_ms);
  std::fflush(stdout);
  return result;
}

void RunRealKitti(const std::string& sequence, const std::string& settings,
                  const std::vector<DescriptorType>& descriptors) {
  const std::optional<std::string> shared = testing::SharedDataDir();
  const std::string dir = shared ? *shared + "/kitti_snippets/" + sequence : "";
  if (!shared || !FileExists(dir + "/poses.txt")) {
    GTEST_SKIP() << "real KITTI " << sequence << " not checked: no "
                 << (shared ? dir : "../shared/data")
                 << " (set DFSLAM_SHARED_DATA or place the validation data beside the checkout)";
  }
  const std::map<std::string, BaselineEntry> baseline = ReadBaseline();
  const std::string name = "kitti_" + sequence + "_stereo";
  for (const DescriptorType d : descriptors) {
    if (d == DescriptorType::kTFeat && !FileExists(VocabularyPath(d))) {
      GTEST_SKIP() << "ORB part checked; TFeat part skipped: " << VocabularyPath(d) << " is absent";
    }
    const RunResult r = RunKittiStereo(name, dir, settings, d);
    BaselineEntry entry;
    CheckAgainstBaseline(name + " " + DescriptorTypeName(d), r, r.frames, baseline, &entry);
    EXPECT_EQ(r.frames, kKittiFrames)
        << name << ": the snippet has 51 frames, of which this runs " << kKittiFrames;
  }
}

TEST(SystemRegressionReal, Kitti06Stereo) {
  RunRealKitti("06", "KITTI04-12.yaml", {DescriptorType::kOrb, DescriptorType::kTFeat});
}

// ORB only: every frame of the highway snippet becomes a keyframe, so a TFeat run would double
// the test's time (about 20 s of CPU per run on this project's 2-core machine).
TEST(SystemRegressionReal, Kitti01StereoOrb) {
  RunRealKitti("01", "KITTI00-02.yaml", {DescriptorType::kOrb});
}

}  // namespace
}  // namespace dfslam
