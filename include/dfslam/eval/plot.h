// Pictures of an evaluation: (a) a top view of the ground truth and the aligned estimates in
// the plane of the two axes along which the ground truth extends most, equal aspect, ticks in
// metres, start markers and a legend; (b) the ATE position error of each estimate over time.
// The same layout is rendered to PNG (OpenCV) and to SVG (plain text).
#ifndef DFSLAM_EVAL_PLOT_H_
#define DFSLAM_EVAL_PLOT_H_

#include <string>

#include "dfslam/eval/evaluation.h"

namespace dfslam::eval {

struct PlotOptions {
  // Size of the whole picture in pixels (both panels side by side, title line above).
  int width = 1500;
  int height = 720;
  // Put before the automatic "ATE RMSE ..." title when not empty (e.g. the sequence name).
  std::string title;

  bool Check(std::string* why) const;
};

// Throw InvalidArgument for invalid options or a report without results, FileError when the
// file cannot be written.
void WritePlotPng(const std::string& path, const EvaluationReport& report,
                  const PlotOptions& options = {});
void WritePlotSvg(const std::string& path, const EvaluationReport& report,
                  const PlotOptions& options = {});

// The SVG document as text (what WritePlotSvg writes).
std::string RenderPlotSvg(const EvaluationReport& report, const PlotOptions& options = {});

// Colours, as 0xRRGGBB: the ground truth, and estimate i uses kEstimateColors[i % count].
inline constexpr unsigned kGroundTruthColor = 0x303030;
inline constexpr unsigned kEstimateColors[] = {0x1f77b4, 0xe8590c, 0x2ca02c, 0xd62728,
                                               0x9467bd, 0x8c564b, 0xe377c2, 0x17becf};

}  // namespace dfslam::eval

#endif  // DFSLAM_EVAL_PLOT_H_
