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
    for (size_t i = 0; i < rows.size(); ++i) rows[i].cells.push_back(cells[i]);
  }
  return rows;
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

  const std::vector<Row> rows = BuildRows(report);
  size_t name_width = 0;
  for (const Row& row : rows) name_width = std::max(name_width, row.name.size());
  std::vector<size_t> widths;
  for (const EvaluationResult& r : report.results)
    widths.push_back(std::max<size_t>(10, r.label.size()));
  for (const Row& row : rows) {
    for (size_t c = 0; c < row.cells.size(); ++c)
      widths[c] = std::max(widths[c], row.cells[c].size());
  }
  out << std::left << std::setw(static_cast<int>(name_width)) << "" << std::right;
  for (size_t c = 0; c < report.results.size(); ++c) {
    out << "  " << std::setw(static_cast<int>(widths[c])) << report.results[c].label;
  }
  out << "\n";
  for (const Row& row : rows) {
    out << std::left << std::setw(static_cast<int>(name_width)) << row.name << std::right;
    for (size_t c = 0; c < row.cells.size(); ++c)
      out << "  " << std::setw(static_cast<int>(widths[c])) << row.cells[c];
    out << "\n";
  }
  return out.str();
}

}  // namespace dfslam::eval
