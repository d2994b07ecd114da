#include "dfslam/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include "dfslam/util/error.h"

namespace dfslam::eval {

bool EvaluationOptions::Check(std::string* why) const {
  std::string problem;
  if (!association.Check(&problem)) {
    if (why != nullptr) *why = "association: " + problem;
    return false;
  }
  if (!rpe.Check(&problem)) {
    if (why != nullptr) *why = "rpe: " + problem;
    return false;
  }
  if (gt_body_from_cam.has_value() && (!gt_body_from_cam->translation.allFinite() ||
                                       !gt_body_from_cam->rotation.coeffs().allFinite())) {
    if (why != nullptr) *why = "gt_body_from_cam must be finite";
    return false;
  }
  return true;
}

namespace {

EvaluationResult EvaluateOne(const Trajectory& ground_truth, const LabeledTrajectory& estimate,
                             const EvaluationOptions& options) {
  EvaluationResult result;
  result.label = estimate.label;
  result.path = estimate.path;
  AteOptions ate_options;
  ate_options.association = options.association;
  ate_options.alignment = options.alignment;
  result.ate = ComputeAte(ground_truth, estimate.trajectory, ate_options);
  result.rpe = ComputeRpe(ground_truth, estimate.trajectory, result.ate.association, options.rpe,
                          result.ate.gt_world_from_est_world.scale);
  result.aligned_estimate =
      TransformTrajectory(estimate.trajectory, result.ate.gt_world_from_est_world);
  if (options.alignment == AlignmentType::kSim3) {
    result.scale_drift =
        ComputeScaleDrift(ground_truth, estimate.trajectory, result.ate.association.matches);
  }
  if (!estimate.map_ids.empty()) {
    result.map_ids_path = estimate.map_ids_path;
    result.segments = ComputeSegmentedAte(ground_truth, estimate.trajectory, estimate.map_ids,
                                          result.ate.association, ate_options);
  }
  return result;
}

}  // namespace

EvaluationReport EvaluateTrajectories(const Trajectory& ground_truth,
                                      const std::vector<LabeledTrajectory>& estimates,
                                      const EvaluationOptions& options,
                                      const std::string& ground_truth_path) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("evaluation options: " + why);
  if (ground_truth.empty()) {
    throw InvalidArgument(DescribeProblem(ground_truth_path, "", "the ground truth has no poses"));
  }
  EvaluationReport report;
  report.ground_truth_path = ground_truth_path;
  report.options = options;
  report.ground_truth = options.gt_body_from_cam
                            ? ApplyBodyFromCam(ground_truth, *options.gt_body_from_cam)
                            : ground_truth;
  for (const LabeledTrajectory& estimate : estimates) {
    try {
      report.results.push_back(EvaluateOne(report.ground_truth, estimate, options));
    } catch (const InvalidArgument& e) {
      std::string where = estimate.label;
      if (!estimate.path.empty())
        where += where.empty() ? estimate.path : " (" + estimate.path + ")";
      throw InvalidArgument(where.empty() ? e.what() : where + ": " + e.what());
    }
  }
  return report;
}

