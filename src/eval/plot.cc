// Layout of the evaluation figure, drawn once on the abstract Canvas for both PNG and SVG.
#include "dfslam/eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "eval/canvas.h"

namespace dfslam::eval {
namespace {

const Rgb kBlack = Rgb::FromHex(0x202020);
const Rgb kWhite = Rgb::FromHex(0xffffff);
const Rgb kGrid = Rgb::FromHex(0xe4e4e4);
const Rgb kFrame = Rgb::FromHex(0x8a8a8a);
const Rgb kTickText = Rgb::FromHex(0x404040);
constexpr double kTickTextHeight = 11.0;
constexpr double kLabelHeight = 12.0;
constexpr double kLegendHeight = 13.0;
constexpr double kTitleHeight = 16.0;
constexpr double kGroundTruthWidth = 1.0;
constexpr double kEstimateWidth = 3.0;
constexpr double kStartRadius = 6.0;

Rgb EstimateColor(size_t i) {
  constexpr size_t kCount = sizeof(kEstimateColors) / sizeof(kEstimateColors[0]);
  return Rgb::FromHex(kEstimateColors[i % kCount]);
}

// The colour of the k-th map of an estimate drawn in `base`: even maps in the estimate's colour,
// odd ones darker, so that neighbouring maps of one run stay apart.
Rgb MapShade(const Rgb& base, size_t k) {
  if (k % 2 == 0) return base;
  auto darker = [](uint8_t c) { return static_cast<uint8_t>(c * 0.55); };
  return {darker(base.r), darker(base.g), darker(base.b)};
}

// What the top view draws of one result: its aligned estimate as one piece; with map ids, each
// run of consecutive poses of one aligned map as its own piece (in the map's own alignment),
// with the index of that map among the result's aligned maps.
struct Piece {
  Trajectory poses;
  size_t map_index = 0;
};

std::vector<Piece> PlottedPieces(const EvaluationResult& r) {
  if (!r.segments) return {{r.aligned_estimate, 0}};
  const SegmentedAteResult& g = *r.segments;
  std::map<int, size_t> index_of_aligned_map;
  for (const SegmentResult& s : g.segments) {
    if (s.evaluated) index_of_aligned_map.emplace(s.map_id, index_of_aligned_map.size());
  }
  std::vector<Piece> pieces;
  for (size_t i = 0; i < g.aligned_estimate.size(); ++i) {
    const auto map = index_of_aligned_map.find(g.map_ids[i]);
    if (map == index_of_aligned_map.end()) continue;  // not aligned: no place in the gt world
    if (pieces.empty() || i == 0 || g.map_ids[i - 1] != g.map_ids[i]) {
      pieces.push_back({{}, map->second});
    }
    pieces.back().poses.push_back(g.aligned_estimate[i]);
  }
  return pieces;
}

// The errors the right panel draws: the single alignment's, or with map ids the pooled ones.
const std::vector<PoseError>& PlottedErrors(const EvaluationResult& r) {
  return r.segments ? r.segments->per_pose : r.ate.per_pose;
}

struct Box {
  double x0, y0, x1, y1;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
};

// A data window [x_lo, x_hi] x [y_lo, y_hi] drawn in `box` (y up).
struct Axes {
  Box box;
  double x_lo, x_hi, y_lo, y_hi;
  Eigen::Vector2d ToPixel(double x, double y) const {
    return {box.x0 + (x - x_lo) / (x_hi - x_lo) * box.width(),
            box.y1 - (y - y_lo) / (y_hi - y_lo) * box.height()};
  }
};

// 1, 2 or 5 times a power of ten, close to range / target.
double NiceStep(double range, int target) {
  const double raw = std::max(range, 1e-12) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / magnitude;
  const double nice = fraction < 1.5 ? 1.0 : fraction < 3.5 ? 2.0 : fraction < 7.5 ? 5.0 : 10.0;
  return nice * magnitude;
}

std::string FormatTick(double value, double step) {
  const int decimals = std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 9);
  if (std::abs(value) < step * 1e-6) value = 0.0;  // no "-0.00"
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

// Grid, frame, tick labels and axis labels of `axes` with ticks every x_step / y_step.
void DrawAxes(Canvas& canvas, const Axes& axes, double x_step, double y_step,
              const std::string& x_label, const std::string& y_label) {
  const Box& b = axes.box;
  for (double x = std::ceil(axes.x_lo / x_step - 1e-9) * x_step; x <= axes.x_hi + 1e-9 * x_step;
       x += x_step) {
    const double px = axes.ToPixel(x, 0).x();
    canvas.Line({px, b.y0}, {px, b.y1}, kGrid, 1.0);
    canvas.Line({px, b.y1}, {px, b.y1 + 5}, kFrame, 1.0);
    canvas.Text({px, b.y1 + 9 + kTickTextHeight}, FormatTick(x, x_step), kTickTextHeight, kTickText,
                TextAlign::kCenter, false);
  }
  for (double y = std::ceil(axes.y_lo / y_step - 1e-9) * y_step; y <= axes.y_hi + 1e-9 * y_step;
       y += y_step) {
    const double py = axes.ToPixel(0, y).y();
    canvas.Line({b.x0, py}, {b.x1, py}, kGrid, 1.0);
    canvas.Line({b.x0 - 5, py}, {b.x0, py}, kFrame, 1.0);
    canvas.Text({b.x0 - 8, py + kTickTextHeight / 2}, FormatTick(y, y_step), kTickTextHeight,
                kTickText, TextAlign::kRight, false);
  }
  canvas.Text({(b.x0 + b.x1) / 2, b.y1 + 18 + 2 * kTickTextHeight + 4}, x_label, kLabelHeight,
              kBlack, TextAlign::kCenter, false);
  canvas.Text({b.x0, b.y0 - 8}, y_label, kLabelHeight, kBlack, TextAlign::kLeft, false);
}

void DrawFrame(Canvas& canvas, const Box& b) {
  canvas.StrokeRect({b.x0, b.y0}, {b.x1, b.y1}, kFrame, 1.0);
}

// The two axes along which the ground truth extends most, in index order.
std::pair<int, int> TopViewAxes(const Trajectory& ground_truth) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const TimedPose& p : ground_truth) {
    lo = lo.cwiseMin(p.world_from_cam.translation);
    hi = hi.cwiseMax(p.world_from_cam.translation);
  }
  const Eigen::Vector3d extent = hi - lo;
  int smallest = 2;
  for (int k = 0; k < 3; ++k) {
    if (extent(k) < extent(smallest)) smallest = k;
  }
  const int first = smallest == 0 ? 1 : 0;
  const int second = smallest == 2 ? 1 : 2;
  return {first, second};
}

