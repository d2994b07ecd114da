// dfslam_loop_benchmark: the loop-closing acceptance measurement. Renders a suite loop sequence
// (tum_loop / euroc_loop) in memory and feeds every frame to several dfslam::System instances at
// once (loop closing on / off, ORB / TFeat), then prints the ATE of each and the loop statistics.
// A thin main() over dfslam::synth, dfslam::System and dfslam::eval; see --help and
// docs/loop_closing.md.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "dfslam/eval/ate.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "dfslam/system/system.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace {

constexpr const char* kUsage =
    R"(dfslam_loop_benchmark: ATE with loop closing on and off on a rendered loop sequence.

usage:
  dfslam_loop_benchmark [options]

options:
  --sequence NAME     tum_loop (RGB-D, 450 frames) | euroc_loop (stereo, 400 frames); default
                      tum_loop
  --descriptor D      orb | tfeat | both (default both)
  --frames N          render only the first N frames of the sequence (default 0: all)
  --step K            use every K-th frame (default 1); the trajectory keeps its speed, so K > 1
                      means larger motion between frames
  --features N        ORBextractor.nFeatures (default 0: the settings' 1000)
  --loop-fraction F   the trajectory closes its ellipse at this fraction of the sequence and then
                      repeats its start (suite: 0.9; (0.2, 1])
  --threaded          run the worker threads (default: deterministic, workers inline)
  --source-dir DIR    repository root holding Vocabulary/ and models/ (default: the current
                      directory)
  --help              this text

Each frame is rendered once and given to every System (ORB on/off, TFeat on/off). Output: one
line per run, "LOOP <sequence> <descriptor> loop=<on|off> ate=<m> tracked=<n>/<n> keyframes=<n>
loops_detected=<n> loops_closed=<n> gba=<completed>/<aborted> median_ms=<ms>", then the ATE
reduction per descriptor. ATE: RMSE after SE3 alignment of the frame trajectory.
)";

struct Args {
  std::string sequence = "tum_loop";
  std::string descriptor = "both";
  int frames = 0;
  int step = 1;
  int features = 0;
  double loop_fraction = 0.0;  // 0: the suite's
  bool threaded = false;
  std::string source_dir = ".";
};

// Whole text as a number, else InvalidArgument naming the option (std::stoi accepted "12abc"
// and said only "stoi" for "abc").
int IntOf(const std::string& option, const std::string& text) {
  int v = 0;
  if (!dfslam::ParseInt(text, &v)) {
    throw dfslam::InvalidArgument(option + ": expected an integer, got '" + text + "'");
  }
  return v;
}

double RealOf(const std::string& option, const std::string& text) {
  double v = 0.0;
  if (!dfslam::ParseDouble(text, &v)) {
    throw dfslam::InvalidArgument(option + ": expected a number, got '" + text + "'");
  }
  return v;
}

Args Parse(int argc, char** argv) {
  Args args;
  auto value = [&](int* i) -> std::string {
    if (*i + 1 >= argc) throw dfslam::InvalidArgument(std::string(argv[*i]) + " needs a value");
    return argv[++*i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--sequence") {
      args.sequence = value(&i);
    } else if (a == "--descriptor") {
      args.descriptor = value(&i);
    } else if (a == "--frames") {
      args.frames = IntOf(a, value(&i));
    } else if (a == "--step") {
      args.step = IntOf(a, value(&i));
    } else if (a == "--features") {
      args.features = IntOf(a, value(&i));
    } else if (a == "--loop-fraction") {
      args.loop_fraction = RealOf(a, value(&i));
    } else if (a == "--threaded") {
      args.threaded = true;
    } else if (a == "--source-dir") {
      args.source_dir = value(&i);
    } else {
      throw dfslam::InvalidArgument("unknown option " + a + " (see --help)");
    }
  }
  if (args.sequence != "tum_loop" && args.sequence != "euroc_loop") {
    throw dfslam::InvalidArgument("--sequence must be tum_loop or euroc_loop");
  }
  if (args.descriptor != "orb" && args.descriptor != "tfeat" && args.descriptor != "both") {
    throw dfslam::InvalidArgument("--descriptor must be orb, tfeat or both");
  }
  if (args.step < 1 || args.frames < 0 || args.features < 0) {
    throw dfslam::InvalidArgument("--step must be >= 1, --frames and --features >= 0");
  }
  return args;
}

