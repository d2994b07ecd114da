// dfslam_eval: compares estimated trajectories with a ground truth (ATE after SE3 / Sim3 / no
// alignment, RPE), prints a table or JSON, and draws a PNG / SVG plot. A thin main() over
// dfslam::eval and dfslam::io; see --help and docs/evaluation.md.

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "dfslam/eval/plot.h"
#include "dfslam/io/map_id_io.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "tool_main.h"

namespace {

constexpr const char* kUsage =
    R"(dfslam_eval: absolute and relative trajectory error of SLAM estimates.

usage:
  dfslam_eval --gt FILE --est FILE [--label NAME] [--map-ids FILE] [--est FILE ...] [options]

inputs:
  --gt FILE               ground-truth trajectory (required)
  --est FILE              estimated trajectory (required; repeat it to compare several runs,
                          e.g. --est orb.txt --label ORB --est tfeat.txt --label TFeat)
  --label NAME            name of the --est given just before it, used in the table, JSON and
                          plot legend (default: the file name without its extension)
  --map-ids FILE          map-id side file of the --est given just before it (a multi-map run:
                          "<timestamp> <map_id>" per pose, docs/datasets.md). Each map's poses
                          are aligned separately (same --align); adds a per-map table, the
                          share of frames covered and the ATE of the per-map alignments pooled.
                          Maps with fewer than 3 matched poses are listed and left out
  --gt-format FMT         tum | euroc | kitti | auto (default auto: detected from the content)
  --est-format FMT        the same, for every --est
                          tum:   "t tx ty tz qx qy qz qw" (seconds)
                          euroc: CSV, timestamps in ns, quaternion w x y z (ground-truth CSV ok)
                          kitti: 12 numbers (3x4 row-major) per line; timestamp = line index

evaluation:
  --align MODE            se3 | sim3 | none (default se3). se3 for stereo / RGB-D, sim3 for
                          monocular (estimates scale), none if both share a world frame already.
                          sim3 also reports the scale drift: the Sim3 scales of the first and
                          last third of the matches (by ground-truth path length), their ratio
                          and (ratio - 1) in % per 100 m of path between the thirds' centres
  --max-diff S            largest timestamp difference of an associated pair, seconds (0.02)
  --offset S              added to every estimated timestamp before association (0)
  --gt-extrinsic "16 numbers"
                          body_from_cam, 4x4 row-major (spaces or commas): the ground truth
                          is of a body frame and gt_world_from_cam = gt_world_from_body *
                          body_from_cam is evaluated (EuRoC: cam0's T_BS from sensor.yaml)
  --gt-extrinsic-file F   the same from a file: a EuRoC sensor.yaml (its T_BS data) or a file
                          holding 16 (or 12, 3x4) numbers
  --rpe-delta D           RPE step (default 1): whole frames, or metres with --rpe-unit m
  --rpe-unit U            frames | m (default frames). In metres, the partner of pose i is the
                          first associated pose whose ground-truth path length from i is >= D

output:
  (default)               a table on stdout: ATE rmse / mean / median / std / min / max [m],
                          matched and unmatched poses, alignment scale, RPE translation [m]
                          and rotation [deg] rmse / mean / median / max; sim3: scale drift;
                          --map-ids: a per-map table below
  --json                  print JSON (schema in docs/evaluation.md) instead of the table
  --json-out FILE         also write the JSON to FILE
  --json-per-pose         include [[t, error], ...] of every associated pose in the JSON
  --plot FILE.png         PNG: top view of ground truth and aligned estimates + ATE over time
                          (with --map-ids: each map in its own alignment and shade)
  --svg FILE.svg          the same figure as SVG
  --title TEXT            text put before "ATE RMSE ..." in the plot title
  -h, --help              this text

Options take their value as the next argument or after '=' (--align=sim3).

exit codes:
  0  success
  1  any error: bad command line, missing or malformed file, unknown format, fewer than 3
     poses associated (the message shows both time ranges: check units and --offset)
)";

// A command-line problem; reported like any other error.
class UsageError : public dfslam::Error {
 public:
  using dfslam::Error::Error;
};

struct EstimateArg {
  std::string path;
  std::string label;
  std::string map_ids_path = {};  // empty: one map
};

struct Args {
  std::string gt_path;
  std::vector<EstimateArg> estimates;
  std::optional<dfslam::TrajectoryFormat> gt_format;   // nullopt: detect
  std::optional<dfslam::TrajectoryFormat> est_format;  // nullopt: detect
  dfslam::eval::EvaluationOptions options;
  std::string gt_extrinsic_text;
  std::string gt_extrinsic_file;
  bool json = false;
  bool json_per_pose = false;
  std::string json_out;
  std::string plot_png;
  std::string plot_svg;
  std::string title;
  bool help = false;
};

double ParseNumber(const std::string& flag, const std::string& text) {
  double value = 0.0;
  if (!dfslam::ParseDouble(text, &value)) {
    throw UsageError(flag + ": expected a number, got '" + text + "'");
  }
  return value;
}

std::optional<dfslam::TrajectoryFormat> ParseFormatFlag(const std::string& flag,
                                                        const std::string& text) {
  if (text == "auto") return std::nullopt;
  const std::optional<dfslam::TrajectoryFormat> format = dfslam::ParseTrajectoryFormat(text);
  if (!format) throw UsageError(flag + ": expected tum, euroc, kitti or auto, got '" + text + "'");
  return format;
}

// All numbers in `text`, read as whitespace/comma/bracket separated tokens.
std::vector<double> NumbersIn(const std::string& text, const std::string& source) {
  std::string cleaned = text;
  for (char& c : cleaned) {
    if (c == ',' || c == '[' || c == ']' || c == ';') c = ' ';
  }
  std::istringstream in(cleaned);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    double v = 0.0;
    if (!dfslam::ParseDouble(token, &v)) {
      throw dfslam::SettingsError(
          dfslam::DescribeProblem(source, "", "'" + token + "' is not a number"));
    }
    values.push_back(v);
  }
  return values;
}

