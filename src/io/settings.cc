// Reading and validating settings files. Each key is read through KeyReader, which throws a
// SettingsError "<file>: <key>: <problem>" for anything missing, mistyped or out of range.
#include "dfslam/io/settings.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/core/persistence.hpp>
#include <set>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;
using io_internal::FormatDouble;

constexpr double kInf = std::numeric_limits<double>::infinity();

// A closed or open interval for a numeric key, with its description for messages.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  bool Contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string Describe() const {
    if (lo == -kInf && hi == kInf) return "a number";
    if (hi == kInf) return std::string("a number ") + (lo_open ? "> " : ">= ") + FormatDouble(lo);
    return std::string("a number in ") + (lo_open ? "(" : "[") + FormatDouble(lo) + ", " +
           FormatDouble(hi) + (hi_open ? ")" : "]");
  }
};
const Range kAnyNumber{};
const Range kPositive{0.0, kInf, true, false};
const Range kNonNegative{0.0, kInf, false, false};

// Every key the loader understands (Viewer.* is accepted and ignored as well).
const std::set<std::string>& KnownKeys() {
  static const std::set<std::string> keys = {"Camera.type",
                                             "Camera.fx",
                                             "Camera.fy",
                                             "Camera.cx",
                                             "Camera.cy",
                                             "Camera.k1",
                                             "Camera.k2",
                                             "Camera.p1",
                                             "Camera.p2",
                                             "Camera.k3",
                                             "Camera.width",
                                             "Camera.height",
                                             "Camera.fps",
                                             "Camera.bf",
                                             "Camera.RGB",
                                             "ThDepth",
                                             "DepthMapFactor",
                                             "ORBextractor.nFeatures",
                                             "ORBextractor.scaleFactor",
                                             "ORBextractor.nLevels",
                                             "ORBextractor.iniThFAST",
                                             "ORBextractor.minThFAST",
                                             "Descriptor.type",
                                             "Descriptor.model",
                                             "Descriptor.executor",
                                             "Descriptor.precision",
                                             "Descriptor.patchSize",
                                             "Descriptor.patchSupport",
                                             "Descriptor.rotate",
                                             "Descriptor.normalization",
                                             "Descriptor.inputScale",
                                             "Descriptor.inputOffset",
                                             "Descriptor.outputDims",
                                             "Descriptor.l2Normalize",
                                             "Vocabulary.path",
                                             "Matcher.orb.strict",
                                             "Matcher.orb.loose",
                                             "Matcher.orb.ratio",
                                             "Matcher.tfeat.strict",
                                             "Matcher.tfeat.loose",
                                             "Matcher.tfeat.ratio",
                                             "Matcher.onnx.strict",
                                             "Matcher.onnx.loose",
                                             "Matcher.onnx.ratio",
                                             "System.deterministic",
                                             "Tracking.multiMap",
                                             "Tracking.lostSecondsBeforeNewMap",
                                             "Tracking.rotationOnlySeconds",
                                             "Tracking.busyMapperWaitMs",
                                             "LocalMapping.clearBadPointLinks",
                                             "LEFT.height",
                                             "LEFT.width",
                                             "LEFT.K",
                                             "LEFT.D",
                                             "LEFT.R",
                                             "LEFT.P",
                                             "RIGHT.height",
                                             "RIGHT.width",
                                             "RIGHT.K",
                                             "RIGHT.D",
                                             "RIGHT.R",
                                             "RIGHT.P"};
  return keys;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

class KeyReader {
 public:
  KeyReader(const cv::FileNode& root, std::string path) : root_(root), path_(std::move(path)) {}

  const std::string& path() const { return path_; }

  bool Has(const std::string& key) const {
    const cv::FileNode node = root_[key];
    return !node.empty() && !node.isNone();
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const {
    throw SettingsError(DescribeProblem(path_, key, problem));
  }

  void Require(const std::string& key, const std::string& expected) const {
    if (!Has(key)) Fail(key, "required key is missing (expected " + expected + ")");
  }

  // The key's number, or `fallback` when absent (required when there is no fallback).
  double Real(const std::string& key, std::optional<double> fallback, const Range& range) const {
    if (!Has(key)) {
      if (!fallback) Fail(key, "required key is missing (expected " + range.Describe() + ")");
      return *fallback;
    }
    const double value = NumberOf(key, range.Describe());
    if (!range.Contains(value)) {
      Fail(key, "expected " + range.Describe() + ", got " + FormatDouble(value));
    }
    return value;
  }

  int Integer(const std::string& key, std::optional<int> fallback, int lo, int hi) const {
    const std::string expected =
        "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!Has(key)) {
      if (!fallback) Fail(key, "required key is missing (expected " + expected + ")");
      return *fallback;
    }
    const double value = NumberOf(key, expected);
    if (value != std::floor(value))
      Fail(key, "expected " + expected + ", got " + FormatDouble(value));
    if (value < lo || value > hi)
      Fail(key, "expected " + expected + ", got " + FormatDouble(value));
    return static_cast<int>(value);
  }

  std::string Text(const std::string& key, const std::string& fallback) const {
    if (!Has(key)) return fallback;
    const cv::FileNode node = root_[key];
    if (!node.isString()) Fail(key, "expected a string, got " + TypeName(node));
    return node.string();
  }

  // An !!opencv-matrix of any shape, converted to CV_64F; `expected` describes the shape.
  cv::Mat Matrix(const std::string& key, const std::string& expected) const {
    if (!Has(key)) Fail(key, "required key is missing (expected " + expected + ")");
    const cv::FileNode node = root_[key];
    // OpenCV allocates rows x cols before it reads the data: a hostile "rows: 100000" made it
    // allocate gigabytes (a fuzz finding), so the size is checked first (the largest settings
    // matrix is 3x4).
    if (node.isMap()) {
      const double rows = static_cast<double>(node["rows"]);
      const double cols = static_cast<double>(node["cols"]);
      if (!(rows >= 0 && cols >= 0 && rows * cols <= 64)) {
        Fail(key, "expected " + expected + ", got rows: " + FormatDouble(rows) +
                      ", cols: " + FormatDouble(cols));
      }
    }
    cv::Mat m;
    try {
      if (node.isMap()) node >> m;
    } catch (const cv::Exception& e) {
      Fail(key, "expected " + expected + ": " + e.err);
    }
    if (m.empty()) Fail(key, "expected " + expected + ", got " + TypeName(node));
    if (m.channels() != 1) Fail(key, "expected " + expected + " with one channel");
    cv::Mat m64;
    m.convertTo(m64, CV_64F);
    if (!cv::checkRange(m64)) Fail(key, "matrix has non-finite entries");
    return m64;
  }

  cv::Mat Matrix(const std::string& key, int rows, int cols) const {
    const std::string expected =
        "an !!opencv-matrix of " + std::to_string(rows) + "x" + std::to_string(cols);
    cv::Mat m = Matrix(key, expected);
    if (m.rows != rows || m.cols != cols) {
      Fail(key, "expected " + expected + ", got " + std::to_string(m.rows) + "x" +
                    std::to_string(m.cols));
    }
    return m;
  }

 private:
  static std::string TypeName(const cv::FileNode& node) {
    if (node.isString() && (node.string().empty() || node.string() == "..."))
      return "an empty value";
    if (node.isString()) return "the string '" + node.string() + "'";
    if (node.isSeq()) return "a sequence";
    if (node.isMap()) return "a map";
    if (node.isInt() || node.isReal()) return "a number";
    return "an empty value";
  }

  double NumberOf(const std::string& key, const std::string& expected) const {
    const cv::FileNode node = root_[key];
    if (node.isInt()) return static_cast<int>(node);
    if (node.isReal()) {
      const double value = static_cast<double>(node);
      if (!std::isfinite(value)) Fail(key, "expected " + expected + ", got " + FormatDouble(value));
      return value;
    }
    Fail(key, "expected " + expected + ", got " + TypeName(node));
  }

  cv::FileNode root_;
  std::string path_;
};

// `value` as written in the settings file, resolved against the file's folder.
std::string ResolvePath(const std::string& settings_path, const std::string& value) {
  fs::path p(value);
  if (p.is_relative()) p = fs::path(settings_path).parent_path() / p;
  return fs::absolute(p).lexically_normal().string();
}

void ReadCamera(const KeyReader& keys, Settings* s) {
  if (keys.Has("Camera.type") && Lower(keys.Text("Camera.type", "")) != "pinhole") {
    keys.Fail("Camera.type",
              "only \"PinHole\" is supported, got '" + keys.Text("Camera.type", "") + "'");
  }
  Camera& cam = s->camera;
  cam.fx = keys.Real("Camera.fx", std::nullopt, kPositive);
  cam.fy = keys.Real("Camera.fy", std::nullopt, kPositive);
  cam.width = keys.Integer("Camera.width", 0, 0, 100000);
  cam.height = keys.Integer("Camera.height", 0, 0, 100000);
  if ((cam.width > 0) != (cam.height > 0)) {
    keys.Fail(cam.width > 0 ? "Camera.height" : "Camera.width",
              "Camera.width and Camera.height must be given together (or both left out / 0)");
  }
  const Range cx_range = cam.width > 0 ? Range{0.0, double(cam.width)} : kAnyNumber;
  const Range cy_range = cam.height > 0 ? Range{0.0, double(cam.height)} : kAnyNumber;
  cam.cx = keys.Real("Camera.cx", std::nullopt, cx_range);
  cam.cy = keys.Real("Camera.cy", std::nullopt, cy_range);
  cam.distortion = {keys.Real("Camera.k1", std::nullopt, kAnyNumber),
                    keys.Real("Camera.k2", std::nullopt, kAnyNumber),
                    keys.Real("Camera.p1", std::nullopt, kAnyNumber),
                    keys.Real("Camera.p2", std::nullopt, kAnyNumber),
                    keys.Real("Camera.k3", 0.0, kAnyNumber)};
  s->fps = keys.Real("Camera.fps", std::nullopt, Range{0.0, 1000.0, true, false});
  cam.bf = keys.Real("Camera.bf", 0.0, kNonNegative);
  s->rgb = keys.Integer("Camera.RGB", 1, 0, 1) == 1;
  s->th_depth = keys.Real("ThDepth", 0.0, kNonNegative);
  cam.depth_map_factor = keys.Real("DepthMapFactor", 1.0, kPositive);
}

void ReadExtractor(const KeyReader& keys, ExtractorSettings* e) {
  e->num_features = keys.Integer("ORBextractor.nFeatures", std::nullopt, 1, 1000000);
  e->scale_factor =
      keys.Real("ORBextractor.scaleFactor", std::nullopt, Range{1.0, 4.0, true, false});
  e->num_levels = keys.Integer("ORBextractor.nLevels", std::nullopt, 1, 32);
  e->initial_fast_threshold = keys.Integer("ORBextractor.iniThFAST", std::nullopt, 1, 255);
  e->min_fast_threshold =
      keys.Integer("ORBextractor.minThFAST", std::nullopt, 1, e->initial_fast_threshold);
}

MatcherThresholds ReadMatcher(const KeyReader& keys, DescriptorType type) {
  const std::string prefix = std::string("Matcher.") + DescriptorTypeName(type) + ".";
  const MatcherThresholds defaults = DefaultMatcherThresholds(type);
  // Hamming distances of 256-bit ORB lie in [0, 256]; L2 distances of unit vectors in [0, 2].
  const Range distance{0.0, type == DescriptorType::kOrb ? 256.0 : 2.0};
  MatcherThresholds m;
  m.strict = keys.Real(prefix + "strict", defaults.strict, distance);
  m.loose = keys.Real(prefix + "loose", defaults.loose, distance);
  m.ratio = keys.Real(prefix + "ratio", defaults.ratio, Range{0.0, 1.0, true, false});
  if (m.loose < m.strict) {
    keys.Fail(prefix + "loose", "must be >= " + prefix + "strict (" + FormatDouble(m.strict) +
                                    "), got " + FormatDouble(m.loose));
  }
  return m;
}

void ReadOnnxDescriptor(const KeyReader& keys, OnnxDescriptorSettings* o) {
  o->patch_size = keys.Integer("Descriptor.patchSize", 32, 8, 128);
  o->patch_support = keys.Real("Descriptor.patchSupport", 32.0, Range{0.0, 256.0, true, false});
  o->rotate = keys.Integer("Descriptor.rotate", 1, 0, 1) == 1;
  const std::string normalization = Lower(keys.Text("Descriptor.normalization", "patch"));
  if (normalization == "patch") {
    o->normalization = DescriptorNormalization::kPerPatch;
  } else if (normalization == "fixed") {
    o->normalization = DescriptorNormalization::kFixed;
  } else {
    keys.Fail("Descriptor.normalization",
              "expected \"patch\" (per-patch mean / std) or \"fixed\" (inputScale, inputOffset), "
              "got '" +
                  normalization + "'");
  }
  o->input_scale = keys.Real("Descriptor.inputScale", 1.0, kAnyNumber);
  if (o->input_scale == 0.0) keys.Fail("Descriptor.inputScale", "must not be 0");
  o->input_offset = keys.Real("Descriptor.inputOffset", 0.0, kAnyNumber);
  const bool fixed = o->normalization == DescriptorNormalization::kFixed;
  for (const char* key : {"Descriptor.inputScale", "Descriptor.inputOffset"}) {
    if (keys.Has(key) && !fixed) {
      keys.Fail(key, "only applies with Descriptor.normalization \"fixed\"");
    }
  }
  o->output_dims = keys.Integer("Descriptor.outputDims", 128, 1, 128);
  o->l2_normalize = keys.Integer("Descriptor.l2Normalize", 1, 0, 1) == 1;
}

void ReadDescriptor(const KeyReader& keys, Settings* s) {
  const std::string type = keys.Text("Descriptor.type", "orb");
  const std::optional<DescriptorType> parsed = ParseDescriptorType(type);
  if (!parsed) {
    keys.Fail("Descriptor.type", "expected \"orb\", \"tfeat\" or \"onnx\", got '" + type + "'");
  }
  s->descriptor = *parsed;
  if (keys.Has("Descriptor.model")) {
    const std::string model = keys.Text("Descriptor.model", "");
    if (model.empty()) keys.Fail("Descriptor.model", "expected a path to an ONNX file, got \"\"");
    s->descriptor_model = ResolvePath(keys.path(), model);
  }
  const std::string executor = keys.Text("Descriptor.executor", "native");
  const std::optional<DescriptorExecutor> exec = ParseDescriptorExecutor(executor);
  if (!exec)
    keys.Fail("Descriptor.executor", "expected \"native\" or \"opencv\", got '" + executor + "'");
  s->descriptor_executor = *exec;
  const std::string precision = keys.Text("Descriptor.precision", "fp32");
  const std::optional<DescriptorPrecision> prec = ParseDescriptorPrecision(precision);
  if (!prec) {
    keys.Fail("Descriptor.precision",
              "expected \"fp32\", \"bf16\", \"int8\" or \"auto\", got '" + precision + "'");
  }
  if (*prec != DescriptorPrecision::kFp32 && *exec == DescriptorExecutor::kOpenCv) {
    keys.Fail("Descriptor.precision",
              "must be \"fp32\" with Descriptor.executor \"opencv\", got '" + precision + "'");
  }
  s->descriptor_precision = *prec;
  const std::string vocabulary = keys.Text("Vocabulary.path", "");
  if (!vocabulary.empty()) s->vocabulary_path = ResolvePath(keys.path(), vocabulary);
  s->matcher_orb = ReadMatcher(keys, DescriptorType::kOrb);
  s->matcher_tfeat = ReadMatcher(keys, DescriptorType::kTFeat);
  s->matcher_onnx = ReadMatcher(keys, DescriptorType::kOnnx);
  ReadOnnxDescriptor(keys, &s->onnx);
  if (s->descriptor == DescriptorType::kOnnx) {
    if (!keys.Has("Descriptor.model")) {
      keys.Fail("Descriptor.model", "required with Descriptor.type \"onnx\" (the ONNX file)");
    }
    if (!keys.Has("Matcher.onnx.strict") || !keys.Has("Matcher.onnx.loose") ||
        !keys.Has("Matcher.onnx.ratio")) {
      LOG(WARNING) << keys.path()
                   << ": Descriptor.type onnx without Matcher.onnx.strict / loose / ratio: using "
                      "TFeat's thresholds; measure the model's own with "
                      "dfslam_descriptor_distances --settings (docs/features.md)";
    }
  }
  s->deterministic = keys.Integer("System.deterministic", 0, 0, 1) == 1;
  s->multi_map = keys.Integer("Tracking.multiMap", 1, 0, 1) == 1;
  s->lost_seconds_before_new_map =
      keys.Real("Tracking.lostSecondsBeforeNewMap", 1.0, Range{0.0, 3600.0});
  s->rotation_only_seconds = keys.Real("Tracking.rotationOnlySeconds", 1.0, Range{0.0, 10.0});
  s->busy_mapper_wait_ms = keys.Real("Tracking.busyMapperWaitMs", 0.0, Range{0.0, 60000.0});
  s->clear_bad_point_links = keys.Integer("LocalMapping.clearBadPointLinks", 1, 0, 1) == 1;
}

RectificationSide ReadSide(const KeyReader& keys, const std::string& side) {
  RectificationSide r;
  r.size.height = keys.Integer(side + ".height", std::nullopt, 1, 100000);
  r.size.width = keys.Integer(side + ".width", std::nullopt, 1, 100000);
  r.K = keys.Matrix(side + ".K", 3, 3);
  if (!(r.K.at<double>(0, 0) > 0.0) || !(r.K.at<double>(1, 1) > 0.0) ||
      r.K.at<double>(2, 2) != 1.0) {
    keys.Fail(side + ".K", "expected [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0");
  }
  const std::string d_key = side + ".D";
  r.D = keys.Matrix(d_key, "an !!opencv-matrix of 1x4 or 1x5 (k1 k2 p1 p2 [k3])");
  if (std::min(r.D.rows, r.D.cols) != 1 || (r.D.total() != 4 && r.D.total() != 5)) {
    keys.Fail(d_key, "expected an !!opencv-matrix of 1x4 or 1x5 (k1 k2 p1 p2 [k3]), got " +
                         std::to_string(r.D.rows) + "x" + std::to_string(r.D.cols));
  }
  r.D = r.D.reshape(1, 1);
  r.R = keys.Matrix(side + ".R", 3, 3);
  const cv::Mat should_be_identity = r.R * r.R.t();
  if (cv::norm(should_be_identity, cv::Mat::eye(3, 3, CV_64F), cv::NORM_INF) > 1e-6 ||
      cv::determinant(r.R) < 0.0) {
    keys.Fail(side + ".R", "expected a rotation matrix (orthonormal to 1e-6, determinant +1)");
  }
  r.P = keys.Matrix(side + ".P", 3, 4);
  if (!(r.P.at<double>(0, 0) > 0.0) || !(r.P.at<double>(1, 1) > 0.0) ||
      r.P.at<double>(2, 2) != 1.0) {
    keys.Fail(side + ".P", "expected [fx 0 cx tx; 0 fy cy 0; 0 0 1 0] with fx, fy > 0");
  }
  return r;
}

void CheckCloseTo(const KeyReader& keys, const std::string& key, double value,
                  const std::string& other_key, double other, double tolerance) {
  if (std::abs(value - other) > tolerance) {
    keys.Fail(key,
              "must equal " + other_key + " = " + FormatDouble(other) + " (rectified images use " +
                  "the intrinsics of LEFT.P and bf = -RIGHT.P[0][3]), got " + FormatDouble(value));
  }
}

void ReadRectification(const KeyReader& keys, Settings* s) {
  bool any = false;
  for (const char* side : {"LEFT", "RIGHT"}) {
    for (const char* field : {".height", ".width", ".K", ".D", ".R", ".P"}) {
      any = any || keys.Has(std::string(side) + field);
    }
  }
  if (!any) return;
  StereoRectification rect{ReadSide(keys, "LEFT"), ReadSide(keys, "RIGHT")};
  const cv::Mat& p = rect.left.P;
  Camera& cam = s->camera;
  CheckCloseTo(keys, "Camera.fx", cam.fx, "LEFT.P[0][0]", p.at<double>(0, 0), 1e-3);
  CheckCloseTo(keys, "Camera.fy", cam.fy, "LEFT.P[1][1]", p.at<double>(1, 1), 1e-3);
  CheckCloseTo(keys, "Camera.cx", cam.cx, "LEFT.P[0][2]", p.at<double>(0, 2), 1e-3);
  CheckCloseTo(keys, "Camera.cy", cam.cy, "LEFT.P[1][2]", p.at<double>(1, 2), 1e-3);
  if (cam.bf > 0.0) {
    CheckCloseTo(keys, "Camera.bf", cam.bf, "-RIGHT.P[0][3]", -rect.right.P.at<double>(0, 3),
                 1e-3 * cam.bf);
  }
  if (cam.width == 0) {
    cam.width = rect.left.size.width;
    cam.height = rect.left.size.height;
  } else if (cam.width != rect.left.size.width || cam.height != rect.left.size.height) {
    keys.Fail("Camera.width", "Camera.width x Camera.height must equal LEFT.width x LEFT.height (" +
                                  std::to_string(rect.left.size.width) + "x" +
                                  std::to_string(rect.left.size.height) + ")");
  }
  if (cam.HasDistortion()) {
    LOG(WARNING) << keys.path() << ": Camera.k1..k3 are not zero although a LEFT/RIGHT "
                 << "rectification is given: rectified images have no distortion";
  }
  s->rectification = std::move(rect);
}

// OpenCV reports YAML parse errors as func = "(<line>): <what>"; turn that into our wording.
std::string YamlParseProblem(const cv::Exception& e, int added_lines) {
  const std::string& where = e.func;
  const size_t close = where.find("): ");
  int line = 0;
  if (where.size() > 1 && where[0] == '(' && close != std::string::npos &&
      io_internal::ParseInt(where.substr(1, close - 1), &line)) {
    return "line " + std::to_string(line - added_lines) + ": not valid YAML (" +
           where.substr(close + 3) + "; every key needs a value on its line)";
  }
  return "not a valid YAML settings file (" + e.err + " " + where + ")";
}

std::vector<std::string> UnknownKeys(const std::string& path, const cv::FileNode& root) {
  std::vector<std::string> unknown;
  std::set<std::string> seen;
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string name = (*it).name();
    if (!seen.insert(name).second) {
      LOG(WARNING) << path << ": key '" << name
                   << "' appears more than once; the first one is used";
    }
    if (KnownKeys().count(name) == 0 && name.rfind("Viewer.", 0) != 0) unknown.push_back(name);
  }
  return unknown;
}

}  // namespace

