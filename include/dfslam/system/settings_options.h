// Settings -> feature extractor options, public so that tools (dfslam_train_vocabulary,
// dfslam_descbench, dfslam_descriptor_distances) build exactly the descriptor a run with the
// same settings file uses, the generic onnx descriptor included.
#ifndef DFSLAM_SYSTEM_SETTINGS_OPTIONS_H_
#define DFSLAM_SYSTEM_SETTINGS_OPTIONS_H_

#include "dfslam/feature/extractor.h"
#include "dfslam/io/settings.h"

namespace dfslam {

// The extractor of `settings`: ORBextractor.* for the detector, Descriptor.* for the descriptor
// (TFeat's model / executor / precision, or the onnx descriptor's patch and output keys).
FeatureExtractorOptions ExtractorOptionsFromSettings(const Settings& settings);

}  // namespace dfslam

#endif  // DFSLAM_SYSTEM_SETTINGS_OPTIONS_H_
