// Settings -> component options, and the input checks of Track*.
#include "system/system_setup.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"

namespace dfslam {

bool SystemOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (settings_path.empty()) return fail("settings_path: must name a settings file");
  if (sensor != SensorType::kMonocular && sensor != SensorType::kStereo &&
      sensor != SensorType::kRgbd) {
    return fail("sensor: unknown sensor type " + std::to_string(static_cast<int>(sensor)));
  }
  if (descriptor && *descriptor != DescriptorType::kOrb && *descriptor != DescriptorType::kTFeat &&
      *descriptor != DescriptorType::kOnnx) {
    return fail("descriptor: unknown descriptor type " +
                std::to_string(static_cast<int>(*descriptor)));
  }
  return true;
}

namespace system_internal {
namespace {

std::string TypeName(int type) {
  switch (type) {
    case CV_8UC1:
      return "CV_8UC1";
    case CV_8UC3:
      return "CV_8UC3";
    case CV_8UC4:
      return "CV_8UC4";
    case CV_16UC1:
      return "CV_16UC1";
    case CV_32FC1:
      return "CV_32FC1";
    default:
      return "OpenCV type " + std::to_string(type);
  }
}

std::string SizeText(const cv::Size& size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

std::string FormatTimestamp(double t) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", t);
  return buffer;
}

}  // namespace

Settings LoadEffectiveSettings(const SystemOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError(DescribeProblem("", "SystemOptions", why));
  Settings settings = LoadSettings(options.settings_path, options.sensor);
  if (options.descriptor) settings.descriptor = *options.descriptor;
  if (!options.descriptor_model.empty()) settings.descriptor_model = options.descriptor_model;
  if (options.deterministic) settings.deterministic = *options.deterministic;
  return settings;
}

std::string ResolveVocabularyPath(const SystemOptions& options, const Settings& settings) {
  if (!options.vocabulary_path.empty()) return options.vocabulary_path;
  if (!settings.vocabulary_path.empty()) return settings.vocabulary_path;
  throw SettingsError(DescribeProblem(
      settings.source_path, "Vocabulary.path",
      "not given: set it in the settings file or pass SystemOptions::vocabulary_path (the "
      "VOCAB argument of the examples)"));
}

}  // namespace system_internal

FeatureExtractorOptions ExtractorOptionsFromSettings(const Settings& settings) {
  FeatureExtractorOptions options;
  options.descriptor = settings.descriptor;
  options.detector.num_features = settings.extractor.num_features;
  options.detector.pyramid.num_levels = settings.extractor.num_levels;
  options.detector.pyramid.scale_factor = settings.extractor.scale_factor;
  options.detector.initial_fast_threshold = settings.extractor.initial_fast_threshold;
  options.detector.min_fast_threshold = settings.extractor.min_fast_threshold;
  options.tfeat.model_path = settings.descriptor_model;
  options.tfeat.executor = settings.descriptor_executor == DescriptorExecutor::kOpenCv
                               ? TFeatExecutor::kOpenCvDnn
                               : TFeatExecutor::kNative;
  switch (settings.descriptor_precision) {
    case DescriptorPrecision::kFp32:
      options.tfeat.precision = TFeatPrecision::kFp32;
      break;
    case DescriptorPrecision::kBf16:
      options.tfeat.precision = TFeatPrecision::kBf16;
      break;
    case DescriptorPrecision::kInt8:
      options.tfeat.precision = TFeatPrecision::kInt8;
      break;
    case DescriptorPrecision::kAuto:
      options.tfeat.precision = TFeatPrecision::kAuto;
      break;
  }
  const OnnxDescriptorSettings& o = settings.onnx;
  options.onnx.model_path = settings.descriptor_model;
  options.onnx.patch_size = o.patch_size;
  options.onnx.patch_support = o.patch_support;
  options.onnx.rotate = o.rotate;
  options.onnx.normalization = o.normalization == DescriptorNormalization::kFixed
                                   ? PatchNormalization::kFixed
                                   : PatchNormalization::kPerPatch;
  options.onnx.input_scale = o.input_scale;
  options.onnx.input_offset = o.input_offset;
  options.onnx.output_dims = o.output_dims;
  options.onnx.l2_normalize = o.l2_normalize;
  options.onnx.executor = options.tfeat.executor;
  return options;
}

