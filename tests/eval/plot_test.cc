#include "dfslam/eval/plot.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "testing/test_support.h"
#include "tests/eval/synthetic_trajectory.h"

namespace dfslam::eval {
namespace {

EvaluationReport ReportWithTwoEstimates() {
  const Trajectory gt = testing::LoopTrajectory(900);
  // Clearly visible errors: 5 cm and 2 cm noise, the second also drifting sideways.
  Trajectory second = testing::WithPositionNoise(gt, 0.02, 2);
  for (size_t i = 0; i < second.size(); ++i)
    second[i].world_from_cam.translation.y() += 0.3 * i / second.size();
  return EvaluateTrajectories(
      gt, {{"ORB", "", testing::WithPositionNoise(gt, 0.05, 1)}, {"TFeat", "", second}},
      EvaluationOptions{});
}

// Pixels within `tolerance` (per channel) of the colour 0xRRGGBB, in the given rectangle.
int CountPixels(const cv::Mat& bgr, unsigned hex, int tolerance = 0, cv::Rect area = cv::Rect()) {
  if (area.empty()) area = cv::Rect(0, 0, bgr.cols, bgr.rows);
  const int want[3] = {static_cast<int>(hex & 0xff), static_cast<int>((hex >> 8) & 0xff),
                       static_cast<int>((hex >> 16) & 0xff)};
  int count = 0;
  for (int y = area.y; y < area.y + area.height; ++y) {
    for (int x = area.x; x < area.x + area.width; ++x) {
      const cv::Vec3b& p = bgr.at<cv::Vec3b>(y, x);
      bool near = true;
      for (int c = 0; c < 3; ++c) near = near && std::abs(p[c] - want[c]) <= tolerance;
      count += near ? 1 : 0;
    }
  }
  return count;
}

TEST(PlotTest, PngDecodesWithBothCurveColours) {
  dfslam::testing::TempDir dir;
  const std::string path = dir.File("plot.png");
  PlotOptions options;
  options.title = "synthetic loop";
  WritePlotPng(path, ReportWithTwoEstimates(), options);
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, options.width);
  EXPECT_EQ(image.rows, options.height);
  // Legend swatches alone are about 80 pixels; the curves give far more. The ground truth is a
  // thin anti-aliased line on top of the estimates: count near-matches inside the top view only
  // (no text there).
  EXPECT_GT(CountPixels(image, kGroundTruthColor, 60, cv::Rect(80, 100, 640, 550)), 1000);
  EXPECT_GT(CountPixels(image, kEstimateColors[0]), 1000);
  EXPECT_GT(CountPixels(image, kEstimateColors[1]), 1000);
  // Mostly white background.
  EXPECT_GT(CountPixels(image, 0xffffff), image.rows * image.cols / 2);
}

TEST(PlotTest, SvgHasCurvesLabelsAndTitle) {
  dfslam::testing::TempDir dir;
  const std::string path = dir.File("plot.svg");
  const EvaluationReport report = ReportWithTwoEstimates();
  WritePlotSvg(path, report);
  const std::string svg = ReadFileToString(path);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1500\" height=\"720\""),
            std::string::npos);
  EXPECT_NE(svg.find("stroke=\"#303030\""), std::string::npos);
  EXPECT_NE(svg.find("stroke=\"#1f77b4\""), std::string::npos);
  EXPECT_NE(svg.find("stroke=\"#e8590c\""), std::string::npos);
  EXPECT_NE(svg.find(">ORB (900 matched)</text>"), std::string::npos);
  EXPECT_NE(svg.find("ATE RMSE: ORB "), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  // Ground truth + 2 estimates in the top view, 2 error curves.
  size_t polylines = 0;
  for (size_t at = svg.find("<polyline"); at != std::string::npos;
       at = svg.find("<polyline", at + 1))
    ++polylines;
  EXPECT_GE(polylines, 5u);
  EXPECT_GT(svg.size(), 50000u);
}

TEST(PlotTest, MapsAreDrawnInTheirOwnAlignmentAndShade) {
  // Two maps of one run, each seen from its own world; a third map of two poses is left out.
  const Trajectory gt = testing::LoopTrajectory(300);
  const Trajectory map0 = testing::InOtherWorld(
      gt, Sim3d(0.5, Eigen::Quaterniond::Identity(), Eigen::Vector3d(5, 0, 0)));
  const Trajectory map1 = testing::InOtherWorld(
      gt, Sim3d(1.0, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                Eigen::Vector3d(0, -4, 0)));
  Trajectory estimate;
  std::vector<int> map_ids;
  for (int i = 0; i < 300; ++i) {
    estimate.push_back(i < 150 ? map0[i] : map1[i]);
    map_ids.push_back(i < 150 ? 0 : i < 298 ? 1 : 2);
  }
  EvaluationOptions options;
  options.alignment = AlignmentType::kSim3;
  const EvaluationReport report =
      EvaluateTrajectories(gt, {{"mono", "", estimate, map_ids, "maps.txt"}}, options);
  const std::string svg = RenderPlotSvg(report);
  // Map 0 in the estimate's colour, map 1 in its darker shade (0.55 of each channel).
  EXPECT_NE(svg.find("stroke=\"#1f77b4\" stroke-width=\"3.00\""), std::string::npos);
  EXPECT_NE(svg.find("stroke=\"#114163\" stroke-width=\"3.00\""), std::string::npos);
  EXPECT_NE(svg.find("2 of 3 maps aligned"), std::string::npos);
  EXPECT_NE(svg.find(" per map"), std::string::npos);
  // Without map ids nothing of this appears.
  const std::string plain =
      RenderPlotSvg(EvaluateTrajectories(gt, {{"mono", "", estimate}}, options));
  EXPECT_EQ(plain.find("#114163"), std::string::npos);
  EXPECT_EQ(plain.find("maps aligned"), std::string::npos);
}

TEST(PlotTest, Errors) {
  EvaluationReport empty;
  dfslam::testing::TempDir dir;
  EXPECT_THROW(WritePlotPng(dir.File("a.png"), empty), InvalidArgument);
  const EvaluationReport report = ReportWithTwoEstimates();
  EXPECT_THROW(WritePlotPng(dir.File("missing/folder/a.png"), report), FileError);
  PlotOptions tiny;
  tiny.width = 10;
  EXPECT_THROW(WritePlotSvg(dir.File("a.svg"), report, tiny), InvalidArgument);
}

}  // namespace
}  // namespace dfslam::eval
