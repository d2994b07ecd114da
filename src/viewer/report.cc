// The offline report page: the embedded template (src/viewer/web/report.html) filled with
// three.js, the shared drawing script, the scene JSON, the summary and the plots.
#include "dfslam/viewer/report.h"

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/text.h"
#include "viewer/web_assets.h"

namespace dfslam::viewer {
namespace {

// Replaces the one occurrence of `marker` in `page`; CHECK-fails if the template lacks it.
void Fill(const std::string& marker, const std::string& text, std::string* page) {
  const size_t at = page->find(marker);
  CHECK(at != std::string::npos) << "report.html has no " << marker;
  page->replace(at, marker.size(), text);
}

std::string ReadThreeFile(const std::string& dir, const std::string& relative) {
  const std::string path = JoinPath(dir, relative);
  RequireFile(path, "three.js file (Debian package libjs-three: scripts/install_deps.sh)");
  return ReadFileToString(path);
}

// The <svg ...> element of an SVG document (without an XML declaration before it).
std::string SvgElement(const std::string& document) {
  const size_t start = document.find("<svg");
  return start == std::string::npos ? std::string() : document.substr(start);
}

}  // namespace

ThreeJs LoadThreeJs(const std::string& dir) {
  ThreeJs three;
  three.three = ReadThreeFile(dir, "three.min.js");
  three.orbit_controls = ReadThreeFile(dir, "examples/js/controls/OrbitControls.js");
  return three;
}

void AddEvaluation(const eval::EvaluationResult& result, const Trajectory& estimate,
                   const Trajectory& ground_truth, Scene* scene) {
  CHECK(scene != nullptr);
  scene->trajectory = CameraCentres(estimate);
  scene->trajectory_error.assign(estimate.size(), -1.0);
  for (const eval::PoseError& e : result.ate.per_pose) {
    if (e.est_index >= 0 && e.est_index < static_cast<int>(estimate.size())) {
      scene->trajectory_error[e.est_index] = e.error;
    }
  }
  const Sim3d est_world_from_gt_world = result.ate.gt_world_from_est_world.Inverse();
  scene->ground_truth.clear();
  for (const TimedPose& pose : ground_truth) {
    scene->ground_truth.push_back(est_world_from_gt_world * pose.world_from_cam.translation);
  }
}

std::string RenderReportHtml(const Scene& scene, const ReportContent& content,
                             const ThreeJs& three) {
  std::string page = web_internal::WebAssetText("report.html");
  Fill("@TITLE@", EscapeXml(content.title), &page);
  Fill("@SUBTITLE@", EscapeXml(content.subtitle), &page);
  std::string rows;
  for (const auto& [name, value] : content.summary) {
    rows += "<tr><td>" + EscapeXml(name) + "</td><td>" + EscapeXml(value) + "</td></tr>";
  }
  Fill("@SUMMARY@", rows, &page);
  Fill("@PLOTS@", SvgElement(content.plots_svg), &page);
  // Scripts last: their text may contain the other markers.
  Fill("/*@SCENE_JSON@*/", SceneToJson(scene), &page);
  Fill("/*@SCENE_JS@*/", web_internal::WebAssetText("scene.js"), &page);
  Fill("/*@ORBIT_CONTROLS@*/", three.orbit_controls, &page);
  Fill("/*@THREE_JS@*/", three.three, &page);
  return page;
}

}  // namespace dfslam::viewer
