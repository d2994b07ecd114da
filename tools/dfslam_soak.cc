// dfslam_soak: a long threaded run on a rendered loop sequence, lap after lap, sampling the
// process's resident memory, the per-frame tracking time and the map size (docs/benchmarks.md,
// "Soak"). One lap of the suite's loop sequence (its ellipse closing exactly at the lap's end,
// so laps join without a jump) is rendered once, before the run, on every core, into PNG files
// of a scratch folder (removed at the end); frame i reads lap frame i mod lap_frames and is
// tracked at time i / rate. Files rather than memory: the process's resident memory is what
// the soak measures. A thin main() over dfslam::synth and dfslam::System.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>
#include <vector>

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
    R"(dfslam_soak: memory, tracking time and map size over a long threaded run.

usage:
  dfslam_soak --sensor mono|stereo|rgbd [options]

options:
  --sensor S          mono, rgbd (tum_loop) or stereo (euroc_loop); required
  --frames N          frames to track (default 20000)
  --lap-frames N      frames per lap of the loop (default: the suite sequence's, 450 / 400)
  --sample-every N    frames between samples (default 500)
  --descriptor D      orb | tfeat (default orb)
  --source-dir DIR    repository root holding Vocabulary/ and models/ (default .)
  --csv FILE          also write the samples as CSV
  --scratch DIR       folder for the rendered lap (PNG files, about 0.3-0.5 MB a frame; created
                      and removed by the run; default: a new folder in the system's temp folder)
  --help              this text

The lap is rendered before the run starts (about 60 ms a frame per core), so the frames cost
only a PNG read during the run, which is not part of the timed tracking call.

Output: one line per sample, "SAMPLE frame=<n> rss_mb=<MB> track_ms=<mean of the window>
keyframes=<n> points=<n> tracked=<n>", then "SUMMARY" with the RSS growth from the first sample
after lap 1 to the last, the least-squares slope of the windows' tracking time (ms per 1000
frames) and the run's counts. Exit 0 when the run finished, 1 on an error.
)";

struct Args {
  std::string sensor;
  int frames = 20000;
  int lap_frames = 0;
  int sample_every = 500;
  std::string descriptor = "orb";
  std::string source_dir = ".";
  std::string csv;
  std::string scratch;
};

int IntOf(const std::string& option, const std::string& text) {
  int v = 0;
  if (!dfslam::ParseInt(text, &v) || v < 1) {
    throw dfslam::InvalidArgument(option + ": expected a positive integer, got '" + text + "'");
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
    } else if (a == "--sensor") {
      args.sensor = value(&i);
    } else if (a == "--frames") {
      args.frames = IntOf(a, value(&i));
    } else if (a == "--lap-frames") {
      args.lap_frames = IntOf(a, value(&i));
    } else if (a == "--sample-every") {
      args.sample_every = IntOf(a, value(&i));
    } else if (a == "--descriptor") {
      args.descriptor = value(&i);
    } else if (a == "--source-dir") {
      args.source_dir = value(&i);
    } else if (a == "--csv") {
      args.csv = value(&i);
    } else if (a == "--scratch") {
      args.scratch = value(&i);
    } else {
      throw dfslam::InvalidArgument("unknown option " + a + " (see --help)");
    }
  }
  if (args.sensor != "mono" && args.sensor != "stereo" && args.sensor != "rgbd") {
    throw dfslam::InvalidArgument("--sensor must be mono, stereo or rgbd");
  }
  if (args.descriptor != "orb" && args.descriptor != "tfeat") {
    throw dfslam::InvalidArgument("--descriptor must be orb or tfeat");
  }
  return args;
}

// Resident set size of this process in MB (VmRSS of /proc/self/status).
double ResidentMb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return 0.0;
}

struct Sample {
  int frame = 0;
  double rss_mb = 0.0;
  double track_ms = 0.0;  // mean over the window ending at `frame`
  int keyframes = 0, points = 0, tracked = 0;
};

// Least-squares slope of y over x.
double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double d = n * sxx - sx * sx;
  return d > 0 ? (n * sxy - sx * sy) / d : 0.0;
}

