// One call that evaluates one or several estimated trajectories against a ground truth
// (ATE + RPE), and the text and JSON forms of the result that dfslam_eval prints.
#ifndef DFSLAM_EVAL_EVALUATION_H_
#define DFSLAM_EVAL_EVALUATION_H_

#include <optional>
#include <string>
#include <vector>

#include "dfslam/eval/alignment.h"
#include "dfslam/eval/association.h"
#include "dfslam/eval/ate.h"
#include "dfslam/eval/rpe.h"
#include "dfslam/eval/scale_drift.h"
#include "dfslam/eval/segments.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"

namespace dfslam::eval {

struct EvaluationOptions {
  // Timestamp pairing (max difference, time offset added to the estimate).
  AssociationOptions association;
  // SE3 for stereo / RGB-D, Sim3 for monocular, none when both share a world frame already.
  AlignmentType alignment = AlignmentType::kSE3;
  // If set, the ground truth is of a body frame and is mapped to the camera before anything
  // else: gt world_from_cam = gt world_from_body * body_from_cam (EuRoC: cam0's T_BS).
  std::optional<Rigid3d> gt_body_from_cam;
  // Relative pose error step.
  RpeOptions rpe;

  bool Check(std::string* why) const;
};

// An estimated trajectory with the name it gets in tables, legends and JSON.
struct LabeledTrajectory {
  std::string label;  // e.g. "ORB", "TFeat"
  std::string path;   // where it was read from (informative; may be empty)
  Trajectory trajectory;
  // Empty: every pose belongs to one map. Otherwise the map id of every pose (one per pose, as
  // ReadMapIds returns them), and each map's segment is also evaluated on its own.
  std::vector<int> map_ids = {};
  std::string map_ids_path = {};  // where map_ids were read from (informative; may be empty)
};

struct EvaluationResult {
  std::string label;
  std::string path;
  AteResult ate;
  RpeResult rpe;
  // Every estimated pose mapped into the ground-truth world by ate.gt_world_from_est_world.
  Trajectory aligned_estimate;
  // Sim3 alignment only: the scale of the first and last third of all matches.
  std::optional<ScaleDriftResult> scale_drift;
  // Only for an estimate with map ids: each map aligned separately (`ate` above is still the
  // single alignment of all poses).
  std::optional<SegmentedAteResult> segments;
  std::string map_ids_path;
};

struct EvaluationReport {
  std::string ground_truth_path;  // informative; may be empty
  // The ground truth as evaluated (after gt_body_from_cam).
  Trajectory ground_truth;
  EvaluationOptions options;
  std::vector<EvaluationResult> results;  // in the order of the estimates given
};

// Evaluates each estimate against the ground truth. Throws InvalidArgument for invalid options,
// an empty ground truth, or an estimate that does not associate (the message starts with that
// estimate's label and path).
EvaluationReport EvaluateTrajectories(const Trajectory& ground_truth,
                                      const std::vector<LabeledTrajectory>& estimates,
                                      const EvaluationOptions& options,
                                      const std::string& ground_truth_path = "");

// A fixed-width table with one column per estimate (ATE statistics, match counts, scale, RPE;
// Sim3: scale drift), then a per-map table for each estimate with map ids.
std::string FormatReportTable(const EvaluationReport& report);

struct JsonOptions {
  // Adds "per_pose": [[t, error], ...] to each result's "ate" (large for long runs).
  bool per_pose_errors = false;
  // Spaces per indentation level; 0 writes one line.
  int indent = 2;

  bool Check(std::string* why) const;
};

// The report as JSON (schema in docs/evaluation.md). Non-finite numbers are written as null.
std::string FormatReportJson(const EvaluationReport& report, const JsonOptions& options = {});

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_EVALUATION_H_
