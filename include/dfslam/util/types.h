// Plain enums shared across modules that must not depend on each other (io parses them from
// settings files, feature implements them).
#ifndef DFSLAM_UTIL_TYPES_H_
#define DFSLAM_UTIL_TYPES_H_

#include <optional>
#include <string>

namespace dfslam {

// Which local descriptor a run uses. The descriptor's storage follows from it:
// kOrb -> binary 256 bits (32 bytes, Hamming), kTFeat -> float 128-D unit vector (L2),
// kOnnx -> any ONNX patch network described by settings (feature/onnx_descriptor.h): float unit
// vector (L2), stored in the same 128-wide rows as TFeat (a model with fewer outputs is
// zero-padded, which leaves every L2 distance unchanged).
// The values are written to vocabulary and map files: append, never renumber.
enum class DescriptorType { kOrb = 0, kTFeat = 1, kOnnx = 2 };

// Binary descriptors (Hamming) against float ones (L2): the only split the matching, vocabulary
// and map code needs.
inline bool IsBinaryDescriptor(DescriptorType type) { return type == DescriptorType::kOrb; }

// Which sensor configuration a run uses.
enum class SensorType { kMonocular, kStereo, kRgbd };

// "orb" / "tfeat" / "onnx" (lowercase, as written in settings files and on command lines).
const char* DescriptorTypeName(DescriptorType type);
std::optional<DescriptorType> ParseDescriptorType(const std::string& name);
const char* SensorTypeName(SensorType type);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_TYPES_H_
