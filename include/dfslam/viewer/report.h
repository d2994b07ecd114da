// The offline report of dfslam_report: one self-contained HTML file (three.js embedded, opens
// from disk without a server) with the 3-D map, the estimated trajectory coloured by its ATE,
// a summary table and dfslam_eval's plots. Format and options: docs/viewer.md.
//
//   Scene scene = SceneFromMap(map);
//   AddEvaluation(report.results[0], estimate, report.ground_truth, &scene);
//   ReportContent content{"room", "...", {{"keyframes", "12"}}, eval::RenderPlotSvg(report)};
//   WriteFileAtomically("report.html", RenderReportHtml(scene, content, LoadThreeJs()));
#ifndef DFSLAM_VIEWER_REPORT_H_
#define DFSLAM_VIEWER_REPORT_H_

#include <string>
#include <utility>
#include <vector>

#include "dfslam/eval/evaluation.h"
#include "dfslam/geometry/trajectory.h"
#include "dfslam/viewer/scene.h"

namespace dfslam::viewer {

// Where Debian's libjs-three installs three.js (three.min.js, examples/js/controls/...).
inline constexpr const char* kDefaultThreeJsDir = "/usr/share/javascript/three";

// three.min.js and OrbitControls.js as the libjs-three package installs them.
struct ThreeJs {
  std::string three;           // <dir>/three.min.js
  std::string orbit_controls;  // <dir>/examples/js/controls/OrbitControls.js
};

// Throws FileError naming the missing file (and the package that installs it).
ThreeJs LoadThreeJs(const std::string& dir = kDefaultThreeJsDir);

struct ReportContent {
  std::string title;                                         // page heading (HTML-escaped)
  std::string subtitle;                                      // one line under it (HTML-escaped)
  std::vector<std::pair<std::string, std::string>> summary;  // table rows (escaped)
  std::string plots_svg;  // an SVG document (eval::RenderPlotSvg), or "" for no plots
};

// The estimate as the scene's trajectory, coloured by `result`'s per-pose ATE (-1 where no
// ground-truth pose matched), and the ground truth mapped into the estimate's (= the map's)
// world by the inverse of the ATE alignment. `estimate` is the trajectory `result` evaluated.
void AddEvaluation(const eval::EvaluationResult& result, const Trajectory& estimate,
                   const Trajectory& ground_truth, Scene* scene);

// The whole page.
std::string RenderReportHtml(const Scene& scene, const ReportContent& content,
                             const ThreeJs& three);

}  // namespace dfslam::viewer

#endif  // DFSLAM_VIEWER_REPORT_H_
