// dfslam_synth: renders a named synthetic sequence (exact ground truth) into a folder in the TUM
// or EuRoC layout, and measures the realism statistics of images. A thin main() over
// dfslam::synth; see --help and docs/synth.md.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "dfslam/io/parse_number.h"
#include "dfslam/synth/realism.h"
#include "dfslam/synth/sequence.h"
#include "dfslam/synth/writer.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"
#include "tool_main.h"

namespace {

namespace fs = std::filesystem;
using namespace dfslam::synth;

constexpr const char* kUsage = R"(dfslam_synth: rendered sequences with exact ground truth.

usage:
  dfslam_synth --sequence NAME --out DIR [options]   render a sequence into DIR
  dfslam_synth --list                                list the named sequences
  dfslam_synth --stats PATH [PATH ...]               realism statistics of PNG images

what to render:
  --sequence NAME         a named sequence of the suite (see --list); it fixes scene, camera,
                          trajectory, photometric effects, frame count, rate and seed
  --out DIR               output folder; created if missing. An existing non-empty folder is
                          refused unless --overwrite (nothing is ever deleted)
  --overwrite             write into an existing non-empty folder (same-named files replaced)
  --frames N              number of frames (default: the sequence's own, a few hundred).
                          Fewer frames render the beginning of the same trajectory; more frames
                          stretch the loop and the corridor (slower) so that the loop still
                          closes and the corridor is not left, and extend the others
  --seed S                seed (default: the sequence's own); same seed -> identical bytes
  --layout tum|euroc      folder layout (default: the sequence's own). TUM: rgb/ depth/ rgb.txt
                          depth.txt associations.txt groundtruth.txt. EuRoC: mav0/cam0 (cam1 for
                          stereo) with data.csv and sensor.yaml, mav0/state_groundtruth_estimate0
  --depth / --no-depth    EuRoC layout: also write mav0/depth0 (16-bit, depth * 5000) or not
                          (default: yes for tum_*, no for euroc_*). The TUM layout always has depth
  --rate HZ               frame rate (default: 30 for tum_*, 20 for euroc_*)
  --colour / --gray       RGB or gray textures and images (default: colour for tum_*, gray
                          for euroc_*); --color and --grey are accepted too

photometric effects (each with a strength; 0 switches it off):
  --no-noise              no sensor noise (same as --noise 0)
  --noise S               sensor noise strength: shot + read noise times S (default 1)
  --illumination S        exposure changes: slow gain ramps and sudden gain / offset steps,
                          plus a moving spatial gradient of 0.3 * S across the image (default 0,
                          1 for tum_illumination)
  --gradient S            the spatial illumination gradient alone (fraction per image width)
  --blur S                motion blur: exposure time as a fraction of the frame interval, in
                          [0, 1] (default 0, 0.5 for tum_fast); sub-frames are averaged
  --vignetting V          darkening at the image corners, in [0, 0.9] (default 0.15 tum, 0.25 euroc)
  --optics-blur SIGMA     Gaussian point spread of the lens in pixels (default 0.55)
  --gain G                nominal exposure: pixel = 255 * G * radiance (default 0.85)

scene, motion and rendering:
  --speed S               speed of the trajectory's low-frequency motion (default 1)
  --shake S               multiplies the hand-held shake amplitude (default 1; 0 = no shake)
  --texel-size M          texture resolution in metres per texel (default 0.003)
  --contrast S            multiplies the contrast of all procedural textures (default 1)
  --texture-image FILE    map an image file onto a surface instead of a procedural texture
                          (repeat for more surfaces; surface i gets the i-th image)
  --supersample N         render N x N samples per pixel (default 1; edges are always
                          anti-aliased with 2 x 2 samples)
  --anisotropy N          anisotropic texture filtering taps (default 8; 1 = trilinear)
  --threads N             render threads (default 2)
  --png-compression L     zlib level 0..9 of the written PNGs (default 1)

other:
  --stats PATH ...        print FAST corner counts (thresholds 20 and 7, non-max suppression)
                          and Sobel gradient-magnitude percentiles (50/90/99) of each PNG given
                          (files or folders), then their mean / min / max. This is how
                          tests/data/realism_reference.txt was measured
  --quiet                 no progress output
  --help                  this text

exit status: 0 on success, 1 on any error (the message names the file or option).
)";

struct Args {
  std::string sequence, out;
  bool list = false, overwrite = false, quiet = false;
  std::vector<std::string> stats;
};

[[noreturn]] void Fail(const std::string& message) {
  throw dfslam::InvalidArgument(message + " (see --help)");
}

double ParseNumber(const std::string& option, const std::string& value) {
  double v = 0.0;
  if (!dfslam::ParseDouble(value, &v)) {
    Fail("option " + option + ": expected a number, got '" + value + "'");
  }
  return v;
}

int ParseInt(const std::string& option, const std::string& value) {
  int v = 0;
  if (!dfslam::ParseInt(value, &v)) {
    Fail("option " + option + ": expected an integer, got '" + value + "'");
  }
  return v;
}

// Options that modify the spec are applied in order after --sequence has chosen the base.
using Modifier = std::function<void(SequenceSpec&)>;
using NumberSetter = void (*)(SequenceSpec&, double);
using FlagSetter = void (*)(SequenceSpec&);

// Options without a value.
const std::map<std::string, FlagSetter>& Flags() {
  static const std::map<std::string, FlagSetter> flags = {
      {"--depth", [](SequenceSpec& s) { s.write_depth = true; }},
      {"--no-depth", [](SequenceSpec& s) { s.write_depth = false; }},
      {"--colour", [](SequenceSpec& s) { s.scene.colour = true; }},
      {"--color", [](SequenceSpec& s) { s.scene.colour = true; }},
      {"--gray", [](SequenceSpec& s) { s.scene.colour = false; }},
      {"--grey", [](SequenceSpec& s) { s.scene.colour = false; }},
      {"--no-noise", [](SequenceSpec& s) { s.photometric.noise_strength = 0.0; }},
  };
  return flags;
}

// Options with a number; integer ones are listed in IntegerOptions().
const std::map<std::string, NumberSetter>& NumberOptions() {
  static const std::map<std::string, NumberSetter> options = {
      {"--frames", [](SequenceSpec& s, double v) { s.num_frames = static_cast<int>(v); }},
      {"--rate", [](SequenceSpec& s, double v) { s.rate_hz = v; }},
      {"--noise", [](SequenceSpec& s, double v) { s.photometric.noise_strength = v; }},
      {"--illumination",
       [](SequenceSpec& s, double v) {
         s.photometric.illumination_strength = v;
         s.photometric.gradient_strength = 0.3 * v;
       }},
      {"--gradient", [](SequenceSpec& s, double v) { s.photometric.gradient_strength = v; }},
      {"--blur", [](SequenceSpec& s, double v) { s.photometric.motion_blur = v; }},
      {"--vignetting", [](SequenceSpec& s, double v) { s.photometric.vignetting = v; }},
      {"--optics-blur", [](SequenceSpec& s, double v) { s.photometric.optics_blur_sigma = v; }},
      {"--gain", [](SequenceSpec& s, double v) { s.photometric.gain = v; }},
      {"--speed", [](SequenceSpec& s, double v) { s.motion.speed_scale = v; }},
      {"--shake",
       [](SequenceSpec& s, double v) {
         s.motion.shake_translation *= v;
         s.motion.shake_rotation *= v;
       }},
      {"--texel-size", [](SequenceSpec& s, double v) { s.scene.texel_size = v; }},
      {"--contrast", [](SequenceSpec& s, double v) { s.scene.contrast_scale = v; }},
      {"--supersample",
       [](SequenceSpec& s, double v) { s.render.supersample = static_cast<int>(v); }},
      {"--anisotropy",
       [](SequenceSpec& s, double v) { s.render.max_anisotropy = static_cast<int>(v); }},
      {"--threads", [](SequenceSpec& s, double v) { s.render.num_threads = static_cast<int>(v); }},
  };
  return options;
}

bool IsIntegerOption(const std::string& a) {
  return a == "--frames" || a == "--supersample" || a == "--anisotropy" || a == "--threads";
}

Modifier ParseModifier(const std::string& a, const std::function<std::string()>& next,
                       WriteOptions& write) {
  if (const auto f = Flags().find(a); f != Flags().end()) {
    const FlagSetter set = f->second;
    return [set](SequenceSpec& s) { set(s); };
  }
  if (const auto n = NumberOptions().find(a); n != NumberOptions().end()) {
    const std::string text = next();
    const double v = IsIntegerOption(a) ? ParseInt(a, text) : ParseNumber(a, text);
    const NumberSetter set = n->second;
    return [set, v](SequenceSpec& s) { set(s, v); };
  }
  if (a == "--seed") {
    const std::string v = next();
    int64_t parsed = 0;
    if (!dfslam::ParseInt64(v, &parsed) || parsed < 0) {
      Fail("option --seed: expected a non-negative integer, got '" + v + "'");
    }
    const uint64_t seed = static_cast<uint64_t>(parsed);
    return [seed](SequenceSpec& s) { s.seed = seed; };
  }
  if (a == "--layout") {
    const std::string v = next();
    if (v != "tum" && v != "euroc") Fail("option --layout: expected tum or euroc, got '" + v + "'");
    return [v](SequenceSpec& s) {
      s.layout = v == "tum" ? DatasetLayout::kTum : DatasetLayout::kEuroc;
    };
  }
  if (a == "--texture-image") {
    const std::string v = next();
    return [v](SequenceSpec& s) { s.scene.texture_images.push_back(v); };
  }
  if (a == "--png-compression") {
    write.png_compression = ParseInt(a, next());
    return [](SequenceSpec&) {};
  }
  Fail("unknown option '" + a + "'");
}

std::vector<std::string> CollectPngs(const std::vector<std::string>& paths) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> in_dir;
      for (const auto& e : fs::directory_iterator(p)) {
        if (e.is_regular_file() && e.path().extension() == ".png")
          in_dir.push_back(e.path().string());
      }
      std::sort(in_dir.begin(), in_dir.end());
      files.insert(files.end(), in_dir.begin(), in_dir.end());
    } else if (fs::is_regular_file(p, ec)) {
      files.push_back(p);
    } else {
      throw dfslam::FileError(dfslam::DescribeProblem(p, "", "no such image file or folder"));
    }
  }
  if (files.empty()) throw dfslam::FileError("--stats: no PNG images found in the given paths");
  return files;
}

