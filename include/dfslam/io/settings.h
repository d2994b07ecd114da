// Settings files: ORB-SLAM2's YAML settings (read unchanged, `%YAML:1.0`, cv::FileStorage) plus
// dfslam's own keys (descriptor, model, vocabulary, matcher thresholds, determinism).
//
//   Settings settings = LoadSettings("Examples/RGB-D/TUM1.yaml", SensorType::kRgbd);
//
// Every key is validated; a missing required key, a value of the wrong type or out of range
// throws SettingsError naming the file and the key; an unreadable or corrupt file throws
// FileError naming the file. Unknown keys are logged as warnings. docs/settings.md lists every
// key with its default and validation rule.
//
// Settings is plain data; it is the only place where settings files are parsed. Core modules
// receive Options structs built from it, never a cv::FileStorage.
#ifndef DFSLAM_IO_SETTINGS_H_
#define DFSLAM_IO_SETTINGS_H_

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/util/types.h"

namespace dfslam {

// Which executor runs the TFeat network (mirrors feature's TFeatExecutor, which io may not see).
enum class DescriptorExecutor {
  kNative,  // "native": our batched kernels
  kOpenCv,  // "opencv": cv::dnn reference
};
const char* DescriptorExecutorName(DescriptorExecutor executor);
std::optional<DescriptorExecutor> ParseDescriptorExecutor(const std::string& name);

// Arithmetic of the native TFeat executor (mirrors feature's TFeatPrecision).
enum class DescriptorPrecision {
  kFp32,  // "fp32": the reference
  kBf16,  // "bf16": AVX512_BF16
  kInt8,  // "int8": AVX512_VNNI
  kAuto,  // "auto": the fastest that this CPU runs and that passes its load-time check
};
const char* DescriptorPrecisionName(DescriptorPrecision precision);
std::optional<DescriptorPrecision> ParseDescriptorPrecision(const std::string& name);

// ORBextractor.* : the FAST detector and pyramid shared by every descriptor.
struct ExtractorSettings {
  int num_features = 1000;          // ORBextractor.nFeatures: total over all levels
  double scale_factor = 1.2;        // ORBextractor.scaleFactor: > 1
  int num_levels = 8;               // ORBextractor.nLevels: >= 1
  int initial_fast_threshold = 20;  // ORBextractor.iniThFAST
  int min_fast_threshold = 7;       // ORBextractor.minThFAST: 0 < min <= ini
};

// Matcher.<descriptor>.* : descriptor distance thresholds of the searches.
struct MatcherThresholds {
  double strict = 0.0;  // accept a match below this distance in the strict searches
  double loose = 0.0;   // ... in the loose searches (>= strict)
  double ratio = 0.0;   // nearest / second-nearest ratio test, in (0, 1]
};

// Defaults per descriptor, measured (docs/features.md "Matching thresholds"). ORB: Hamming bits
// (equal to ORB-SLAM2's TH_LOW / TH_HIGH for the learned pattern). TFeat: L2 between unit vectors
// (range [0, 2]), measured with the shipped models/tfeat.onnx. onnx: TFeat's, a placeholder until
// the model's own are measured (a run with Descriptor.type onnx and no Matcher.onnx.* warns).
MatcherThresholds DefaultMatcherThresholds(DescriptorType type);

// How the generic onnx descriptor's patches become network input (mirrors feature's
// PatchNormalization).
enum class DescriptorNormalization {
  kPerPatch,  // "patch": per-patch mean / std, as TFeat
  kFixed,     // "fixed": p * Descriptor.inputScale + Descriptor.inputOffset
};
const char* DescriptorNormalizationName(DescriptorNormalization normalization);

// Descriptor.* keys of the generic ONNX patch descriptor (Descriptor.type: onnx); the feature
// module's OnnxDescriptorOptions says how each is used and checked against the model.
struct OnnxDescriptorSettings {
  int patch_size = 32;          // Descriptor.patchSize: patch edge in patch pixels, 8..128
  double patch_support = 32.0;  // Descriptor.patchSupport: patch edge in level pixels, (0, 256]
  bool rotate = true;           // Descriptor.rotate: 1 turn to the keypoint angle, 0 upright
  DescriptorNormalization normalization = DescriptorNormalization::kPerPatch;
  double input_scale = 1.0;   // Descriptor.inputScale (fixed normalisation)
  double input_offset = 0.0;  // Descriptor.inputOffset (fixed normalisation)
  int output_dims = 128;      // Descriptor.outputDims: 1..128
  bool l2_normalize = true;   // Descriptor.l2Normalize: 1 dfslam normalises the outputs
};

// One side of the stereo rectification block (LEFT.* or RIGHT.*), as cv::stereoRectify makes it.
struct RectificationSide {
  cv::Size size;  // <SIDE>.width, <SIDE>.height: raw image size in pixels
  cv::Mat K;      // 3x3 CV_64F raw intrinsics
  cv::Mat D;      // 1x4 or 1x5 CV_64F distortion k1 k2 p1 p2 [k3]
  cv::Mat R;      // 3x3 CV_64F rectifying rotation (rectified_from_raw camera frame)
  cv::Mat P;      // 3x4 CV_64F projection in the rectified frame
};

struct StereoRectification {
  RectificationSide left;
  RectificationSide right;
};

struct Settings {
  std::string source_path;  // the file these settings came from ("" when built in code)

