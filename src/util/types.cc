#include "dfslam/util/types.h"

#include <algorithm>
#include <cctype>

namespace dfslam {

const char* DescriptorTypeName(DescriptorType type) {
  switch (type) {
    case DescriptorType::kOrb:
      return "orb";
    case DescriptorType::kTFeat:
      return "tfeat";
    case DescriptorType::kOnnx:
      return "onnx";
  }
  return "unknown";
}

std::optional<DescriptorType> ParseDescriptorType(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "orb") return DescriptorType::kOrb;
  if (lower == "tfeat") return DescriptorType::kTFeat;
  if (lower == "onnx") return DescriptorType::kOnnx;
  return std::nullopt;
}

const char* SensorTypeName(SensorType type) {
  switch (type) {
    case SensorType::kMonocular:
      return "monocular";
    case SensorType::kStereo:
      return "stereo";
    case SensorType::kRgbd:
      return "rgbd";
  }
  return "unknown";
}

}  // namespace dfslam