const char* DescriptorExecutorName(DescriptorExecutor executor) {
  return executor == DescriptorExecutor::kNative ? "native" : "opencv";
}

std::optional<DescriptorExecutor> ParseDescriptorExecutor(const std::string& name) {
  const std::string lower = Lower(name);
  if (lower == "native") return DescriptorExecutor::kNative;
  if (lower == "opencv") return DescriptorExecutor::kOpenCv;
  return std::nullopt;
}

const char* DescriptorPrecisionName(DescriptorPrecision precision) {
  switch (precision) {
    case DescriptorPrecision::kFp32:
      return "fp32";
    case DescriptorPrecision::kBf16:
      return "bf16";
    case DescriptorPrecision::kInt8:
      return "int8";
    case DescriptorPrecision::kAuto:
      return "auto";
  }
  return "?";
}

std::optional<DescriptorPrecision> ParseDescriptorPrecision(const std::string& name) {
  const std::string lower = Lower(name);
  for (DescriptorPrecision p : {DescriptorPrecision::kFp32, DescriptorPrecision::kBf16,
                                DescriptorPrecision::kInt8, DescriptorPrecision::kAuto}) {
    if (lower == DescriptorPrecisionName(p)) return p;
  }
  return std::nullopt;
}

const char* DescriptorNormalizationName(DescriptorNormalization normalization) {
  return normalization == DescriptorNormalization::kFixed ? "fixed" : "patch";
}