void DrawTopView(Canvas& canvas, const Box& area, const EvaluationReport& report) {
  // Plain variables, not a structured binding: the lambdas below capture them (clang before 16
  // cannot capture bindings; the sanitizer / fuzz build uses clang-14).
  const std::pair<int, int> axes_ab = TopViewAxes(report.ground_truth);
  const int a = axes_ab.first, b = axes_ab.second;
  const char* names = "xyz";
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_min = x_min,
         y_max = -x_min;
  auto extend = [&](const Trajectory& t) {
    for (const TimedPose& p : t) {
      x_min = std::min(x_min, p.world_from_cam.translation(a));
      x_max = std::max(x_max, p.world_from_cam.translation(a));
      y_min = std::min(y_min, p.world_from_cam.translation(b));
      y_max = std::max(y_max, p.world_from_cam.translation(b));
    }
  };
  extend(report.ground_truth);
  for (const EvaluationResult& r : report.results) {
    for (const Piece& piece : PlottedPieces(r)) extend(piece.poses);
  }
  // Equal aspect: one pixel scale for both axes, at least 1 cm visible.
  const double x_range = std::max(x_max - x_min, 0.01) * 1.08;
  const double y_range = std::max(y_max - y_min, 0.01) * 1.08;
  const double px_per_m = std::min(area.width() / x_range, area.height() / y_range);
  const double x_center = (x_min + x_max) / 2, y_center = (y_min + y_max) / 2;
  Axes axes{area, x_center - area.width() / (2 * px_per_m),
            x_center + area.width() / (2 * px_per_m), y_center - area.height() / (2 * px_per_m),
            y_center + area.height() / (2 * px_per_m)};
  const double step = NiceStep(std::max(axes.x_hi - axes.x_lo, axes.y_hi - axes.y_lo), 8);
  DrawAxes(canvas, axes, step, step, std::string(1, names[a]) + " [m]",
           std::string(1, names[b]) + " [m]");
  canvas.Text({area.x1, area.y0 - 8},
              std::string("top view (") + names[a] + "-" + names[b] + " plane, equal aspect)",
              kLabelHeight, kBlack, TextAlign::kRight, false);

  auto to_pixels = [&](const Trajectory& t) {
    std::vector<Eigen::Vector2d> points;
    points.reserve(t.size());
    for (const TimedPose& p : t)
      points.push_back(
          axes.ToPixel(p.world_from_cam.translation(a), p.world_from_cam.translation(b)));
    return points;
  };
  // Estimates first, the ground truth as a thin dark line on top: with a good estimate the two
  // overlap, and this way both stay visible.
  std::vector<std::vector<Eigen::Vector2d>> estimates;
  for (size_t i = 0; i < report.results.size(); ++i) {
    estimates.emplace_back();
    for (const Piece& piece : PlottedPieces(report.results[i])) {
      const std::vector<Eigen::Vector2d> points = to_pixels(piece.poses);
      if (estimates.back().empty()) estimates.back() = points;
      canvas.Polyline(points, MapShade(EstimateColor(i), piece.map_index), kEstimateWidth);
    }
  }
  const std::vector<Eigen::Vector2d> gt = to_pixels(report.ground_truth);
  canvas.Polyline(gt, Rgb::FromHex(kGroundTruthColor), kGroundTruthWidth);
  // Start markers on top of every line: a disc per estimate, a dark ring for the ground truth.
  for (size_t i = 0; i < estimates.size(); ++i) {
    if (!estimates[i].empty())
      canvas.Disc(estimates[i].front(), kStartRadius, EstimateColor(i), kWhite, 1.5);
  }
  if (!gt.empty()) canvas.Ring(gt.front(), kStartRadius + 3, Rgb::FromHex(kGroundTruthColor), 2.0);
  DrawFrame(canvas, area);
}