// body_from_cam from 16 (4x4) or 12 (3x4) row-major numbers; checks that it is rigid.
dfslam::Rigid3d ExtrinsicFromNumbers(const std::vector<double>& v, const std::string& source) {
  if (v.size() != 16 && v.size() != 12) {
    throw dfslam::SettingsError(dfslam::DescribeProblem(
        source, "",
        "expected 16 numbers (4x4 row-major) or 12 (3x4), got " + std::to_string(v.size())));
  }
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (size_t k = 0; k < v.size(); ++k) m(static_cast<int>(k / 4), static_cast<int>(k % 4)) = v[k];
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const bool bottom_ok = (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() < 1e-6;
  if (!bottom_ok || (r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 ||
      r.determinant() < 0) {
    throw dfslam::SettingsError(dfslam::DescribeProblem(
        source, "",
        "not a rigid transform (rotation block must be orthonormal, last row 0 0 0 1)"));
  }
  return dfslam::Rigid3d::FromMatrix(m);
}

// A EuRoC sensor.yaml (the list after "data:" following "T_BS"), or a plain list of numbers.
dfslam::Rigid3d ReadExtrinsicFile(const std::string& path) {
  dfslam::RequireFile(path, "extrinsic file");
  const std::string text = dfslam::ReadFileToString(path);
  const size_t tbs = text.find("T_BS");
  if (tbs == std::string::npos) return ExtrinsicFromNumbers(NumbersIn(text, path), path);
  const size_t open = text.find('[', text.find("data:", tbs));
  const size_t close = open == std::string::npos ? open : text.find(']', open);
  if (open == std::string::npos || close == std::string::npos) {
    throw dfslam::SettingsError(
        dfslam::DescribeProblem(path, "T_BS", "expected 'data: [16 numbers]'"));
  }
  return ExtrinsicFromNumbers(NumbersIn(text.substr(open + 1, close - open - 1), path + ": T_BS"),
                              path + ": T_BS");
}

// Splits "--flag=value"; `value` is set only when '=' is present.
std::string SplitFlag(const std::string& arg, std::optional<std::string>* value) {
  const size_t eq = arg.find('=');
  if (arg.rfind("--", 0) != 0 || eq == std::string::npos) return arg;
  *value = arg.substr(eq + 1);
  return arg.substr(0, eq);
}

void ApplyFlag(const std::string& flag, const std::string& value, Args* args) {
  auto& opt = args->options;
  if (flag == "--gt") {
    args->gt_path = value;
  } else if (flag == "--est") {
    args->estimates.push_back({value, ""});
  } else if (flag == "--label") {
    if (args->estimates.empty()) throw UsageError("--label must follow the --est it names");
    if (!args->estimates.back().label.empty())
      throw UsageError("two --label for the estimate " + args->estimates.back().path);
    args->estimates.back().label = value;
  } else if (flag == "--map-ids") {
    if (args->estimates.empty()) throw UsageError("--map-ids must follow the --est it describes");
    if (!args->estimates.back().map_ids_path.empty())
      throw UsageError("two --map-ids for the estimate " + args->estimates.back().path);
    args->estimates.back().map_ids_path = value;
  } else if (flag == "--gt-format") {
    args->gt_format = ParseFormatFlag(flag, value);
  } else if (flag == "--est-format") {
    args->est_format = ParseFormatFlag(flag, value);
  } else if (flag == "--align") {
    const auto type = dfslam::eval::ParseAlignmentType(value);
    if (!type) throw UsageError("--align: expected se3, sim3 or none, got '" + value + "'");
    opt.alignment = *type;
  } else if (flag == "--max-diff") {
    opt.association.max_difference = ParseNumber(flag, value);
  } else if (flag == "--offset") {
    opt.association.time_offset = ParseNumber(flag, value);
  } else if (flag == "--gt-extrinsic") {
    args->gt_extrinsic_text = value;
  } else if (flag == "--gt-extrinsic-file") {
    args->gt_extrinsic_file = value;
  } else if (flag == "--rpe-delta") {
    opt.rpe.delta = ParseNumber(flag, value);
  } else if (flag == "--rpe-unit") {
    const auto unit = dfslam::eval::ParseRpeUnit(value);
    if (!unit) throw UsageError("--rpe-unit: expected frames or m, got '" + value + "'");
    opt.rpe.unit = *unit;
  } else if (flag == "--json-out") {
    args->json_out = value;
  } else if (flag == "--plot") {
    args->plot_png = value;
  } else if (flag == "--svg") {
    args->plot_svg = value;
  } else if (flag == "--title") {
    args->title = value;
  } else {
    throw UsageError("unknown option '" + flag + "' (see --help)");
  }
}

// Refuses an output (--json-out, --plot, --svg) that names an input file or another output, so
// that a slip of the command line never replaces the user's trajectories.
void CheckOutputsAgainstInputs(const Args& args) {
  std::vector<std::pair<std::string, std::string>> inputs = {{"--gt", args.gt_path}};
  for (const EstimateArg& e : args.estimates) {
    inputs.emplace_back("--est", e.path);
    if (!e.map_ids_path.empty()) inputs.emplace_back("--map-ids", e.map_ids_path);
  }
  if (!args.gt_extrinsic_file.empty())
    inputs.emplace_back("--gt-extrinsic-file", args.gt_extrinsic_file);
  const std::vector<std::pair<std::string, std::string>> outputs = {
      {"--json-out", args.json_out}, {"--plot", args.plot_png}, {"--svg", args.plot_svg}};
  for (size_t i = 0; i < outputs.size(); ++i) {
    const auto& [flag, path] = outputs[i];
    if (path.empty()) continue;
    for (const auto& [in_flag, in_path] : inputs) {
      if (dfslam::SameFile(path, in_path)) {
        throw UsageError(flag + " " + path + ": is the input file of " + in_flag +
                         "; refusing to replace it (name another output file)");
      }
    }
    for (size_t j = i + 1; j < outputs.size(); ++j) {
      if (!outputs[j].second.empty() && dfslam::SameFile(path, outputs[j].second)) {
        throw UsageError(flag + " and " + outputs[j].first + " name the same file " + path);
      }
    }
  }
}

Args ParseArgs(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    std::optional<std::string> value;
    const std::string flag = SplitFlag(argv[i], &value);
    if (flag == "-h" || flag == "--help") {
      args.help = true;
      return args;
    }
    if (flag == "--json" || flag == "--json-per-pose") {
      if (value) throw UsageError(flag + " takes no value");
      (flag == "--json" ? args.json : args.json_per_pose) = true;
      continue;
    }
    if (!value) {
      if (i + 1 >= argc) throw UsageError(flag + " needs a value");
      value = argv[++i];
    }
    ApplyFlag(flag, *value, &args);
  }
  if (args.gt_path.empty()) throw UsageError("--gt FILE is required (see --help)");
  if (args.estimates.empty()) throw UsageError("at least one --est FILE is required (see --help)");
  if (!args.gt_extrinsic_text.empty() && !args.gt_extrinsic_file.empty()) {
    throw UsageError("give --gt-extrinsic or --gt-extrinsic-file, not both");
  }
  std::string why;
  if (!args.options.Check(&why)) throw UsageError(why);
  CheckOutputsAgainstInputs(args);
  return args;
}

// Reads a trajectory in `format` (detected when nullopt); `used` gets the format read.
dfslam::Trajectory Read(const std::string& path,
                        const std::optional<dfslam::TrajectoryFormat>& format,
                        const std::string& what, dfslam::TrajectoryFormat* used = nullptr) {
  dfslam::RequireFile(path, what);
  const dfslam::TrajectoryFormat detected = format ? *format : dfslam::DetectTrajectoryFormat(path);
  if (used != nullptr) *used = detected;
  dfslam::Trajectory trajectory = dfslam::ReadTrajectory(path, detected);
  if (trajectory.empty())
    throw dfslam::DatasetError(dfslam::DescribeProblem(path, "", what + " has no poses"));
  return trajectory;
}

int Run(const Args& args) {
  dfslam::eval::EvaluationOptions options = args.options;
  if (!args.gt_extrinsic_text.empty()) {
    options.gt_body_from_cam =
        ExtrinsicFromNumbers(NumbersIn(args.gt_extrinsic_text, "--gt-extrinsic"), "--gt-extrinsic");
  } else if (!args.gt_extrinsic_file.empty()) {
    options.gt_body_from_cam = ReadExtrinsicFile(args.gt_extrinsic_file);
  }
  const dfslam::Trajectory gt = Read(args.gt_path, args.gt_format, "ground-truth trajectory");
  std::vector<dfslam::eval::LabeledTrajectory> estimates;
  for (const EstimateArg& e : args.estimates) {
    const std::string label =
        e.label.empty() ? std::filesystem::path(e.path).stem().string() : e.label;
    dfslam::TrajectoryFormat format = dfslam::TrajectoryFormat::kTum;
    dfslam::Trajectory trajectory = Read(e.path, args.est_format, "estimated trajectory", &format);
    std::vector<int> map_ids;
    if (!e.map_ids_path.empty()) {
      dfslam::RequireFile(e.map_ids_path, "map-id side file");
      map_ids = dfslam::ReadMapIds(e.map_ids_path, trajectory, format);
    }
    estimates.push_back({label, e.path, std::move(trajectory), std::move(map_ids), e.map_ids_path});
  }
  const dfslam::eval::EvaluationReport report =
      dfslam::eval::EvaluateTrajectories(gt, estimates, options, args.gt_path);

  dfslam::eval::JsonOptions json_options;
  json_options.per_pose_errors = args.json_per_pose;
  if (args.json || !args.json_out.empty()) {
    const std::string json = dfslam::eval::FormatReportJson(report, json_options);
    if (!args.json_out.empty()) dfslam::WriteFileAtomically(args.json_out, json);
    if (args.json) std::cout << json;
  }
  if (!args.json) std::cout << dfslam::eval::FormatReportTable(report);
  dfslam::eval::PlotOptions plot_options;
  plot_options.title = args.title;
  if (!args.plot_png.empty()) {
    dfslam::eval::WritePlotPng(args.plot_png, report, plot_options);
    std::cerr << "wrote " << args.plot_png << "\n";
  }
  if (!args.plot_svg.empty()) {
    dfslam::eval::WritePlotSvg(args.plot_svg, report, plot_options);
    std::cerr << "wrote " << args.plot_svg << "\n";
  }
  if (!args.json_out.empty()) std::cerr << "wrote " << args.json_out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dfslam::tools::RunToolMain("dfslam_eval", argv, [&] {
    const Args args = ParseArgs(argc, argv);
    if (args.help) {
      std::cout << kUsage;
      return 0;
    }
    return Run(args);
  });
}
