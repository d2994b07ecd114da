// Plain enums shared across modules that must not depend on each other (io parses them from
// settings files, feature implements them).
#ifndef DFSLAM_UTIL_TYPES_H_
#define DFSLAM_UTIL_TYPES_H_

#include <optional>
#include <string>

namespace dfslam {

// Which local descriptor a run uses. The descriptor's storage follows from it:
// kOrb -> binary 256 bits (32 bytes, Hamming), kTFeat -> float 128-D unit vector (L2).
enum class DescriptorType { kOrb, kTFeat };

// Which sensor configuration a run uses.
enum class SensorType { kMonocular, kStereo, kRgbd };

// "orb" / "tfeat" (lowercase, as written in settings files and on command lines).
const char* DescriptorTypeName(DescriptorType type);
std::optional<DescriptorType> ParseDescriptorType(const std::string& name);
const char* SensorTypeName(SensorType type);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_TYPES_H_