// Splits a time series where consecutive samples are much further apart than usual.
std::vector<std::vector<Eigen::Vector2d>> SplitAtGaps(const std::vector<PoseError>& errors,
                                                      const Axes& axes, double t0) {
  std::vector<double> steps;
  for (size_t k = 1; k < errors.size(); ++k)
    steps.push_back(errors[k].timestamp - errors[k - 1].timestamp);
  double median_step = 0.0;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2),
                     steps.end());
    median_step = steps[steps.size() / 2];
  }
  std::vector<std::vector<Eigen::Vector2d>> pieces(1);
  for (size_t k = 0; k < errors.size(); ++k) {
    if (k > 0 && median_step > 0 &&
        errors[k].timestamp - errors[k - 1].timestamp > 5 * median_step) {
      pieces.emplace_back();
    }
    pieces.back().push_back(axes.ToPixel(errors[k].timestamp - t0, errors[k].error));
  }
  return pieces;
}

void DrawErrorOverTime(Canvas& canvas, const Box& area, const EvaluationReport& report) {
  double t0 = std::numeric_limits<double>::infinity();
  for (const TimedPose& p : report.ground_truth) t0 = std::min(t0, p.timestamp);
  double t_max = 0.0, e_max = 0.0;
  for (const EvaluationResult& r : report.results) {
    for (const PoseError& e : PlottedErrors(r)) {
      t_max = std::max(t_max, e.timestamp - t0);
      e_max = std::max(e_max, e.error);
    }
  }
  if (!(t_max > 0)) t_max = 1.0;
  // At least 0.1 mm tall, so that a perfect estimate does not make a degenerate axis.
  const Axes axes{area, 0.0, t_max * 1.02, 0.0, std::max(e_max * 1.1, 1e-4)};
  DrawAxes(canvas, axes, NiceStep(axes.x_hi, 8), NiceStep(axes.y_hi, 6),
           "time since the ground truth starts [s]", "ATE position error [m]");
  canvas.Text({area.x1, area.y0 - 8}, "error over time", kLabelHeight, kBlack, TextAlign::kRight,
              false);
  for (size_t i = 0; i < report.results.size(); ++i) {
    for (const auto& piece : SplitAtGaps(PlottedErrors(report.results[i]), axes, t0)) {
      canvas.Polyline(piece, EstimateColor(i), 1.0);
    }
  }
  DrawFrame(canvas, area);
}

std::string FormatMeters(double value) {
  char buf[32];
  std::snprintf(buf, sizeof(buf),
                value < 1e-3  ? "%.3g m"
                : value < 0.1 ? "%.4f m"
                              : "%.3f m",
                value);
  return buf;
}