int PrintStats(const std::vector<std::string>& paths) {
  std::vector<ImageStatistics> all;
  ImageStatistics lo, hi;
  for (const std::string& f : CollectPngs(paths)) {
    const cv::Mat image = cv::imread(f, cv::IMREAD_UNCHANGED);
    if (image.empty()) throw dfslam::FileError(dfslam::DescribeProblem(f, "", "cannot read image"));
    const ImageStatistics s = ComputeImageStatistics(image);
    std::printf("%s %s\n", f.c_str(), FormatStatistics(s).c_str());
    if (all.empty()) lo = hi = s;
    lo.fast20 = std::min(lo.fast20, s.fast20), hi.fast20 = std::max(hi.fast20, s.fast20);
    lo.fast7 = std::min(lo.fast7, s.fast7), hi.fast7 = std::max(hi.fast7, s.fast7);
    lo.gradient_p50 = std::min(lo.gradient_p50, s.gradient_p50),
    hi.gradient_p50 = std::max(hi.gradient_p50, s.gradient_p50);
    lo.gradient_p90 = std::min(lo.gradient_p90, s.gradient_p90),
    hi.gradient_p90 = std::max(hi.gradient_p90, s.gradient_p90);
    lo.gradient_p99 = std::min(lo.gradient_p99, s.gradient_p99),
    hi.gradient_p99 = std::max(hi.gradient_p99, s.gradient_p99);
    lo.mean = std::min(lo.mean, s.mean), hi.mean = std::max(hi.mean, s.mean);
    lo.stddev = std::min(lo.stddev, s.stddev), hi.stddev = std::max(hi.stddev, s.stddev);
    all.push_back(s);
  }
  std::printf("images %zu\nmean %s\nmin  %s\nmax  %s\n", all.size(),
              FormatStatistics(MeanStatistics(all)).c_str(), FormatStatistics(lo).c_str(),
              FormatStatistics(hi).c_str());
  return 0;
}

