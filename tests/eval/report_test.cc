// JSON and table forms of an evaluation report, and the JSON writer itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "dfslam/eval/evaluation.h"
#include "dfslam/util/error.h"
#include "eval/json_writer.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

// The number after the first occurrence of `"key": ` at or after `from` (NaN if absent).
double NumberAfterKey(const std::string& json, const std::string& key, size_t from = 0) {
  const std::string pattern = "\"" + key + "\": ";
  const size_t at = json.find(pattern, from);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + pattern.size(), nullptr);
}

EvaluationReport TwoEstimateReport() {
  const Trajectory gt = testing::LoopTrajectory(600);
  std::vector<LabeledTrajectory> estimates = {
      {"ORB", "orb.txt", testing::WithPositionNoise(gt, 0.02, 5)},
      {"TFeat", "tfeat.txt", testing::WithPositionNoise(gt, 0.01, 6)},
  };
  EvaluationOptions options;
  return EvaluateTrajectories(gt, estimates, options, "gt.txt");
}

TEST(ReportJsonTest, NumbersParseBack) {
  const EvaluationReport report = TwoEstimateReport();
  const std::string json = FormatReportJson(report);
  const size_t tfeat = json.find("\"label\": \"TFeat\"");
  ASSERT_NE(tfeat, std::string::npos) << json;
  const EvaluationResult& orb = report.results[0];
  const EvaluationResult& tf = report.results[1];
  // Shortest round-trip formatting: the values read back exactly.
  EXPECT_EQ(NumberAfterKey(json, "rmse"), orb.ate.errors.rmse);
  EXPECT_EQ(NumberAfterKey(json, "median"), orb.ate.errors.median);
  EXPECT_EQ(NumberAfterKey(json, "matched"), 600);
  EXPECT_EQ(NumberAfterKey(json, "unmatched_estimates"), 0);
  EXPECT_EQ(NumberAfterKey(json, "rmse", tfeat), tf.ate.errors.rmse);
  EXPECT_EQ(NumberAfterKey(json, "max", tfeat), tf.ate.errors.max);
  EXPECT_EQ(NumberAfterKey(json, "scale", tfeat), 1.0);
  EXPECT_EQ(NumberAfterKey(json, "pairs", tfeat), 599);
  const size_t rpe = json.find("\"rpe\"", tfeat);
  EXPECT_EQ(NumberAfterKey(json, "rmse", json.find("\"translation\": {", rpe)),
            tf.rpe.translation.rmse);
  EXPECT_EQ(NumberAfterKey(json, "rmse", json.find("\"rotation_deg\"", rpe)),
            tf.rpe.rotation_deg.rmse);
  EXPECT_NEAR(tf.ate.errors.rmse, 0.01 * std::sqrt(3.0), 0.001);
  EXPECT_NE(json.find("\"schema\": \"dfslam_eval\""), std::string::npos);
  EXPECT_NE(json.find("\"alignment\": \"se3\""), std::string::npos);
  EXPECT_NE(json.find("\"path\": \"gt.txt\""), std::string::npos);
  EXPECT_NE(json.find("\"gt_body_from_cam\": null"), std::string::npos);
  EXPECT_EQ(json.find("per_pose"), std::string::npos);
  // Braces balance (a cheap structural check).
  int depth = 0;
  for (char c : json) depth += c == '{' || c == '[' ? 1 : c == '}' || c == ']' ? -1 : 0;
  EXPECT_EQ(depth, 0);
}

TEST(ReportJsonTest, PerPoseErrorsAndNullForMissingRpe) {
  const Trajectory gt = testing::LoopTrajectory(50);
  EvaluationOptions options;
  options.rpe.unit = RpeUnit::kMeters;
  options.rpe.delta = 1000.0;  // no pairs
  const EvaluationReport report = EvaluateTrajectories(gt, {{"a", "", gt}}, options);
  JsonOptions json_options;
  json_options.per_pose_errors = true;
  json_options.indent = 0;
  const std::string json = FormatReportJson(report, json_options);
  EXPECT_EQ(json.find('\n'), json.size() - 1);  // one line
  EXPECT_NE(json.find("\"pairs\":0,\"translation\":{\"rmse\":null"), std::string::npos) << json;
  EXPECT_NE(json.find("\"per_pose\":[[1000,"), std::string::npos) << json;
}

TEST(ReportTableTest, HasOneColumnPerEstimate) {
  const EvaluationReport report = TwoEstimateReport();
  const std::string table = FormatReportTable(report);
  EXPECT_NE(table.find("ORB"), std::string::npos);
  EXPECT_NE(table.find("TFeat"), std::string::npos);
  EXPECT_NE(table.find("ATE rmse [m]"), std::string::npos);
  EXPECT_NE(table.find("RPE rot rmse [deg]"), std::string::npos);
  char expected[32];
  std::snprintf(expected, sizeof(expected), "%.4f", report.results[1].ate.errors.rmse);
  const size_t row = table.find("ATE rmse [m]");
  EXPECT_NE(table.substr(row, table.find('\n', row) - row).find(expected), std::string::npos)
      << table;
}

TEST(ReportTest, FailingEstimateIsNamed) {
  const Trajectory gt = testing::LoopTrajectory(50);
  Trajectory late = gt;
  for (TimedPose& p : late) p.timestamp += 100.0;
  try {
    EvaluateTrajectories(gt, {{"ok", "ok.txt", gt}, {"TFeat", "tfeat.txt", late}},
                         EvaluationOptions{});
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("TFeat (tfeat.txt): only 0", 0), 0u) << e.what();
  }
  EXPECT_THROW(EvaluateTrajectories({}, {{"a", "", gt}}, EvaluationOptions{}), InvalidArgument);
}

TEST(JsonWriterTest, NestingEscapingAndNumbers) {
  JsonWriter json(0);
  json.BeginObject();
  json.Key("s").String("a\"b\\c\nd\x01");
  json.Key("n").Number(0.1);
  json.Key("big").Number(1403715273.262143);
  json.Key("nan").Number(std::nan(""));
  json.Key("i").Int(-3);
  json.Key("b").Bool(true);
  json.Key("z").Null();
  json.Key("arr")
      .BeginArray()
      .Number(1)
      .BeginObject()
      .EndObject()
      .BeginArray()
      .EndArray()
      .EndArray();
  json.Key("v").NumberArray({1.5, -2});
  json.EndObject();
  EXPECT_EQ(
      json.str(),
      "{\"s\":\"a\\\"b\\\\c\\nd\\u0001\",\"n\":0.1,\"big\":1403715273.262143,\"nan\":null,\"i\":-3,"
      "\"b\":true,\"z\":null,\"arr\":[1,{},[]],\"v\":[1.5, -2]}");
}

TEST(JsonWriterTest, IndentedLayout) {
  JsonWriter json(2);
  json.BeginObject()
      .Key("a")
      .BeginArray()
      .Int(1)
      .Int(2)
      .EndArray()
      .Key("v")
      .NumberArray({3, 4})
      .EndObject();
  EXPECT_EQ(json.str(), "{\n  \"a\": [\n    1,\n    2\n  ],\n  \"v\": [3, 4]\n}");
}

}  // namespace
}  // namespace dfslam::eval
