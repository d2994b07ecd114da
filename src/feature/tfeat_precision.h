// Private: the precision choice of CreateTFeatNetwork (tfeat_precision.cc).
#ifndef DFSLAM_SRC_FEATURE_TFEAT_PRECISION_H_
#define DFSLAM_SRC_FEATURE_TFEAT_PRECISION_H_

#include <memory>
#include <string>

#include "dfslam/feature/tfeat.h"

namespace dfslam::tfeat_internal {

// `fp32` (already checked against OpenCV DNN), or a reduced-precision native network built from
// `weights` with `base`'s ISA and threads that passes CheckTFeatPrecision against it: `requested`
// by name, or for kAuto the first of int8, bf16 that passes. Fills check->requested / used /
// precision_checks / warning; logs a warning naming `model_path` when a precision asked for by
// name is not used.
std::unique_ptr<TFeatNetwork> ChooseTFeatPrecision(
    std::unique_ptr<TFeatNetwork> fp32, const TFeatWeights& weights, const NativeTFeatOptions& base,
    TFeatPrecision requested, const std::string& model_path, TFeatSelfCheck* check);

}  // namespace dfslam::tfeat_internal

#endif  // DFSLAM_SRC_FEATURE_TFEAT_PRECISION_H_
