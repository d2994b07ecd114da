// Typed ids shared by modules that must not depend on each other (the keyframe database in
// `vocabulary` stores keyframe ids; the `map` module issues them). An id is a plain integer
// so that it can be hashed, sorted and written to files; the sentinels mean "none".
#ifndef DFSLAM_UTIL_IDS_H_
#define DFSLAM_UTIL_IDS_H_

#include <cstdint>
#include <limits>

namespace dfslam {

// Identifies a keyframe for the lifetime of a map (never reused after erasure).
using KeyFrameId = uint64_t;
constexpr KeyFrameId kInvalidKeyFrameId = std::numeric_limits<KeyFrameId>::max();

// Identifies a map point for the lifetime of a map (never reused after erasure).
using MapPointId = uint64_t;
constexpr MapPointId kInvalidMapPointId = std::numeric_limits<MapPointId>::max();

}  // namespace dfslam

#endif  // DFSLAM_UTIL_IDS_H_