  // Camera.fx fy cx cy k1 k2 p1 p2 [k3] width height, Camera.bf, DepthMapFactor.
  // width = height = 0 when the file does not give them: take them from the first image.
  Camera camera;
  double fps = 30.0;  // Camera.fps, > 0
  bool rgb = true;    // Camera.RGB: true when colour images are RGB, false for BGR
  // ThDepth as written: close/far threshold in multiples of the baseline (0 = not given).
  double th_depth = 0.0;

  ExtractorSettings extractor;

  DescriptorType descriptor = DescriptorType::kOrb;                      // Descriptor.type
  std::string descriptor_model = "models/tfeat.onnx";                    // Descriptor.model
  DescriptorExecutor descriptor_executor = DescriptorExecutor::kNative;  // Descriptor.executor
  DescriptorPrecision descriptor_precision = DescriptorPrecision::kFp32;  // Descriptor.precision
  OnnxDescriptorSettings onnx;  // Descriptor.patchSize ... (Descriptor.type onnx only)
  std::string vocabulary_path;  // Vocabulary.path ("" = not given; the caller supplies one)
  MatcherThresholds matcher_orb = DefaultMatcherThresholds(DescriptorType::kOrb);
  MatcherThresholds matcher_tfeat = DefaultMatcherThresholds(DescriptorType::kTFeat);
  // Matcher.onnx.*: measured per model (dfslam_descriptor_distances --settings writes them).
  MatcherThresholds matcher_onnx = DefaultMatcherThresholds(DescriptorType::kOnnx);
  bool deterministic = false;  // System.deterministic: run the worker threads inline
  // Tracking.multiMap: lost for good, start a new map (kept apart until merged) instead of
  // relocalizing forever; Tracking.lostSecondsBeforeNewMap: how long relocalization is tried.
  bool multi_map = true;
  double lost_seconds_before_new_map = 1.0;
  // Tracking.rotationOnlySeconds: how long a lost monocular tracker keeps a pose from the
  // rotation since the last frame (RotationOnlyOptions::max_seconds; 0 = ORB-SLAM2, none).
  double rotation_only_seconds = 1.0;
  // Tracking.busyMapperWaitMs: how long the tracker waits for a busy local mapper when a keyframe
  // is due (KeyFramePolicyOptions::busy_mapper_wait_ms; 0 = ORB-SLAM2, never).
  double busy_mapper_wait_ms = 0.0;
  // LocalMapping.clearBadPointLinks: LocalMappingOptions::clear_bad_point_links (0 = ORB-SLAM2).
  bool clear_bad_point_links = true;

  std::optional<StereoRectification> rectification;  // LEFT.* / RIGHT.* when present

  // Keys of the file that the loader does not know (logged as warnings, otherwise ignored).
  std::vector<std::string> unknown_keys;

  // Depth in metres below which a stereo/RGB-D point counts as close: ThDepth * bf / fx.
  double ClosePointDepth() const {
    return camera.fx > 0.0 ? th_depth * camera.bf / camera.fx : 0.0;
  }
  // The thresholds of the configured descriptor.
  const MatcherThresholds& Matcher() const {
    switch (descriptor) {
      case DescriptorType::kOrb:
        return matcher_orb;
      case DescriptorType::kTFeat:
        return matcher_tfeat;
      case DescriptorType::kOnnx:
        return matcher_onnx;
    }
    return matcher_orb;
  }
};

// Reads a settings file. With `sensor` given, also requires the keys that sensor needs
// (stereo: Camera.bf, ThDepth; RGB-D: Camera.bf, ThDepth, DepthMapFactor).
// Relative paths written in the file (Descriptor.model, Vocabulary.path) are resolved against
// the folder of the settings file; defaults of absent keys are left as they are.
// Throws FileError (missing, unreadable, corrupt YAML) or SettingsError (bad key).
Settings LoadSettings(const std::string& path, std::optional<SensorType> sensor = std::nullopt);

// Checks that `settings` has what `sensor` needs; throws SettingsError naming
// settings.source_path and the key otherwise.
void RequireSensorSettings(const Settings& settings, SensorType sensor);

// The ORB-SLAM2-format YAML text of `settings` (all keys, ours included). Paths are written
// absolute, so the file can be read from anywhere. LoadSettings(written file) == settings.
std::string FormatSettings(const Settings& settings);
// FormatSettings written atomically to `path`; throws FileError.
void WriteSettings(const std::string& path, const Settings& settings);

}  // namespace dfslam

#endif  // DFSLAM_IO_SETTINGS_H_