struct Run {
  dfslam::DescriptorType descriptor;
  bool loop_closing;
  std::unique_ptr<dfslam::System> system;
};

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    const Args args = Parse(argc, argv);
    dfslam::synth::SequenceSpec spec = dfslam::synth::GetSuiteSequence(args.sequence);
    if (args.frames > 0) spec.num_frames = args.frames;
    if (args.loop_fraction > 0.0) spec.motion.loop_fraction = args.loop_fraction;
    const bool stereo = args.sequence == "euroc_loop";
    spec.stereo = stereo;
    const dfslam::synth::SyntheticSequence sequence(spec);

    const std::string settings_path =
        (std::filesystem::temp_directory_path() /
         ("dfslam_loop_benchmark_" + std::to_string(::getpid()) + ".yaml"))
            .string();
    std::string settings = dfslam::synth::MakeOrbSlamSettings(spec);
    if (args.features > 0) settings += "ORBextractor.nFeatures: " + std::to_string(args.features) + "\n";
    dfslam::WriteFileAtomically(settings_path, settings);

    std::vector<Run> runs;
    std::vector<dfslam::DescriptorType> descriptors;
    if (args.descriptor != "tfeat") descriptors.push_back(dfslam::DescriptorType::kOrb);
    if (args.descriptor != "orb") descriptors.push_back(dfslam::DescriptorType::kTFeat);
    for (dfslam::DescriptorType d : descriptors) {
      for (bool loop : {true, false}) {
        dfslam::SystemOptions options;
        options.settings_path = settings_path;
        const bool orb = d == dfslam::DescriptorType::kOrb;
        options.vocabulary_path = args.source_dir + (orb ? "/Vocabulary/orb.dfvoc" : "/Vocabulary/tfeat.dfvoc");
        options.descriptor = d;
        if (!orb) options.descriptor_model = args.source_dir + "/models/tfeat.onnx";
        options.sensor = stereo ? dfslam::SensorType::kStereo : dfslam::SensorType::kRgbd;
        options.deterministic = !args.threaded;
        options.loop_closing = loop;
        runs.push_back({d, loop, std::make_unique<dfslam::System>(options)});
      }
    }
    const dfslam::Timer timer;
    int used = 0;
    for (int i = 0; i < spec.num_frames; i += args.step, ++used) {
      const dfslam::synth::SyntheticFrame frame = sequence.RenderFrame(i);
      for (Run& run : runs) {
        if (stereo) {
          run.system->TrackStereo(frame.image, frame.right_image, frame.timestamp);
        } else {
          run.system->TrackRGBD(frame.image, frame.depth_tum, frame.timestamp);
        }
      }
      if (used % 50 == 0) {
        std::fprintf(stderr, "frame %d / %d (%.0f s)\n", i, spec.num_frames, timer.ElapsedSeconds());
      }
    }
    std::filesystem::remove(settings_path);

    std::vector<double> ate(runs.size(), 0.0);
    for (size_t r = 0; r < runs.size(); ++r) {
      Run& run = runs[r];
      run.system->Shutdown();
      const dfslam::SystemStats s = run.system->stats();
      dfslam::eval::AteOptions ate_options;
      ate_options.alignment = dfslam::eval::AlignmentType::kSE3;
      ate_options.association.max_difference = 0.005;
      ate[r] = dfslam::eval::ComputeAte(sequence.GroundTruth(), run.system->FrameTrajectory(),
                                        ate_options)
                   .errors.rmse;
      std::printf(
          "LOOP %s %s loop=%s ate=%.6f tracked=%d/%d keyframes=%d loops_detected=%d "
          "loops_closed=%d gba=%d/%d median_ms=%.1f\n",
          args.sequence.c_str(), dfslam::DescriptorTypeName(run.descriptor),
          run.loop_closing ? "on" : "off", ate[r], s.frames_tracked, s.frames, s.num_keyframes,
          s.loops_detected, s.loops_closed, s.global_ba_completed, s.global_ba_aborted,
          s.tracking_ms.median);
    }
    for (size_t r = 0; r + 1 < runs.size(); r += 2) {
      std::printf("REDUCTION %s %s: ATE %.6f (loop on) vs %.6f (off): %.1f%% lower\n",
                  args.sequence.c_str(), dfslam::DescriptorTypeName(runs[r].descriptor), ate[r],
                  ate[r + 1], 100.0 * (1.0 - ate[r] / ate[r + 1]));
    }
    std::printf("frames used %d (step %d), %.1f s\n", used, args.step, timer.ElapsedSeconds());
    return 0;
  } catch (const dfslam::Error& e) {
    std::fprintf(stderr, "dfslam_loop_benchmark: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dfslam_loop_benchmark: %s\n", e.what());
    return 1;
  }
}