MatcherThresholds DefaultMatcherThresholds(DescriptorType type) {
  switch (type) {
    // Measured with dfslam_descriptor_distances on warped training photographs (docs/features.md,
    // "Matching thresholds"): strict ~ 85th percentile of the distances of correct nearest
    // neighbours, loose ~ 15th percentile of the distances to an unrelated keypoint, ratio = the
    // largest whose kept nearest neighbours are >= 95% correct.
    case DescriptorType::kOrb:  // learned rBRIEF pattern; equal to ORB-SLAM2's TH_LOW / TH_HIGH
      return {50.0, 100.0, 0.75};
    case DescriptorType::kTFeat:
      // Measured with the shipped models/tfeat.onnx (docs/settings.md, "TFeat defaults
      // re-measured with the trained model"): p85 correct-NN 0.575, p15 non-match 1.231.
      return {0.6, 1.2, 0.8};
    case DescriptorType::kOnnx:  // a placeholder: TFeat's, until the model's are measured
      return {0.6, 1.2, 0.8};
  }
  return {};
}

namespace {

// The first line of `text` that cannot be part of a YAML map of settings, as "line N: ...", or
// empty. OpenCV's YAML parser never returns on some malformed files (a fuzz finding, OpenCV 4.6:
// "%YAML:1.0\n a: 1\nORB-0\n" loops forever: an indented first key, then a line without ':'
// whose third or fourth character is '-'), so such files are refused before it sees them. Every
// line outside a flow collection ([...] / {...}, which may span lines) must be blank, a comment, a
// directive (%..., before any content) or document marker ("---", "--- value", "..."), a
// block-sequence item ("- ...") or contain a ':' outside quotes: a map key. Valid settings files (ORB-SLAM2's, OpenCV's own output) pass.
std::string UnparsableLine(const std::string& text) {
  int depth = 0;  // open [ and { outside quotes, carried across lines
  int number = 0;
  bool content = false;  // a line other than a directive or comment came before
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    ++number;
    const bool in_flow = depth > 0;
    bool colon = false;
    char quote = 0;
    size_t first = std::string::npos;  // first character that is not a space
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quote != 0) {
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) break;  // comment
      if (first == std::string::npos && c != ' ' && c != '\t' && c != '\r') first = i;
      if (c == '"' || c == '\'') quote = c;
      else if (c == '[' || c == '{') ++depth;
      else if ((c == ']' || c == '}') && depth > 0) --depth;
      else if (c == ':') colon = true;
    }
    if (!in_flow && first != std::string::npos && !colon) {
      std::string rest = line.substr(first);
      while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t' || rest.back() == '\r')) {
        rest.pop_back();
      }
      // Directives only before any content; document markers exactly "---" (or "--- " and a
      // value) and "...": lines of dashes such as "--------" make OpenCV loop too (a fuzz
      // finding).
      const bool marker = (rest[0] == '%' && !content) || rest == "---" ||
                          rest.rfind("--- ", 0) == 0 || rest == "...";
      const bool item = rest[0] == '-' && (rest.size() == 1 || rest[1] == ' ');
      if (!marker && !item && rest[0] != '[' && rest[0] != '{') {
        std::string shown = rest.substr(0, 40);
        for (char& ch : shown) {
          if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) > 0x7e) ch = '?';
        }
        return "line " + std::to_string(number) + ": expected 'key: value', found '" + shown + "'";
      }
    }
    if (first != std::string::npos && line[first] != '%') content = true;
    if (end == text.size()) break;
    start = end + 1;
  }
  return "";
}

}  // namespace