namespace {

std::string FormatValue(double value, int precision) {
  if (!std::isfinite(value)) return "n/a";
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << value;
  return out.str();
}

// One table row: a name and one cell per result.
struct Row {
  std::string name;
  std::vector<std::string> cells;
};

// The Sim3 scale-drift cells of one run (n/a where the drift could not be computed).
std::vector<std::string> ScaleDriftCells(const std::optional<ScaleDriftResult>& drift) {
  if (!drift) return {"n/a", "n/a", "n/a", "n/a"};
  return {FormatValue(drift->first_scale, 4), FormatValue(drift->last_scale, 4),
          FormatValue(drift->ratio, 4), FormatValue(drift->percent_per_100m, 3)};
}

void AppendScaleDriftRows(const EvaluationReport& report, std::vector<Row>* rows) {
  const size_t first = rows->size();
  for (const char* name :
       {"scale first third", "scale last third", "scale ratio", "scale drift [%/100m]"}) {
    rows->push_back({name, {}});
  }
  for (const EvaluationResult& r : report.results) {
    const std::vector<std::string> cells = ScaleDriftCells(r.scale_drift);
    for (size_t i = 0; i < cells.size(); ++i) (*rows)[first + i].cells.push_back(cells[i]);
  }
}

std::vector<Row> BuildRows(const EvaluationReport& report) {
  const std::string rpe_step =
      FormatValue(report.options.rpe.delta, report.options.rpe.unit == RpeUnit::kFrames ? 0 : 3) +
      " " + RpeUnitName(report.options.rpe.unit);
  std::vector<Row> rows = {{"ATE rmse [m]", {}},
                           {"ATE mean [m]", {}},
                           {"ATE median [m]", {}},
                           {"ATE std [m]", {}},
                           {"ATE min [m]", {}},
                           {"ATE max [m]", {}},
                           {"poses estimated", {}},
                           {"poses matched", {}},
                           {"estimates unmatched", {}},
                           {"alignment scale", {}},
                           {"RPE pairs (" + rpe_step + ")", {}},
                           {"RPE trans rmse [m]", {}},
                           {"RPE trans mean [m]", {}},
                           {"RPE trans median [m]", {}},
                           {"RPE trans max [m]", {}},
                           {"RPE rot rmse [deg]", {}},
                           {"RPE rot mean [deg]", {}},
                           {"RPE rot median [deg]", {}},
                           {"RPE rot max [deg]", {}}};
  for (const EvaluationResult& r : report.results) {
    const ErrorStatistics& a = r.ate.errors;
    const ErrorStatistics& t = r.rpe.translation;
    const ErrorStatistics& q = r.rpe.rotation_deg;
    const std::vector<std::string> cells = {FormatValue(a.rmse, 4),
                                            FormatValue(a.mean, 4),
                                            FormatValue(a.median, 4),
                                            FormatValue(a.std, 4),
                                            FormatValue(a.min, 4),
                                            FormatValue(a.max, 4),
                                            std::to_string(r.ate.num_estimated),
                                            std::to_string(r.ate.num_matched),
                                            std::to_string(r.ate.num_unmatched_estimates),
                                            FormatValue(r.ate.gt_world_from_est_world.scale, 4),
                                            std::to_string(r.rpe.num_pairs),
                                            FormatValue(t.rmse, 4),
                                            FormatValue(t.mean, 4),
                                            FormatValue(t.median, 4),
                                            FormatValue(t.max, 4),
                                            FormatValue(q.rmse, 3),
                                            FormatValue(q.mean, 3),
                                            FormatValue(q.median, 3),
                                            FormatValue(q.max, 3)};
    for (size_t i = 0; i < cells.size(); ++i) rows[i].cells.push_back(cells[i]);
  }
  if (report.options.alignment == AlignmentType::kSim3) AppendScaleDriftRows(report, &rows);
  return rows;
}

// Rows of `name  cell cell ...` under a header line of `columns`, each column right-aligned and at
// least `min_width` wide.
void WriteTable(std::ostream& out, const std::vector<std::string>& columns,
                const std::vector<Row>& rows, size_t min_width) {
  size_t name_width = 0;
  for (const Row& row : rows) name_width = std::max(name_width, row.name.size());
  std::vector<size_t> widths;
  for (const std::string& column : columns) widths.push_back(std::max(min_width, column.size()));
  for (const Row& row : rows) {
    for (size_t c = 0; c < row.cells.size(); ++c)
      widths[c] = std::max(widths[c], row.cells[c].size());
  }
  out << std::left << std::setw(static_cast<int>(name_width)) << "" << std::right;
  for (size_t c = 0; c < columns.size(); ++c) {
    out << "  " << std::setw(static_cast<int>(widths[c])) << columns[c];
  }
  out << "\n";
  for (const Row& row : rows) {
    out << std::left << std::setw(static_cast<int>(name_width)) << row.name << std::right;
    for (size_t c = 0; c < row.cells.size(); ++c)
      out << "  " << std::setw(static_cast<int>(widths[c])) << row.cells[c];
    out << "\n";
  }
}

std::vector<std::string> LabelsOf(const EvaluationReport& report) {
  std::vector<std::string> labels;
  for (const EvaluationResult& r : report.results) labels.push_back(r.label);
  return labels;
}

void WriteScaleDriftNotes(std::ostream& out, const EvaluationReport& report) {
  for (const EvaluationResult& r : report.results) {
    if (r.scale_drift && !r.scale_drift->valid) {
      out << "scale drift of " << r.label << ": n/a, " << r.scale_drift->reason << "\n";
    }
  }
}

std::string Percent(double share) {
  return std::isfinite(share) ? FormatValue(100.0 * share, 1) + "%" : "n/a";
}

// One row per map: poses, matches, share, its own ATE and scale (and Sim3 scale drift).
Row SegmentRow(const SegmentResult& s, bool sim3) {
  Row row{
      "map " + std::to_string(s.map_id),
      {std::to_string(s.num_poses), std::to_string(s.num_matched), Percent(s.share_of_matched),
       FormatValue(s.errors.rmse, 4), FormatValue(s.errors.mean, 4), FormatValue(s.errors.max, 4),
       s.evaluated ? FormatValue(s.gt_world_from_est_world.scale, 4) : "n/a"}};
  if (sim3) {
    row.cells.push_back(s.scale_drift ? FormatValue(s.scale_drift->percent_per_100m, 3) : "n/a");
  }
  return row;
}

void WriteSegmentTable(std::ostream& out, const EvaluationResult& r) {
  const SegmentedAteResult& g = *r.segments;
  const bool sim3 = r.ate.alignment == AlignmentType::kSim3;
  out << "\nmaps of " << r.label << (r.map_ids_path.empty() ? "" : " (" + r.map_ids_path + ")")
      << ": " << g.segments.size() << " maps, " << g.num_evaluated << " aligned separately\n";
  out << "  poses in aligned maps: " << g.num_pooled << " = " << Percent(g.coverage_of_estimated)
      << " of " << g.num_estimated << " estimated poses, " << Percent(g.coverage_of_ground_truth)
      << " of " << g.num_ground_truth_in_span
      << " ground-truth poses in the estimate's time span\n";
  out << "  ATE per-map aligned [m]: rmse " << FormatValue(g.pooled.rmse, 4) << ", mean "
      << FormatValue(g.pooled.mean, 4) << ", max " << FormatValue(g.pooled.max, 4)
      << " (single alignment of all poses: rmse " << FormatValue(r.ate.errors.rmse, 4) << ")\n";
  std::vector<std::string> columns = {"poses",        "matched",     "share", "ATE rmse [m]",
                                      "ATE mean [m]", "ATE max [m]", "scale"};
  if (sim3) columns.push_back("drift [%/100m]");
  std::vector<Row> rows;
  for (const SegmentResult& s : g.segments) rows.push_back(SegmentRow(s, sim3));
  WriteTable(out, columns, rows, 7);
  for (const SegmentResult& s : g.segments) {
    if (!s.evaluated) out << "map " << s.map_id << ": " << s.reason << "\n";
    if (s.scale_drift && !s.scale_drift->valid) {
      out << "map " << s.map_id << " scale drift: n/a, " << s.scale_drift->reason << "\n";
    }
  }
}

}  // namespace

std::string FormatReportTable(const EvaluationReport& report) {
  std::ostringstream out;
  out << std::setprecision(15);
  out << "ground truth: "
      << (report.ground_truth_path.empty() ? "(given)" : report.ground_truth_path) << " ("
      << report.ground_truth.size() << " poses";
  if (!report.ground_truth.empty()) {
    out << ", "
        << FormatValue(report.ground_truth.back().timestamp - report.ground_truth.front().timestamp,
                       2)
        << " s";
  }
  out << (report.options.gt_body_from_cam ? ", mapped by the body-from-camera extrinsic" : "")
      << ")\n";
  out << "alignment: " << AlignmentTypeName(report.options.alignment) << ", max time difference "
      << FormatValue(report.options.association.max_difference, 3) << " s, time offset "
      << FormatValue(report.options.association.time_offset, 3) << " s\n\n";

  WriteTable(out, LabelsOf(report), BuildRows(report), 10);
  WriteScaleDriftNotes(out, report);
  for (const EvaluationResult& r : report.results) {
    if (r.segments) WriteSegmentTable(out, r);
  }
  return out.str();
}

}  // namespace dfslam::eval
