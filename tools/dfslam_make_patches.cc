// dfslam_make_patches: builds the TFeat training / validation patch files (.dfpatch) from
// photographs (random homography views + photometric changes) and/or HPatches-layout
// sequences, with the runtime FAST detector and patch cutter. A thin main() over
// tools/make_patches/; see --help and docs/training.md.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"
#include "make_patches/dataset_builder.h"
#include "make_patches/patch_dataset.h"
#include "tool_main.h"

namespace {

constexpr const char* kUsage = R"(dfslam_make_patches: TFeat training patches with known correspondences.

usage:
  dfslam_make_patches --images DIR [--images DIR ...] [--hpatches DIR ...] --out DIR [options]

For each source photograph, --scenes random scenes are made: a reference view (a random crop
at a random zoom) and --views - 1 views of the same plane by random homographies (rotation,
scale, perspective, shift), each with random photometric changes. The runtime FAST + quadtree
detector runs on every view; each reference keypoint is mapped into the other views and
matched to a keypoint detected there (radius, octave and angle gates below). A keypoint seen
in at least --min-views views is a point, and every observation's patch is cut with the
runtime patch cutter from its own view's pyramid, at its own detected angle and octave.
Sources are split into training and validation by SOURCE, never by patch.

inputs:
  --images DIR            folder of photographs (png jpg jpeg ppm pgm bmp tif webp; not
                          recursive); repeatable. Source name = file name without extension
  --hpatches DIR          an HPatches-layout sequence (1.ppm .. 6.ppm, H_1_2 .. H_1_6) or a
                          folder of such sequences; repeatable. Each sequence is one source
                          and one scene, with its real images and homographies

output:
  --out DIR               writes DIR/train.dfpatch, DIR/val.dfpatch (when sources are held
                          out) and DIR/summary.tsv (per source: split, scenes, points, patches)
  --val-fraction F        share of sources held out for validation (default 0.1; at least one
                          source when F > 0), chosen at random from --seed
  --val-sources A,B,...   hold out exactly these sources (names) instead

scenes:
  --scenes N              scenes per photograph (default 8)
  --views N               views per scene, the reference included (default 6)
  --width W --height H    view size in pixels (default 640 x 480; capped by the source)
  --max-zoom Z            reference crop zoom limit, view px per source px (default 1.0)
  --max-rotation DEG      in-plane rotation uniform in +-DEG (default 30)
  --min-scale S --max-scale S  view scale relative to the reference, log-uniform (0.6, 1.6)
  --max-perspective F     corner displacement, fraction of the view size (default 0.15)
  --max-shift F           translation, fraction of the view size (default 0.1)
  --no-photometric        no photometric changes on synthetic views
  --hpatches-photometric  also apply photometric changes to HPatches images (default off)
  --max-noise SIGMA       Gaussian noise sigma upper bound, grey levels (default 4)
  --jpeg-probability P    chance of a JPEG round trip per view (default 0.3)
  --blur-probability P    chance of a Gaussian blur per view (default 0.3)

detection and matching:
  --num-features N        detector features per view (default 1000)
  --levels N              pyramid levels (default 8)      --scale-factor F   (default 1.2)
  --fast-threshold T      initial FAST threshold (default 20)
  --min-fast-threshold T  fallback FAST threshold (default 7)
  --match-radius R        max distance between the mapped reference keypoint and the
                          detected one, in level pixels of the detected octave (default 1.5)
  --max-octave-diff N     max |detected - predicted octave| (default 1)
  --max-angle-diff DEG    max |detected - predicted orientation| (default 30)
  --min-views N           observations per point, reference included (default 2)

run:
  --seed N                seed of every random choice (default 1); the output depends only
                          on the inputs, the options and the seed (not on --threads)
  --threads N             worker threads (default 2)
  --dump-views DIR        write the views of the first --dump-scenes scenes as PNG
  --dump-scenes N         (default 4 when --dump-views is given)
  --overwrite             replace train.dfpatch / val.dfpatch / summary.tsv in the output
                          folder (without it, existing ones make the tool stop before any work)
  -q, --quiet             no per-scene progress lines
  -h, --help              this text

Options take their value as the next argument or after '=' (--views=6).
Exit code 0 on success, 1 on any error (bad option, unreadable image, malformed sequence).
)";

class UsageError : public dfslam::Error {
 public:
  using dfslam::Error::Error;
};

struct Args {
  std::vector<std::string> image_dirs;
  std::vector<std::string> hpatches_dirs;
  std::string out_dir;
  dfslam::DatasetBuildOptions build;
  bool quiet = false;
  bool overwrite = false;
  bool help = false;
};

double Number(const std::string& flag, const std::string& text) {
  double v = 0.0;
  if (!dfslam::ParseDouble(text, &v)) throw UsageError(flag + ": expected a number, got '" + text + "'");
  return v;
}

