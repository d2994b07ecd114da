// The generic patch descriptor (DescriptorType::kOnnx): any ONNX network that maps grey patches
// N x 1 x P x P to descriptors N x D, described entirely by options (settings Descriptor.*):
//
//   patch geometry    P = patch_size, covering patch_support pixels of the keypoint's pyramid
//                     level, rotated to the keypoint angle or upright (patch.h PatchGeometry);
//   input             per-patch mean / std (TFeat's, patch.h) or fixed x = p * scale + offset
//                     on grey levels p in 0..255 (x/255: scale 1/255; (x/255 - m)/s: scale
//                     1/(255 s), offset -m/s);
//   output            D = output_dims floats, L2-normalised by dfslam when l2_normalize (else
//                     the graph must already return unit rows: checked at load).
//
// At load, the graph's input and output shapes are checked against the options (ModelError
// naming the file, the settings key that disagrees and both values), and one forward pass on
// fixed patches checks the real output width (and unit norm when l2_normalize is off).
// OpenCV DNN runs any such graph; a graph of TFeat's shape (tfeat_model.h) with executor
// kNative and P = 32 runs on TFeat's native, self-checked executor instead.
//
// Descriptors are Descriptors{kOnnx, N x kFloatDescriptorDims CV_32FC1}: the D outputs in
// columns [0, D), zeros after them (D <= kFloatDescriptorDims), so matching, vocabulary and map
// code handle them with the float fast paths, and every L2 distance is the D-dimensional one.
//
// A vocabulary and a map remember the model by ModelFileHash (FNV-1a 64 of the file's bytes).
#ifndef DFSLAM_FEATURE_ONNX_DESCRIPTOR_H_
#define DFSLAM_FEATURE_ONNX_DESCRIPTOR_H_

#include <cstdint>
#include <memory>
#include <string>

#include "dfslam/feature/descriptor_computer.h"
#include "dfslam/feature/extractor.h"

namespace dfslam {

// The settings keys of OnnxDescriptorOptions' fields, as the load-time errors name them.
constexpr const char* kOnnxModelKey = "Descriptor.model";
constexpr const char* kOnnxPatchSizeKey = "Descriptor.patchSize";
constexpr const char* kOnnxPatchSupportKey = "Descriptor.patchSupport";
constexpr const char* kOnnxRotateKey = "Descriptor.rotate";
constexpr const char* kOnnxNormalizationKey = "Descriptor.normalization";
constexpr const char* kOnnxInputScaleKey = "Descriptor.inputScale";
constexpr const char* kOnnxInputOffsetKey = "Descriptor.inputOffset";
constexpr const char* kOnnxOutputDimsKey = "Descriptor.outputDims";
constexpr const char* kOnnxL2NormalizeKey = "Descriptor.l2Normalize";

// Single-patch checks at load: patches run through the network, and the unit-norm tolerance.
constexpr int kOnnxCheckPatches = 8;
constexpr double kOnnxUnitNormTolerance = 1e-3;

// OnnxDescriptorOptions and PatchNormalization live in extractor.h (FeatureExtractorOptions).

// FNV-1a 64 of the file's bytes. Throws ModelError naming the file when it cannot be read.
uint64_t ModelFileHash(const std::string& path);

// The descriptor computer of `options`. Throws SettingsError for invalid options and ModelError
// for a missing, unreadable or mismatching model (message: file, settings key, both values).
std::unique_ptr<DescriptorComputer> CreateOnnxDescriptor(const OnnxDescriptorOptions& options);

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_ONNX_DESCRIPTOR_H_
