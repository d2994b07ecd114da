// FormatReportJson: the JSON form of an EvaluationReport (schema in docs/evaluation.md).
#include <limits>
#include <string>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "dfslam/util/error.h"
#include "eval/json_writer.h"

namespace dfslam::eval {
namespace {

constexpr int kSchemaVersion = 1;

std::vector<double> MatrixRowMajor(const Eigen::Matrix4d& m) {
  std::vector<double> values;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) values.push_back(m(r, c));
  }
  return values;
}

void WriteStatistics(JsonWriter& json, const ErrorStatistics& s) {
  json.BeginObject();
  json.Key("rmse").Number(s.rmse);
  json.Key("mean").Number(s.mean);
  json.Key("median").Number(s.median);
  json.Key("std").Number(s.std);
  json.Key("min").Number(s.min);
  json.Key("max").Number(s.max);
  json.EndObject();
}

void WriteTimeRange(JsonWriter& json, const Trajectory& trajectory) {
  json.Key("poses").Int(static_cast<long long>(trajectory.size()));
  if (trajectory.empty()) {
    json.Key("t_first").Null();
    json.Key("t_last").Null();
  } else {
    json.Key("t_first").Number(trajectory.front().timestamp);
    json.Key("t_last").Number(trajectory.back().timestamp);
  }
}

void WriteOptions(JsonWriter& json, const EvaluationOptions& options) {
  json.BeginObject();
  json.Key("alignment").String(AlignmentTypeName(options.alignment));
  json.Key("max_difference").Number(options.association.max_difference);
  json.Key("time_offset").Number(options.association.time_offset);
  json.Key("rpe_delta").Number(options.rpe.delta);
  json.Key("rpe_unit").String(RpeUnitName(options.rpe.unit));
  json.Key("gt_body_from_cam");
  if (options.gt_body_from_cam) {
    json.NumberArray(MatrixRowMajor(options.gt_body_from_cam->ToMatrix()));
  } else {
    json.Null();
  }
  json.EndObject();
}

// "per_pose": [[gt timestamp, error], ...].
void WritePerPose(JsonWriter& json, const std::vector<PoseError>& errors) {
  json.Key("per_pose").BeginArray();
  for (const PoseError& e : errors) json.NumberArray({e.timestamp, e.error});
  json.EndArray();
}

void WriteReason(JsonWriter& json, const std::string& reason) {
  json.Key("reason");
  if (reason.empty()) {
    json.Null();
  } else {
    json.String(reason);
  }
}

void WriteScaleDrift(JsonWriter& json, const ScaleDriftResult& d) {
  json.BeginObject();
  json.Key("valid").Bool(d.valid);
  WriteReason(json, d.reason);
  json.Key("first_matched").Int(d.first_matched);
  json.Key("last_matched").Int(d.last_matched);
  json.Key("first_scale").Number(d.first_scale);
  json.Key("last_scale").Number(d.last_scale);
  json.Key("ratio").Number(d.ratio);
  json.Key("path_m").Number(d.path_m);
  json.Key("percent_per_100m").Number(d.percent_per_100m);
  json.EndObject();
}

void WriteSegment(JsonWriter& json, const SegmentResult& s) {
  json.BeginObject();
  json.Key("map_id").Int(s.map_id);
  json.Key("poses").Int(s.num_poses);
  json.Key("matched").Int(s.num_matched);
  json.Key("share_of_matched").Number(s.share_of_matched);
  json.Key("aligned").Bool(s.evaluated);
  WriteReason(json, s.reason);
  json.Key("ate");
  WriteStatistics(json, s.errors);
  json.Key("scale").Number(s.evaluated ? s.gt_world_from_est_world.scale
                                       : std::numeric_limits<double>::quiet_NaN());
  json.Key("gt_world_from_est_world");
  if (s.evaluated) {
    json.NumberArray(MatrixRowMajor(s.gt_world_from_est_world.ToMatrix()));
  } else {
    json.Null();
  }
  if (s.scale_drift) {
    json.Key("scale_drift");
    WriteScaleDrift(json, *s.scale_drift);
  }
  json.EndObject();
}