Settings LoadSettings(const std::string& path, std::optional<SensorType> sensor) {
  RequireFile(path, "settings file");
  std::string text = ReadFileToString(path);
  // Checked as written, so that the line numbers are the file's own.
  const std::string unparsable = UnparsableLine(text);
  if (!unparsable.empty()) {
    throw FileError(
        DescribeProblem(path, "", "not a YAML map of 'key: value' settings: " + unparsable));
  }
  // ORB-SLAM2 files start with the %YAML:1.0 directive, which cv::FileStorage needs; accept
  // hand-written files that lack it.
  const bool add_directive = text.rfind("%YAML", 0) != 0;
  if (add_directive) text = "%YAML:1.0\n" + text;
  cv::FileStorage storage;
  try {
    storage.open(text,
                 cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw FileError(DescribeProblem(path, "", YamlParseProblem(e, add_directive ? 1 : 0)));
  } catch (const std::exception& e) {
    // OpenCV's parser lets other exceptions out for some malformed files (a fuzz finding:
    // std::length_error from a string it sizes from the input).
    throw FileError(DescribeProblem(
        path, "",
        std::string("not a valid YAML settings file (OpenCV's parser: ") + e.what() + ")"));
  }
  if (!storage.isOpened() || !storage.root().isMap()) {
    throw FileError(DescribeProblem(path, "", "not a YAML map of 'key: value' settings"));
  }
  const cv::FileNode root = storage.root();
  const KeyReader keys(root, path);
  Settings s;
  s.source_path = path;
  ReadCamera(keys, &s);
  ReadExtractor(keys, &s.extractor);
  ReadDescriptor(keys, &s);
  ReadRectification(keys, &s);
  s.unknown_keys = UnknownKeys(path, root);
  for (const std::string& key : s.unknown_keys) {
    LOG(WARNING) << path << ": unknown key '" << key
                 << "' ignored (docs/settings.md lists the keys)";
  }
  if (sensor) {
    if (*sensor != SensorType::kMonocular) {
      keys.Require("Camera.bf", "baseline times fx, a number > 0");
      keys.Require("ThDepth", "close/far threshold in baselines, a number > 0");
    }
    if (*sensor == SensorType::kRgbd) {
      keys.Require("DepthMapFactor", "raw depth units per metre, e.g. 5000 for TUM");
    }
    RequireSensorSettings(s, *sensor);
  }
  return s;
}

void RequireSensorSettings(const Settings& settings, SensorType sensor) {
  auto fail = [&](const std::string& key, const std::string& problem) {
    throw SettingsError(DescribeProblem(settings.source_path, key,
                                        problem + " for a " + SensorTypeName(sensor) + " run"));
  };
  if (sensor == SensorType::kMonocular) return;
  if (!(settings.camera.bf > 0.0)) fail("Camera.bf", "must be > 0 (baseline times fx)");
  if (!(settings.th_depth > 0.0)) fail("ThDepth", "must be > 0 (close/far threshold in baselines)");
  if (sensor == SensorType::kRgbd && !(settings.camera.depth_map_factor > 0.0)) {
    fail("DepthMapFactor", "must be > 0");
  }
}

}  // namespace dfslam
