// Writing Settings back as an ORB-SLAM2-format YAML file (for rendered sequences and for users
// who want a complete file with every dfslam key spelled out).
#include <filesystem>
#include <sstream>

#include "dfslam/io/settings.h"
#include "dfslam/util/file.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;
using io_internal::FormatDouble;

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

std::string AbsolutePath(const std::string& path) {
  return fs::absolute(fs::path(path)).lexically_normal().string();
}

void WriteMatrix(std::ostringstream& out, const std::string& key, const cv::Mat& m) {
  out << key << ": !!opencv-matrix\n"
      << "   rows: " << m.rows << "\n   cols: " << m.cols << "\n   dt: d\n   data: [";
  cv::Mat m64;
  m.convertTo(m64, CV_64F);
  for (int r = 0; r < m64.rows; ++r) {
    for (int c = 0; c < m64.cols; ++c) {
      out << ((r || c) ? ", " : "") << FormatDouble(m64.at<double>(r, c));
    }
  }
  out << "]\n";
}

void WriteSide(std::ostringstream& out, const std::string& name, const RectificationSide& side) {
  out << name << ".height: " << side.size.height << "\n"
      << name << ".width: " << side.size.width << "\n";
  WriteMatrix(out, name + ".K", side.K);
  WriteMatrix(out, name + ".D", side.D);
  WriteMatrix(out, name + ".R", side.R);
  WriteMatrix(out, name + ".P", side.P);
}

void WriteMatcher(std::ostringstream& out, const char* name, const MatcherThresholds& m) {
  const std::string prefix = std::string("Matcher.") + name + ".";
  out << prefix << "strict: " << FormatDouble(m.strict) << "\n"
      << prefix << "loose: " << FormatDouble(m.loose) << "\n"
      << prefix << "ratio: " << FormatDouble(m.ratio) << "\n";
}

}  // namespace

std::string FormatSettings(const Settings& s) {
  std::ostringstream out;
  const Camera& cam = s.camera;
  out << "%YAML:1.0\n"
      << "# dfslam settings: ORB-SLAM2 keys plus dfslam's own (docs/settings.md).\n\n"
      << "# Camera calibration (pinhole, OpenCV radial-tangential distortion)\n"
      << "Camera.fx: " << FormatDouble(cam.fx) << "\nCamera.fy: " << FormatDouble(cam.fy)
      << "\nCamera.cx: " << FormatDouble(cam.cx) << "\nCamera.cy: " << FormatDouble(cam.cy)
      << "\n\n"
      << "Camera.k1: " << FormatDouble(cam.distortion[0])
      << "\nCamera.k2: " << FormatDouble(cam.distortion[1])
      << "\nCamera.p1: " << FormatDouble(cam.distortion[2])
      << "\nCamera.p2: " << FormatDouble(cam.distortion[3])
      << "\nCamera.k3: " << FormatDouble(cam.distortion[4]) << "\n\n";
  if (cam.width > 0)
    out << "Camera.width: " << cam.width << "\nCamera.height: " << cam.height << "\n\n";
  out << "# Camera frames per second\nCamera.fps: " << FormatDouble(s.fps) << "\n\n"
      << "# Stereo baseline (or IR projector baseline) times fx; 0 for monocular\n"
      << "Camera.bf: " << FormatDouble(cam.bf) << "\n\n"
      << "# Colour order of the images (0: BGR, 1: RGB; ignored for grayscale)\n"
      << "Camera.RGB: " << (s.rgb ? 1 : 0) << "\n\n"
      << "# Close/far threshold in baselines\nThDepth: " << FormatDouble(s.th_depth) << "\n\n"
      << "# Raw depth units per metre\nDepthMapFactor: " << FormatDouble(cam.depth_map_factor)
      << "\n\n";
  if (s.rectification) {
    out << "# Stereo rectification of the raw images (Camera.* are the rectified intrinsics)\n";
    WriteSide(out, "LEFT", s.rectification->left);
    out << "\n";
    WriteSide(out, "RIGHT", s.rectification->right);
    out << "\n";
  }
  const ExtractorSettings& e = s.extractor;
  out << "# Keypoint detector (FAST on a grid, scale pyramid), shared by every descriptor\n"
      << "ORBextractor.nFeatures: " << e.num_features << "\n"
      << "ORBextractor.scaleFactor: " << FormatDouble(e.scale_factor) << "\n"
      << "ORBextractor.nLevels: " << e.num_levels << "\n"
      << "ORBextractor.iniThFAST: " << e.initial_fast_threshold << "\n"
      << "ORBextractor.minThFAST: " << e.min_fast_threshold << "\n\n"
      << "# dfslam: descriptor, vocabulary, matcher thresholds, determinism\n"
      << "Descriptor.type: " << Quoted(DescriptorTypeName(s.descriptor)) << "\n"
      << "Descriptor.model: " << Quoted(AbsolutePath(s.descriptor_model)) << "\n"
      << "Descriptor.executor: " << Quoted(DescriptorExecutorName(s.descriptor_executor)) << "\n"
      << "Descriptor.precision: " << Quoted(DescriptorPrecisionName(s.descriptor_precision))
      << "\n";
  const OnnxDescriptorSettings& o = s.onnx;
  out << "Descriptor.patchSize: " << o.patch_size << "\n"
      << "Descriptor.patchSupport: " << FormatDouble(o.patch_support) << "\n"
      << "Descriptor.rotate: " << (o.rotate ? 1 : 0) << "\n"
      << "Descriptor.normalization: " << Quoted(DescriptorNormalizationName(o.normalization))
      << "\n";
  if (o.normalization == DescriptorNormalization::kFixed) {
    out << "Descriptor.inputScale: " << FormatDouble(o.input_scale) << "\n"
        << "Descriptor.inputOffset: " << FormatDouble(o.input_offset) << "\n";
  }
  out << "Descriptor.outputDims: " << o.output_dims << "\n"
      << "Descriptor.l2Normalize: " << (o.l2_normalize ? 1 : 0) << "\n";
  if (!s.vocabulary_path.empty())
    out << "Vocabulary.path: " << Quoted(AbsolutePath(s.vocabulary_path)) << "\n";
  WriteMatcher(out, "orb", s.matcher_orb);
  WriteMatcher(out, "tfeat", s.matcher_tfeat);
  WriteMatcher(out, "onnx", s.matcher_onnx);
  out << "System.deterministic: " << (s.deterministic ? 1 : 0) << "\n";
  out << "Tracking.multiMap: " << (s.multi_map ? 1 : 0) << "\n";
  out << "Tracking.lostSecondsBeforeNewMap: " << s.lost_seconds_before_new_map << "\n";
  out << "Tracking.rotationOnlySeconds: " << s.rotation_only_seconds << "\n";
  out << "Tracking.busyMapperWaitMs: " << s.busy_mapper_wait_ms << "\n";
  out << "LocalMapping.clearBadPointLinks: " << (s.clear_bad_point_links ? 1 : 0) << "\n";
  return out.str();
}

void WriteSettings(const std::string& path, const Settings& settings) {
  WriteFileAtomically(path, FormatSettings(settings));
}

}  // namespace dfslam