void DrawTitleAndLegend(Canvas& canvas, double width, const EvaluationReport& report,
                        const PlotOptions& options) {
  std::string title = options.title.empty() ? "" : options.title + "  |  ";
  title += "ATE RMSE";
  for (size_t i = 0; i < report.results.size(); ++i) {
    const EvaluationResult& r = report.results[i];
    title += (i == 0 ? ": " : ",  ") + (r.label.empty() ? "" : r.label + " ") +
             FormatMeters(r.segments ? r.segments->pooled.rmse : r.ate.errors.rmse) +
             (r.segments ? " per map" : "");
  }
  title += "  |  " + AlignmentTypeName(report.options.alignment) + " alignment";
  canvas.Text({width / 2, 30}, title, kTitleHeight, kBlack, TextAlign::kCenter, true);

  // Legend: swatch + text items, centred on one line under the title.
  struct Item {
    std::string text;
    Rgb color;
    bool disc;
  };
  std::vector<Item> items = {{"ground truth", Rgb::FromHex(kGroundTruthColor), false}};
  for (size_t i = 0; i < report.results.size(); ++i) {
    const EvaluationResult& r = report.results[i];
    std::string text = (r.label.empty() ? "estimate" : r.label) + " (" +
                       std::to_string(r.ate.num_matched) + " matched";
    if (report.options.alignment == AlignmentType::kSim3 && !r.segments) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), ", scale %.3f", r.ate.gt_world_from_est_world.scale);
      text += buf;
    }
    if (r.segments) {
      text += ", " + std::to_string(r.segments->num_evaluated) + " of " +
              std::to_string(r.segments->segments.size()) + " maps aligned";
    }
    items.push_back({text + ")", EstimateColor(i), false});
  }
  items.push_back({"start", Rgb::FromHex(0x9a9a9a), true});
  constexpr double kSwatch = 26.0, kGap = 8.0, kSpacing = 28.0;
  double total = 0.0;
  for (const Item& item : items)
    total += kSwatch + kGap + canvas.TextWidth(item.text, kLegendHeight, false) + kSpacing;
  double x = std::max(10.0, (width - total + kSpacing) / 2);
  const double y = 58;
  for (const Item& item : items) {
    if (item.disc) {
      canvas.Disc({x + kSwatch / 2, y - kLegendHeight / 2}, kStartRadius, item.color, kWhite, 1.5);
      canvas.Ring({x + kSwatch / 2, y - kLegendHeight / 2}, kStartRadius + 3,
                  Rgb::FromHex(kGroundTruthColor), 2.0);
    } else {
      canvas.Line({x, y - kLegendHeight / 2}, {x + kSwatch, y - kLegendHeight / 2}, item.color,
                  3.0);
    }
    x += kSwatch + kGap;
    canvas.Text({x, y}, item.text, kLegendHeight, kBlack, TextAlign::kLeft, false);
    x += canvas.TextWidth(item.text, kLegendHeight, false) + kSpacing;
  }
}

void RenderPlot(Canvas& canvas, const EvaluationReport& report, const PlotOptions& options) {
  const double w = options.width, h = options.height;
  DrawTitleAndLegend(canvas, w, report, options);
  constexpr double kTop = 100, kBottom = 62, kLeft = 72, kRight = 24;
  const double split = std::round(w * 0.5);
  DrawTopView(canvas, Box{kLeft, kTop, split - kRight, h - kBottom}, report);
  DrawErrorOverTime(canvas, Box{split + kLeft, kTop, w - kRight, h - kBottom}, report);
}

void CheckPlotInputs(const EvaluationReport& report, const PlotOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("plot options: " + why);
  if (report.results.empty()) throw InvalidArgument("plot: the report has no evaluated estimate");
  if (report.ground_truth.empty()) throw InvalidArgument("plot: the report has no ground truth");
}

}  // namespace

bool PlotOptions::Check(std::string* why) const {
  if (width < 400 || height < 250 || width > 20000 || height > 20000) {
    if (why != nullptr) {
      *why = "width and height must be in [400, 20000] x [250, 20000] pixels, got " +
             std::to_string(width) + " x " + std::to_string(height);
    }
    return false;
  }
  return true;
}

void WritePlotPng(const std::string& path, const EvaluationReport& report,
                  const PlotOptions& options) {
  CheckPlotInputs(report, options);
  PngCanvas canvas(options.width, options.height);
  RenderPlot(canvas, report, options);
  canvas.Save(path);
}

std::string RenderPlotSvg(const EvaluationReport& report, const PlotOptions& options) {
  CheckPlotInputs(report, options);
  SvgCanvas canvas(options.width, options.height);
  canvas.FillRect({0, 0}, {static_cast<double>(options.width), static_cast<double>(options.height)},
                  kWhite);
  RenderPlot(canvas, report, options);
  return canvas.Document();
}

void WritePlotSvg(const std::string& path, const EvaluationReport& report,
                  const PlotOptions& options) {
  WriteFileAtomically(path, RenderPlotSvg(report, options));
}

}  // namespace dfslam::eval
