// dfslam_report: one self-contained HTML page (three.js embedded) from a saved map and / or
// trajectories, and a PLY export of the map. A thin main() over dfslam::viewer; see --help and
// docs/viewer.md.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "dfslam/eval/plot.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/viewer/report.h"
#include "dfslam/viewer/scene.h"
#include "tool_main.h"

namespace {

constexpr const char* kUsage =
    R"(dfslam_report: a 3-D report (one HTML file that opens from disk) of a saved map and/or
trajectories, and a PLY export of the map.

usage:
  dfslam_report [--map FILE.dfmap] [--est FILE [--gt FILE]] [--out FILE.html] [--ply FILE.ply]

inputs (at least --map or --est):
  --map FILE         a map saved by --save-map / System::SaveMap (docs/map_format.md):
                     map points, keyframes (frusta), covisibility and essential graph
  --est FILE         estimated trajectory, in the map's world (the run's --output)
  --gt FILE          ground truth: the estimate is coloured by its ATE (green small, red the
                     largest) and dfslam_eval's plots are added; needs --est
  --est-format FMT   tum | euroc | kitti | auto (default auto), also --gt-format
  --align MODE       se3 | sim3 | none (default se3; sim3 for monocular)
  --max-diff S       largest timestamp difference of an associated pair, seconds (0.02)

outputs (at least one):
  --out FILE.html    the report (three.js from Debian's libjs-three embedded: about 1 MB + data)
  --ply FILE.ply     ASCII PLY: every map point (x y z, colour by observations: blue 2 to red
                     10 or more) and every keyframe camera centre (white); needs --map
  --title TEXT       page heading (default: the map or estimate file name)
  --three-dir DIR    where libjs-three is installed (default /usr/share/javascript/three)
  -h, --help         this text

Outputs are replaced atomically; an output that names an input file is refused.
Exit status: 0 success, 1 any error (bad option, missing or corrupt file).
)";

class UsageError : public dfslam::Error {
 public:
  using dfslam::Error::Error;
};

struct Args {
  std::string map, est, gt, out, ply, title;
  std::optional<dfslam::TrajectoryFormat> est_format, gt_format;
  std::string three_dir = dfslam::viewer::kDefaultThreeJsDir;
  dfslam::eval::EvaluationOptions evaluation;
  bool help = false;
};

std::optional<dfslam::TrajectoryFormat> FormatFlag(const std::string& flag, const std::string& v) {
  if (v == "auto") return std::nullopt;
  const auto format = dfslam::ParseTrajectoryFormat(v);
  if (!format) throw UsageError(flag + ": expected tum, euroc, kitti or auto, got '" + v + "'");
  return format;
}

void ApplyFlag(const std::string& flag, const std::string& value, Args* args) {
  if (flag == "--map")
    args->map = value;
  else if (flag == "--est")
    args->est = value;
  else if (flag == "--gt")
    args->gt = value;
  else if (flag == "--out")
    args->out = value;
  else if (flag == "--ply")
    args->ply = value;
  else if (flag == "--title")
    args->title = value;
  else if (flag == "--three-dir")
    args->three_dir = value;
  else if (flag == "--est-format")
    args->est_format = FormatFlag(flag, value);
  else if (flag == "--gt-format")
    args->gt_format = FormatFlag(flag, value);
  else if (flag == "--align") {
    const auto type = dfslam::eval::ParseAlignmentType(value);
    if (!type) throw UsageError("--align: expected se3, sim3 or none, got '" + value + "'");
    args->evaluation.alignment = *type;
  } else if (flag == "--max-diff") {
    if (!dfslam::ParseDouble(value, &args->evaluation.association.max_difference))
      throw UsageError("--max-diff: expected a number, got '" + value + "'");
  } else {
    throw UsageError("unknown option '" + flag + "' (see --help)");
  }
}

void CheckArgs(const Args& args) {
  if (args.map.empty() && args.est.empty())
    throw UsageError("give --map and/or --est (see --help)");
  if (!args.gt.empty() && args.est.empty()) throw UsageError("--gt needs --est");
  if (args.out.empty() && args.ply.empty()) throw UsageError("give --out FILE.html and/or --ply");
  if (!args.ply.empty() && args.map.empty()) throw UsageError("--ply needs --map");
  for (const auto& [flag, output] : {std::pair{"--out", args.out}, std::pair{"--ply", args.ply}}) {
    for (const std::string& input : {args.map, args.est, args.gt}) {
      if (!output.empty() && !input.empty() && dfslam::SameFile(output, input))
        throw UsageError(std::string(flag) + " " + output +
                         ": is an input file; refusing to replace it");
    }
  }
  if (!args.out.empty() && !args.ply.empty() && dfslam::SameFile(args.out, args.ply))
    throw UsageError("--out and --ply name the same file " + args.out);
}