namespace system_internal {

SearchThresholds SearchThresholdsFromSettings(const Settings& settings) {
  SearchThresholds thresholds;
  thresholds.type = settings.descriptor;
  thresholds.strict = settings.Matcher().strict;
  thresholds.loose = settings.Matcher().loose;
  return thresholds;
}

LocalMappingOptions LocalMappingOptionsFromSettings(const Settings& settings, SensorType sensor) {
  LocalMappingOptions options;
  options.sensor = sensor;
  options.thresholds = SearchThresholdsFromSettings(settings);
  options.close_point_depth = sensor == SensorType::kMonocular ? 0.0 : settings.ClosePointDepth();
  options.clear_bad_point_links = settings.clear_bad_point_links;
  return options;
}

TrackerOptions TrackerOptionsFromSettings(const Settings& settings, SensorType sensor) {
  TrackerOptions options;
  options.sensor = sensor;
  options.thresholds = SearchThresholdsFromSettings(settings);
  options.fps = settings.fps;
  options.close_point_depth = sensor == SensorType::kMonocular ? 0.0 : settings.ClosePointDepth();
  options.multi_map = settings.multi_map;
  options.lost_seconds_before_new_map = settings.lost_seconds_before_new_map;
  options.rotation_only.max_seconds = settings.rotation_only_seconds;
  options.keyframes.busy_mapper_wait_ms = settings.busy_mapper_wait_ms;
  ScaleInitializationToBudget(settings.extractor.num_features, &options);
  return options;
}

void ScaleInitializationToBudget(int num_features, TrackerOptions* options) {
  // ORB-SLAM2's counts: stereo / RGB-D > 500 keypoints with depth, a quarter of its stereo KITTI
  // budget of 2000 (real KITTI stereo gives depth to about 30% of the keypoints); monocular 100
  // keypoints, matches and points, a tenth of its 1000. A smaller budget keeps those shares, so
  // that a user asking for 300 or 500 features still gets a map.
  options->min_stereo_init_points = std::min(options->min_stereo_init_points, num_features / 4);
  const int mono = std::max(30, num_features / 10);
  options->min_mono_init_keypoints = std::min(options->min_mono_init_keypoints, mono);
  options->min_mono_init_matches = std::min(options->min_mono_init_matches, mono);
  options->min_mono_init_points = std::min(options->min_mono_init_points, mono);
}

void CheckImage(const cv::Mat& image, const std::string& what, const cv::Size& expected,
                const std::string& expected_from) {
  if (image.empty()) throw InvalidArgument(DescribeProblem("", what, "is empty"));
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    throw InvalidArgument(DescribeProblem(
        "", what, "must be CV_8UC1 (grey) or CV_8UC3 (colour), got " + TypeName(image.type())));
  }
  if (expected.area() > 0 && image.size() != expected) {
    throw InvalidArgument(DescribeProblem("", what,
                                          "must be " + SizeText(expected) +
                                              " (" + expected_from + "), got " +
                                              SizeText(image.size())));
  }
}

void CheckDepth(const cv::Mat& depth, const std::string& what, const cv::Size& image_size) {
  if (depth.empty()) throw InvalidArgument(DescribeProblem("", what, "is empty"));
  if (depth.type() != CV_16UC1 && depth.type() != CV_32FC1) {
    throw InvalidArgument(
        DescribeProblem("", what, "must be CV_16UC1 or CV_32FC1, got " + TypeName(depth.type())));
  }
  if (depth.size() != image_size) {
    throw InvalidArgument(DescribeProblem("", what,
                                          "must have the size of the colour image (" +
                                              SizeText(image_size) + "), got " +
                                              SizeText(depth.size())));
  }
}

void CheckTimestamp(const std::optional<double>& previous, double timestamp,
                    const std::string& caller) {
  if (!std::isfinite(timestamp)) {
    throw InvalidArgument(DescribeProblem("", caller + ": timestamp",
                                          "must be finite, got " + FormatTimestamp(timestamp)));
  }
  if (previous && !(timestamp > *previous)) {
    throw InvalidArgument(DescribeProblem("", caller + ": timestamp",
                                          "must be larger than the previous frame's " +
                                              FormatTimestamp(*previous) + ", got " +
                                              FormatTimestamp(timestamp)));
  }
}

cv::Mat ToGray(const cv::Mat& image, bool rgb) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, rgb ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace system_internal
}  // namespace dfslam