void WriteSegments(JsonWriter& json, const EvaluationResult& r, const JsonOptions& options) {
  const SegmentedAteResult& g = *r.segments;
  json.BeginObject();
  json.Key("map_ids_path").String(r.map_ids_path);
  json.Key("maps").Int(static_cast<long long>(g.segments.size()));
  json.Key("aligned_maps").Int(g.num_evaluated);
  json.Key("pooled_poses").Int(g.num_pooled);
  json.Key("estimated_poses").Int(g.num_estimated);
  json.Key("ground_truth_in_span").Int(g.num_ground_truth_in_span);
  json.Key("coverage_of_estimated").Number(g.coverage_of_estimated);
  json.Key("coverage_of_ground_truth").Number(g.coverage_of_ground_truth);
  json.Key("ate");
  WriteStatistics(json, g.pooled);
  if (options.per_pose_errors) WritePerPose(json, g.per_pose);
  json.Key("per_map").BeginArray();
  for (const SegmentResult& s : g.segments) WriteSegment(json, s);
  json.EndArray();
  json.EndObject();
}

void WriteResult(JsonWriter& json, const EvaluationResult& r, const JsonOptions& options) {
  json.BeginObject();
  json.Key("label").String(r.label);
  json.Key("path").String(r.path);
  json.Key("poses").Int(r.ate.num_estimated);
  json.Key("ate").BeginObject();
  json.Key("rmse").Number(r.ate.errors.rmse);
  json.Key("mean").Number(r.ate.errors.mean);
  json.Key("median").Number(r.ate.errors.median);
  json.Key("std").Number(r.ate.errors.std);
  json.Key("min").Number(r.ate.errors.min);
  json.Key("max").Number(r.ate.errors.max);
  json.Key("matched").Int(r.ate.num_matched);
  json.Key("unmatched_estimates").Int(r.ate.num_unmatched_estimates);
  if (options.per_pose_errors) WritePerPose(json, r.ate.per_pose);
  json.EndObject();

  const Sim3d& s = r.ate.gt_world_from_est_world;
  json.Key("alignment").BeginObject();
  json.Key("type").String(AlignmentTypeName(r.ate.alignment));
  json.Key("scale").Number(s.scale);
  json.Key("rotation_wxyz")
      .NumberArray({s.rotation.w(), s.rotation.x(), s.rotation.y(), s.rotation.z()});
  json.Key("translation").NumberArray({s.translation.x(), s.translation.y(), s.translation.z()});
  json.Key("gt_world_from_est_world").NumberArray(MatrixRowMajor(s.ToMatrix()));
  json.EndObject();

  json.Key("rpe").BeginObject();
  json.Key("delta").Number(r.rpe.options.delta);
  json.Key("unit").String(RpeUnitName(r.rpe.options.unit));
  json.Key("pairs").Int(r.rpe.num_pairs);
  json.Key("translation");
  WriteStatistics(json, r.rpe.translation);
  json.Key("rotation_deg");
  WriteStatistics(json, r.rpe.rotation_deg);
  json.EndObject();
  if (r.scale_drift) {
    json.Key("scale_drift");
    WriteScaleDrift(json, *r.scale_drift);
  }
  if (r.segments) {
    json.Key("segments");
    WriteSegments(json, r, options);
  }
  json.EndObject();
}

}  // namespace

bool JsonOptions::Check(std::string* why) const {
  if (indent < 0 || indent > 16) {
    if (why != nullptr) *why = "indent must be in [0, 16], got " + std::to_string(indent);
    return false;
  }
  return true;
}

std::string FormatReportJson(const EvaluationReport& report, const JsonOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("JSON options: " + why);
  JsonWriter json(options.indent);
  json.BeginObject();
  json.Key("schema").String("dfslam_eval");
  json.Key("version").Int(kSchemaVersion);
  json.Key("ground_truth").BeginObject();
  json.Key("path").String(report.ground_truth_path);
  WriteTimeRange(json, report.ground_truth);
  json.EndObject();
  json.Key("options");
  WriteOptions(json, report.options);
  json.Key("results").BeginArray();
  for (const EvaluationResult& r : report.results) WriteResult(json, r, options);
  json.EndArray();
  json.EndObject();
  return json.str() + "\n";
}

}  // namespace dfslam::eval