int Run(int argc, char** argv) {
  Args args;
  WriteOptions write;
  std::vector<Modifier> modifiers;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) Fail("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--list") {
      args.list = true;
    } else if (a == "--sequence") {
      args.sequence = next();
    } else if (a == "--out") {
      args.out = next();
    } else if (a == "--overwrite") {
      args.overwrite = true;
    } else if (a == "--quiet") {
      args.quiet = true;
    } else if (a == "--stats") {
      while (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0)
        args.stats.push_back(argv[++i]);
      if (args.stats.empty()) Fail("option --stats needs at least one image file or folder");
    } else {
      modifiers.push_back(ParseModifier(a, next, write));
    }
  }
  if (args.list) {
    for (const std::string& n : SuiteSequenceNames())
      std::printf("%-18s %s\n", n.c_str(), SuiteSequenceDescription(n).c_str());
    return 0;
  }
  if (!args.stats.empty()) return PrintStats(args.stats);
  if (args.sequence.empty()) Fail("--sequence NAME is required (or --list, --stats)");
  if (args.out.empty()) Fail("--out DIR is required");
  SequenceSpec spec = GetSuiteSequence(args.sequence);
  for (const Modifier& m : modifiers) m(spec);
  write.overwrite = args.overwrite;
  dfslam::Timer timer;
  const bool quiet = args.quiet;
  RenderSequenceToFolder(spec, args.out, write, [&](int done, int total) {
    if (quiet || (done % 10 != 0 && done != total)) return;
    std::fprintf(stderr, "\r%s: %d / %d frames (%.1f frames/s)", spec.name.c_str(), done, total,
                 done / std::max(timer.ElapsedSeconds(), 1e-9));
    if (done == total) std::fputc('\n', stderr);
  });
  if (!quiet) {
    std::fprintf(stderr, "wrote %d frames of '%s' (%s layout, seed %llu) to %s in %.1f s\n",
                 spec.num_frames, spec.name.c_str(), DatasetLayoutName(spec.layout),
                 static_cast<unsigned long long>(spec.seed), args.out.c_str(),
                 timer.ElapsedSeconds());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dfslam::tools::RunToolMain("dfslam_synth", argv, [&] { return Run(argc, argv); });
}