Args ParseArgs(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::optional<std::string> value;
    const size_t eq = flag.find('=');
    if (flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    if (flag == "-h" || flag == "--help") {
      args.help = true;
      return args;
    }
    if (!value) {
      if (i + 1 >= argc) throw UsageError(flag + " needs a value");
      value = argv[++i];
    }
    ApplyFlag(flag, *value, &args);
  }
  CheckArgs(args);
  return args;
}

dfslam::Trajectory ReadTrajectoryFile(const std::string& path,
                                      const std::optional<dfslam::TrajectoryFormat>& format,
                                      const std::string& what) {
  dfslam::RequireFile(path, what);
  dfslam::Trajectory t =
      dfslam::ReadTrajectory(path, format ? *format : dfslam::DetectTrajectoryFormat(path));
  if (t.empty())
    throw dfslam::DatasetError(dfslam::DescribeProblem(path, "", what + " has no poses"));
  return t;
}

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

int Run(const Args& args) {
  dfslam::viewer::Scene scene;
  dfslam::viewer::ReportContent content;
  if (!args.map.empty()) {
    dfslam::Map map;
    const dfslam::MapFileInspection info = dfslam::ReadMapFileForInspection(args.map, &map);
    scene = dfslam::viewer::SceneFromMap(map);
    content.summary.push_back({"map", args.map + " (" + std::to_string(info.bytes) + " bytes, " +
                                          dfslam::SensorTypeName(info.sensor) + ", " +
                                          dfslam::DescriptorTypeName(info.descriptor) + ")"});
    content.summary.push_back({"keyframes", std::to_string(scene.keyframes.size())});
    content.summary.push_back({"map points", std::to_string(scene.points.size())});
  }
  if (!args.est.empty()) {
    const dfslam::Trajectory est =
        ReadTrajectoryFile(args.est, args.est_format, "estimated trajectory");
    scene.trajectory = dfslam::viewer::CameraCentres(est);
    content.summary.push_back(
        {"estimated poses", std::to_string(est.size()) + " (" + args.est + ")"});
    if (!args.gt.empty()) {
      const dfslam::Trajectory gt =
          ReadTrajectoryFile(args.gt, args.gt_format, "ground-truth trajectory");
      const std::string label = std::filesystem::path(args.est).stem().string();
      const auto report = dfslam::eval::EvaluateTrajectories(gt, {{label, args.est, est}},
                                                             args.evaluation, args.gt);
      dfslam::viewer::AddEvaluation(report.results[0], est, report.ground_truth, &scene);
      const auto& ate = report.results[0].ate;
      content.summary.push_back(
          {"ATE rmse / max [m] (" + dfslam::eval::AlignmentTypeName(ate.alignment) + ")",
           Fixed(ate.errors.rmse, 4) + " / " + Fixed(ate.errors.max, 4)});
      content.summary.push_back({"matched poses", std::to_string(ate.num_matched)});
      content.plots_svg = dfslam::eval::RenderPlotSvg(report);
    }
  }
  content.title =
      !args.title.empty()
          ? args.title
          : std::filesystem::path(args.map.empty() ? args.est : args.map).filename().string();
  content.subtitle = "dfslam report";
  if (!args.out.empty()) {
    dfslam::WriteFileAtomically(
        args.out, dfslam::viewer::RenderReportHtml(scene, content,
                                                   dfslam::viewer::LoadThreeJs(args.three_dir)));
    std::cerr << "wrote " << args.out << " (" << scene.points.size() << " points, "
              << scene.keyframes.size() << " keyframes, " << scene.trajectory.size() << " poses)\n";
  }
  if (!args.ply.empty()) {
    dfslam::viewer::WritePly(args.ply, scene);
    std::cerr << "wrote " << args.ply << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dfslam::tools::RunToolMain("dfslam_report", argv, [&] {
    const Args args = ParseArgs(argc, argv);
    if (args.help) {
      std::cout << kUsage;
      return 0;
    }
    return Run(args);
  });
}