std::unique_ptr<dfslam::System> MakeSystem(const Args& args, const std::string& settings_path) {
  dfslam::SystemOptions options;
  options.settings_path = settings_path;
  const bool orb = args.descriptor == "orb";
  options.vocabulary_path =
      args.source_dir + (orb ? "/Vocabulary/orb.dfvoc" : "/Vocabulary/tfeat.dfvoc");
  options.descriptor = orb ? dfslam::DescriptorType::kOrb : dfslam::DescriptorType::kTFeat;
  if (!orb) options.descriptor_model = args.source_dir + "/models/tfeat.onnx";
  options.sensor = args.sensor == "mono"     ? dfslam::SensorType::kMonocular
                   : args.sensor == "stereo" ? dfslam::SensorType::kStereo
                                             : dfslam::SensorType::kRgbd;
  options.deterministic = false;  // the soak runs the worker threads
  return std::make_unique<dfslam::System>(options);
}

void PrintSummary(const Args& args, const std::vector<Sample>& samples, int lap_frames) {
  std::vector<double> x, y;
  for (const Sample& s : samples) {
    x.push_back(s.frame / 1000.0);
    y.push_back(s.track_ms);
  }
  // RSS growth after the first lap (the map is built during lap 1; later laps revisit it).
  size_t first = 0;
  while (first + 1 < samples.size() && samples[first].frame < lap_frames) ++first;
  const Sample& last = samples.back();
  std::printf(
      "SUMMARY sensor=%s descriptor=%s frames=%d lap_frames=%d rss_first_mb=%.1f "
      "rss_after_lap1_mb=%.1f rss_last_mb=%.1f rss_growth_after_lap1_mb=%.1f "
      "track_ms_slope_per_1000_frames=%.4f keyframes=%d points=%d tracked=%d\n",
      args.sensor.c_str(), args.descriptor.c_str(), last.frame, lap_frames, samples[0].rss_mb,
      samples[first].rss_mb, last.rss_mb, last.rss_mb - samples[first].rss_mb, Slope(x, y),
      last.keyframes, last.points, last.tracked);
}

// The rendered lap on disk: <dir>/<k>_left.png (and _right / _depth), timestamps in memory.
struct LapFiles {
  std::string dir;
  std::vector<double> timestamps;
  std::string Path(int k, const char* part) const {
    return dir + "/" + std::to_string(k) + "_" + part + ".png";
  }
};

void WritePng(const std::string& path, const cv::Mat& image) {
  if (!cv::imwrite(path, image)) throw dfslam::FileError(path + ": cannot write the rendered frame");
}

cv::Mat ReadPng(const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw dfslam::FileError(path + ": cannot read the rendered frame back");
  return image;
}

LapFiles RenderLap(const Args& args, const dfslam::synth::SyntheticSequence& sequence,
                   const std::string& dir) {
  LapFiles lap;
  lap.dir = dir;
  const int n = sequence.num_frames();
  lap.timestamps.resize(n);
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::string error;
  auto work = [&]() {
    try {
      for (int k = next++; k < n && !failed; k = next++) {
        const dfslam::synth::SyntheticFrame frame = sequence.RenderFrame(k);
        lap.timestamps[k] = frame.timestamp;
        WritePng(lap.Path(k, "left"), frame.image);
        if (args.sensor == "stereo") WritePng(lap.Path(k, "right"), frame.right_image);
        if (args.sensor == "rgbd") WritePng(lap.Path(k, "depth"), frame.depth_tum);
      }
    } catch (const std::exception& e) {
      if (!failed.exchange(true)) error = e.what();
    }
  };
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(work);
  work();
  for (std::thread& w : workers) w.join();
  if (failed) throw dfslam::FileError(error);
  return lap;
}

