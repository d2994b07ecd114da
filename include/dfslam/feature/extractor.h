// Feature extraction: one keypoint detector (FAST on a grid + quadtree, ORB-SLAM's scheme)
// feeds every descriptor, so ORB and TFeat runs see exactly the same corners.
//
//   auto extractor = FeatureExtractor::Create(options);   // switches on options.descriptor
//   Features f = extractor->Extract(gray);
//
// Keypoints are cv::KeyPoint in level-0 pixels (distorted, as detected) with:
//   octave   = pyramid level, size = patch diameter at that level times its scale,
//   angle    = intensity-centroid orientation in degrees [0, 360), response = FAST score.
// Undistortion by the camera model is done by the caller (the SLAM Frame) with Camera.
#ifndef DFSLAM_FEATURE_EXTRACTOR_H_
#define DFSLAM_FEATURE_EXTRACTOR_H_

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/descriptor_computer.h"
#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/pyramid.h"

namespace dfslam {

struct DetectorOptions {
  int num_features = 1000;  // ORBextractor.nFeatures: total over all levels
  PyramidOptions pyramid;
  int initial_fast_threshold = 20;  // ORBextractor.iniThFAST
  int min_fast_threshold = 7;       // ORBextractor.minThFAST: fallback in low-texture cells
  int cell_size = 30;               // FAST grid cell edge in level pixels
  int edge_margin = 16;  // min distance of a keypoint to its level's border (>= 15, so the
                         // radius-15 orientation disc and the ORB pattern fit without padding)
  bool Check(std::string* why) const;
};

// Which TFeat executor runs the network.
enum class TFeatExecutor {
  kOpenCvDnn,  // reference: cv::dnn::readNetFromONNX
  kNative,     // hand-optimised batched kernels with runtime CPU dispatch (checked at load)
};

// Arithmetic of the native TFeat executor (tfeat.h says how each is checked and chosen).
enum class TFeatPrecision {
  kAuto,  // the fastest precision this CPU supports that passes its load-time check
  kFp32,  // float everywhere: the reference
  kBf16,  // conv2 and fc with bf16 inputs and weights, fp32 accumulation (AVX512_BF16)
  kInt8,  // all layers with uint8 activations x int8 weights, int32 accumulation (AVX512_VNNI)
};

struct TFeatOptions {
  std::string model_path = "models/tfeat.onnx";  // ONNX, input Nx1x32x32 -> output Nx128
  TFeatExecutor executor = TFeatExecutor::kNative;
  TFeatPrecision precision = TFeatPrecision::kFp32;  // native executor only
  int num_threads = 0;  // 0: all cores
  bool Check(std::string* why) const;
};

// The generic ONNX patch descriptor (onnx_descriptor.h says how each field is used and checked).
// How patches become network input.
enum class PatchNormalization {
  kPerPatch,  // "patch": (p - mean(p)) / (std(p) + 1), TFeat's (patch.h)
  kFixed,     // "fixed": p * input_scale + input_offset
};

struct OnnxDescriptorOptions {
  std::string model_path;       // Descriptor.model: the ONNX file
  int patch_size = 32;          // Descriptor.patchSize: P, patch edge in patch pixels (8..128)
  double patch_support = 32.0;  // Descriptor.patchSupport: patch edge in level pixels (> 0)
  bool rotate = true;           // Descriptor.rotate: turn the patch to the keypoint's angle
  PatchNormalization normalization = PatchNormalization::kPerPatch;  // Descriptor.normalization
  double input_scale = 1.0;   // Descriptor.inputScale: fixed normalisation only
  double input_offset = 0.0;  // Descriptor.inputOffset: fixed normalisation only
  int output_dims = 128;      // Descriptor.outputDims: D, 1..kFloatDescriptorDims
  bool l2_normalize = true;   // Descriptor.l2Normalize: normalise the outputs to unit length
  TFeatExecutor executor = TFeatExecutor::kNative;  // native only for TFeat-shaped graphs
  int num_threads = 0;                              // 0: all cores
  bool Check(std::string* why) const;
};

struct FeatureExtractorOptions {
  DescriptorType descriptor = DescriptorType::kOrb;
  DetectorOptions detector;
  TFeatOptions tfeat;          // used when descriptor == kTFeat
  OnnxDescriptorOptions onnx;  // used when descriptor == kOnnx
  bool Check(std::string* why) const;
};

struct Features {
  std::vector<cv::KeyPoint> keypoints;
  Descriptors descriptors;  // one row per keypoint
};

// The descriptor half alone, as FeatureExtractor::Create builds it for options.descriptor (ORB,
// TFeat or a settings-described ONNX network). Throws SettingsError for a descriptor this build
// lacks and ModelError for a bad model; does not check the detector options.
std::unique_ptr<DescriptorComputer> CreateDescriptorComputer(
    const FeatureExtractorOptions& options);

class FeatureExtractor {
 public:
  virtual ~FeatureExtractor() = default;

  // Throws SettingsError for invalid options and ModelError for a bad TFeat model.
  static std::unique_ptr<FeatureExtractor> Create(const FeatureExtractorOptions& options);

  // `gray` must be CV_8UC1 and non-empty (InvalidArgument otherwise). A uniform image gives
  // no features, not an error.
  virtual Features Extract(const cv::Mat& gray) = 0;
  // As Extract, and also hands out the pyramid the keypoints were detected on (for stereo
  // matching, which refines on the level images), so callers need not build it again.
  virtual Features ExtractWithPyramid(const cv::Mat& gray, ImagePyramid* pyramid) = 0;
  virtual DescriptorType descriptor_type() const = 0;
  // DescriptorComputer::Describe() / Warning() of the descriptor half.
  virtual std::string DescribeDescriptor() const { return DescriptorTypeName(descriptor_type()); }
  virtual std::string DescriptorWarning() const { return ""; }
  // Scale of each pyramid level (for the SLAM's sigma^2 and scale-invariance ranges).
  virtual const std::vector<double>& level_scales() const = 0;
};

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_EXTRACTOR_H_
