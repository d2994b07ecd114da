// Check() of the feature options: each failure names the field (relative to the struct; the
// caller prefixes its own path, e.g. "detector.").
#include <cmath>
#include <sstream>
#include <string>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/feature/pyramid.h"

namespace dfslam {
namespace {

// Sets *why to "<field>: <problem>" and returns false (for `return Fail(...)`).
bool Fail(std::string* why, const std::string& field, const std::string& problem) {
  if (why != nullptr) *why = field + ": " + problem;
  return false;
}

template <typename T>
std::string Got(const T& value) {
  std::ostringstream out;
  out << " (got " << value << ")";
  return out.str();
}

// Prefixes a nested struct's message with "<prefix>.".
bool Nested(bool ok, std::string* why, const std::string& prefix) {
  if (!ok && why != nullptr) *why = prefix + "." + *why;
  return ok;
}

}  // namespace

bool PyramidOptions::Check(std::string* why) const {
  if (num_levels < 1 || num_levels > 32) {
    return Fail(why, "num_levels", "must be in [1, 32]" + Got(num_levels));
  }
  if (!(scale_factor > 1.0) || !(scale_factor <= 4.0)) {
    return Fail(why, "scale_factor", "must be in (1, 4]" + Got(scale_factor));
  }
  return true;
}

bool DetectorOptions::Check(std::string* why) const {
  if (num_features < 1) return Fail(why, "num_features", "must be >= 1" + Got(num_features));
  if (initial_fast_threshold < 1 || initial_fast_threshold > 254) {
    return Fail(why, "initial_fast_threshold", "must be in [1, 254]" + Got(initial_fast_threshold));
  }
  if (min_fast_threshold < 1 || min_fast_threshold > initial_fast_threshold) {
    return Fail(why, "min_fast_threshold",
                "must be in [1, initial_fast_threshold]" + Got(min_fast_threshold));
  }
  if (cell_size < 8 || cell_size > 1024) {
    return Fail(why, "cell_size", "must be in [8, 1024]" + Got(cell_size));
  }
  if (edge_margin < 15 || edge_margin > 256) {
    return Fail(why, "edge_margin",
                "must be in [15, 256] so the orientation disc fits" + Got(edge_margin));
  }
  return Nested(pyramid.Check(why), why, "pyramid");
}

bool TFeatOptions::Check(std::string* why) const {
  if (model_path.empty()) return Fail(why, "model_path", "must name an ONNX model file");
  if (executor != TFeatExecutor::kOpenCvDnn && executor != TFeatExecutor::kNative) {
    return Fail(why, "executor", "unknown executor" + Got(static_cast<int>(executor)));
  }
  if (precision < TFeatPrecision::kAuto || precision > TFeatPrecision::kInt8) {
    return Fail(why, "precision", "unknown precision" + Got(static_cast<int>(precision)));
  }
  if (executor == TFeatExecutor::kOpenCvDnn && precision != TFeatPrecision::kFp32 &&
      precision != TFeatPrecision::kAuto) {
    return Fail(why, "precision", "the OpenCV DNN executor runs fp32 only");
  }
  if (num_threads < 0 || num_threads > 256) {
    return Fail(why, "num_threads", "must be in [0, 256] (0: all cores)" + Got(num_threads));
  }
  return true;
}

bool OnnxDescriptorOptions::Check(std::string* why) const {
  if (model_path.empty()) return Fail(why, "model_path", "must name an ONNX model file");
  if (patch_size < 8 || patch_size > 128) {
    return Fail(why, "patch_size", "must be in [8, 128]" + Got(patch_size));
  }
  if (!(patch_support > 0.0) || !(patch_support <= 256.0)) {
    return Fail(why, "patch_support", "must be in (0, 256] level pixels" + Got(patch_support));
  }
  if (normalization != PatchNormalization::kPerPatch &&
      normalization != PatchNormalization::kFixed) {
    return Fail(why, "normalization",
                "unknown normalisation" + Got(static_cast<int>(normalization)));
  }
  if (!std::isfinite(input_scale) || input_scale == 0.0) {
    return Fail(why, "input_scale", "must be finite and non-zero" + Got(input_scale));
  }
  if (!std::isfinite(input_offset)) {
    return Fail(why, "input_offset", "must be finite" + Got(input_offset));
  }
  if (output_dims < 1 || output_dims > kFloatDescriptorDims) {
    return Fail(why, "output_dims",
                "must be in [1, " + std::to_string(kFloatDescriptorDims) + "]" + Got(output_dims));
  }
  if (executor != TFeatExecutor::kOpenCvDnn && executor != TFeatExecutor::kNative) {
    return Fail(why, "executor", "unknown executor" + Got(static_cast<int>(executor)));
  }
  if (num_threads < 0 || num_threads > 256) {
    return Fail(why, "num_threads", "must be in [0, 256] (0: all cores)" + Got(num_threads));
  }
  return true;
}

bool FeatureExtractorOptions::Check(std::string* why) const {
  if (descriptor != DescriptorType::kOrb && descriptor != DescriptorType::kTFeat &&
      descriptor != DescriptorType::kOnnx) {
    return Fail(why, "descriptor", "unknown descriptor type" + Got(static_cast<int>(descriptor)));
  }
  if (!Nested(detector.Check(why), why, "detector")) return false;
  if (descriptor == DescriptorType::kTFeat) return Nested(tfeat.Check(why), why, "tfeat");
  if (descriptor == DescriptorType::kOnnx) return Nested(onnx.Check(why), why, "onnx");
  return true;
}

}  // namespace dfslam