std::vector<Sample> RunSoak(const Args& args, const dfslam::synth::SyntheticSequence& sequence,
                            const LapFiles& files, dfslam::System* system) {
  const int lap = sequence.num_frames();
  const double period = 1.0 / sequence.spec().rate_hz;
  std::vector<Sample> samples;
  double window_ms = 0.0;
  for (int i = 0; i < args.frames; ++i) {
    const int k = i % lap;
    const cv::Mat image = ReadPng(files.Path(k, "left"));
    const cv::Mat second = args.sensor == "stereo" ? ReadPng(files.Path(k, "right"))
                           : args.sensor == "rgbd" ? ReadPng(files.Path(k, "depth"))
                                                   : cv::Mat();
    const double t = files.timestamps[k] + (i / lap) * lap * period;
    const dfslam::Timer timer;
    if (args.sensor == "stereo") {
      system->TrackStereo(image, second, t);
    } else if (args.sensor == "rgbd") {
      system->TrackRGBD(image, second, t);
    } else {
      system->TrackMonocular(image, t);
    }
    window_ms += timer.ElapsedSeconds() * 1000.0;
    if ((i + 1) % args.sample_every == 0 || i + 1 == args.frames) {
      const dfslam::SystemStats s = system->stats();
      const int window = (i % args.sample_every) + 1;
      samples.push_back({i + 1, ResidentMb(), window_ms / window, s.num_keyframes, s.num_map_points,
                         s.frames_tracked});
      window_ms = 0.0;
      const Sample& p = samples.back();
      std::printf("SAMPLE frame=%d rss_mb=%.1f track_ms=%.2f keyframes=%d points=%d tracked=%d\n",
                  p.frame, p.rss_mb, p.track_ms, p.keyframes, p.points, p.tracked);
      std::fflush(stdout);
    }
  }
  return samples;
}

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    const Args args = Parse(argc, argv);
    dfslam::synth::SequenceSpec spec =
        dfslam::synth::GetSuiteSequence(args.sensor == "stereo" ? "euroc_loop" : "tum_loop");
    if (args.lap_frames > 0) spec.num_frames = args.lap_frames;
    spec.motion.loop_fraction = 1.0;  // the ellipse closes at the lap's end: laps join smoothly
    spec.stereo = args.sensor == "stereo";
    const dfslam::synth::SyntheticSequence sequence(spec);
    const std::string settings_path = (std::filesystem::temp_directory_path() /
                                       ("dfslam_soak_" + std::to_string(::getpid()) + ".yaml"))
                                          .string();
    dfslam::WriteFileAtomically(settings_path, dfslam::synth::MakeOrbSlamSettings(spec));
    std::unique_ptr<dfslam::System> system = MakeSystem(args, settings_path);
    std::filesystem::remove(settings_path);
    const std::string scratch =
        !args.scratch.empty() ? args.scratch
                              : (std::filesystem::temp_directory_path() /
                                 ("dfslam_soak_lap_" + std::to_string(::getpid())))
                                    .string();
    if (std::filesystem::exists(scratch)) {
      throw dfslam::InvalidArgument("--scratch " + scratch +
                                    ": exists already (the run creates and removes it)");
    }
    std::filesystem::create_directories(scratch);
    // The scratch folder goes whatever happens (it holds only what this run rendered).
    struct RemoveOnExit {
      std::string dir;
      ~RemoveOnExit() {
        std::error_code ignored;
        std::filesystem::remove_all(dir, ignored);
      }
    } remove_scratch{scratch};
    const dfslam::Timer render_timer;
    const LapFiles files = RenderLap(args, sequence, scratch);
    std::fprintf(stderr, "dfslam_soak: rendered the %d-frame lap in %.1f s into %s\n",
                 sequence.num_frames(), render_timer.ElapsedSeconds(), scratch.c_str());
    const std::vector<Sample> samples = RunSoak(args, sequence, files, system.get());
    system->Shutdown();
    if (!args.csv.empty()) {
      std::string text = "frame,rss_mb,track_ms,keyframes,points,tracked\n";
      for (const Sample& s : samples) {
        text += std::to_string(s.frame) + "," + std::to_string(s.rss_mb) + "," +
                std::to_string(s.track_ms) + "," + std::to_string(s.keyframes) + "," +
                std::to_string(s.points) + "," + std::to_string(s.tracked) + "\n";
      }
      dfslam::WriteFileAtomically(args.csv, text);
    }
    PrintSummary(args, samples, spec.num_frames);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dfslam_soak: %s\n", e.what());
    return 1;
  }
}