int Integer(const std::string& flag, const std::string& text) {
  int v = 0;
  if (!dfslam::ParseInt(text, &v)) throw UsageError(flag + ": expected an integer, got '" + text + "'");
  return v;
}

std::vector<std::string> SplitComma(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

using Setter = std::function<void(const std::string&, const std::string&, Args*)>;

const std::map<std::string, Setter>& ValueFlags() {
  static const std::map<std::string, Setter> kFlags = {
      {"--images", [](auto&, auto& v, Args* a) { a->image_dirs.push_back(v); }},
      {"--hpatches", [](auto&, auto& v, Args* a) { a->hpatches_dirs.push_back(v); }},
      {"--out", [](auto&, auto& v, Args* a) { a->out_dir = v; }},
      {"--val-fraction", [](auto& f, auto& v, Args* a) { a->build.val_fraction = Number(f, v); }},
      {"--val-sources", [](auto&, auto& v, Args* a) { a->build.val_sources = SplitComma(v); }},
      {"--scenes", [](auto& f, auto& v, Args* a) { a->build.scenes_per_image = Integer(f, v); }},
      {"--views", [](auto& f, auto& v, Args* a) { a->build.views.num_views = Integer(f, v); }},
      {"--width", [](auto& f, auto& v, Args* a) { a->build.views.width = Integer(f, v); }},
      {"--height", [](auto& f, auto& v, Args* a) { a->build.views.height = Integer(f, v); }},
      {"--max-zoom", [](auto& f, auto& v, Args* a) { a->build.views.max_zoom = Number(f, v); }},
      {"--max-rotation", [](auto& f, auto& v, Args* a) { a->build.views.max_rotation_deg = Number(f, v); }},
      {"--min-scale", [](auto& f, auto& v, Args* a) { a->build.views.min_scale = Number(f, v); }},
      {"--max-scale", [](auto& f, auto& v, Args* a) { a->build.views.max_scale = Number(f, v); }},
      {"--max-perspective", [](auto& f, auto& v, Args* a) { a->build.views.max_perspective = Number(f, v); }},
      {"--max-shift", [](auto& f, auto& v, Args* a) { a->build.views.max_shift = Number(f, v); }},
      {"--max-noise", [](auto& f, auto& v, Args* a) { a->build.views.photometric.max_noise_sigma = Number(f, v); }},
      {"--jpeg-probability", [](auto& f, auto& v, Args* a) { a->build.views.photometric.jpeg_probability = Number(f, v); }},
      {"--blur-probability", [](auto& f, auto& v, Args* a) { a->build.views.photometric.blur_probability = Number(f, v); }},
      {"--num-features", [](auto& f, auto& v, Args* a) { a->build.mining.detector.num_features = Integer(f, v); }},
      {"--levels", [](auto& f, auto& v, Args* a) { a->build.mining.detector.pyramid.num_levels = Integer(f, v); }},
      {"--scale-factor", [](auto& f, auto& v, Args* a) { a->build.mining.detector.pyramid.scale_factor = Number(f, v); }},
      {"--fast-threshold", [](auto& f, auto& v, Args* a) { a->build.mining.detector.initial_fast_threshold = Integer(f, v); }},
      {"--min-fast-threshold", [](auto& f, auto& v, Args* a) { a->build.mining.detector.min_fast_threshold = Integer(f, v); }},
      {"--match-radius", [](auto& f, auto& v, Args* a) { a->build.mining.match_radius = Number(f, v); }},
      {"--max-octave-diff", [](auto& f, auto& v, Args* a) { a->build.mining.max_octave_difference = Integer(f, v); }},
      {"--max-angle-diff", [](auto& f, auto& v, Args* a) { a->build.mining.max_angle_difference_deg = Number(f, v); }},
      {"--min-views", [](auto& f, auto& v, Args* a) { a->build.mining.min_views = Integer(f, v); }},
      {"--seed", [](auto& f, auto& v, Args* a) {
         int64_t s = 0;
         if (!dfslam::ParseInt64(v, &s) || s < 0) throw UsageError(f + ": expected an integer >= 0");
         a->build.seed = static_cast<uint64_t>(s);
       }},
      {"--threads", [](auto& f, auto& v, Args* a) { a->build.threads = Integer(f, v); }},
      {"--dump-views", [](auto&, auto& v, Args* a) {
         a->build.dump_dir = v;
         if (a->build.dump_scenes == 0) a->build.dump_scenes = 4;
       }},
      {"--dump-scenes", [](auto& f, auto& v, Args* a) { a->build.dump_scenes = Integer(f, v); }},
  };
  return kFlags;
}

Args ParseArgs(int argc, char** argv) {
  Args args;
  args.build.threads = 2;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::string value;
    bool has_value = false;
    const size_t eq = flag.find('=');
    if (flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    if (flag == "-h" || flag == "--help") {
      args.help = true;
    } else if (flag == "-q" || flag == "--quiet") {
      args.quiet = true;
    } else if (flag == "--overwrite") {
      args.overwrite = true;
    } else if (flag == "--no-photometric") {
      args.build.views.photometric.enabled = false;
    } else if (flag == "--hpatches-photometric") {
      args.build.sequence_photometric = true;
    } else if (auto it = ValueFlags().find(flag); it != ValueFlags().end()) {
      if (!has_value) {
        if (i + 1 >= argc) throw UsageError(flag + ": missing value");
        value = argv[++i];
      }
      it->second(flag, value, &args);
    } else {
      throw UsageError("unknown option '" + flag + "' (see --help)");
    }
  }
  if (args.help) return args;
  if (args.image_dirs.empty() && args.hpatches_dirs.empty()) {
    throw UsageError("give at least one --images or --hpatches folder");
  }
  if (args.out_dir.empty()) throw UsageError("--out is required");
  std::string why;
  if (!args.build.Check(&why)) throw UsageError("invalid options: " + why);
  return args;
}

void WriteSummary(const dfslam::BuiltDatasets& built, const std::string& path) {
  std::ostringstream out;
  out << "source\tsplit\tscenes\tpoints\tpatches\n";
  for (const dfslam::SourceSummary& s : built.sources) {
    out << s.name << '\t' << (s.validation ? "val" : "train") << '\t' << s.scenes << '\t'
        << s.points << '\t' << s.patches << '\n';
  }
  dfslam::WriteFileAtomically(path, out.str());
}

// Output files of a run; a user's earlier dataset is never replaced without --overwrite.
void RefuseToReplaceOutputs(const Args& args) {
  if (args.overwrite) return;
  for (const char* name : {"train.dfpatch", "val.dfpatch", "summary.tsv"}) {
    const std::string path = dfslam::JoinPath(args.out_dir, name);
    if (std::filesystem::exists(path)) {
      throw dfslam::FileError(dfslam::DescribeProblem(
          path, "--out", "exists; pass --overwrite to replace it, or choose another folder"));
    }
  }
}

int Run(const Args& args) {
  RefuseToReplaceOutputs(args);
  const std::vector<dfslam::PatchSource> sources =
      dfslam::ListPatchSources(args.image_dirs, args.hpatches_dirs);
  std::cerr << "dfslam_make_patches: " << sources.size() << " sources, seed " << args.build.seed
            << ", " << args.build.threads << " threads\n";
  if (args.build.threads > 1) cv::setNumThreads(1);  // parallel over scenes instead
  dfslam::Timer timer;
  const dfslam::BuildProgress progress = [&](int done, int total, const std::string& text) {
    if (args.quiet && done != total) return;
    const double elapsed = timer.ElapsedSeconds();
    const double eta = elapsed / done * (total - done);
    std::fprintf(stderr, "[%d/%d] %s (%.0f s, eta %.0f s)\n", done, total, text.c_str(), elapsed,
                 eta);
  };
  const dfslam::BuiltDatasets built = dfslam::BuildPatchDatasets(sources, args.build, progress);
  dfslam::MakeDirectories(args.out_dir);
  const std::string train_path = dfslam::JoinPath(args.out_dir, "train.dfpatch");
  const std::string val_path = dfslam::JoinPath(args.out_dir, "val.dfpatch");
  dfslam::WritePatchDataset(built.train, train_path);
  std::fprintf(stderr, "wrote %s: %lld patches, %lld points, %d scenes\n", train_path.c_str(),
               static_cast<long long>(built.train.num_patches()),
               static_cast<long long>(built.train.num_points), built.train.num_scenes);
  if (built.val.num_points > 0) {
    dfslam::WritePatchDataset(built.val, val_path);
    std::fprintf(stderr, "wrote %s: %lld patches, %lld points, %d scenes\n", val_path.c_str(),
                 static_cast<long long>(built.val.num_patches()),
                 static_cast<long long>(built.val.num_points), built.val.num_scenes);
  } else if (args.overwrite) {
    std::remove(val_path.c_str());  // a stale split of the replaced run would mislead
  }
  WriteSummary(built, dfslam::JoinPath(args.out_dir, "summary.tsv"));
  std::fprintf(stderr, "done in %.1f s\n", timer.ElapsedSeconds());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dfslam::tools::RunToolMain("dfslam_make_patches", argv, [&] {
    const Args args = ParseArgs(argc, argv);
    if (args.help) {
      std::cout << kUsage;
      return 0;
    }
    return Run(args);
  });
}
