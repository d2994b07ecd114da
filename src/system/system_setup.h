// Private helpers of the System: the options of every component, built from Settings (the only
// place where Settings fields are mapped onto core options), and the checks of user input
// (images, depth, timestamps) that Track* runs before anything else.
#ifndef DFSLAM_SRC_SYSTEM_SYSTEM_SETUP_H_
#define DFSLAM_SRC_SYSTEM_SYSTEM_SETUP_H_

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "dfslam/feature/extractor.h"
#include "dfslam/io/settings.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/match/searches.h"
#include "dfslam/system/settings_options.h"
#include "dfslam/system/system.h"
#include "dfslam/tracking/tracker.h"

namespace dfslam::system_internal {

using dfslam::ExtractorOptionsFromSettings;  // public: dfslam/system/settings_options.h

// Settings of `options.settings_path` for `options.sensor` with the overrides of `options`
// (descriptor, model, deterministic) applied. Throws FileError / SettingsError.
Settings LoadEffectiveSettings(const SystemOptions& options);

// options.vocabulary_path, else settings.vocabulary_path; SettingsError naming the settings file
// and Vocabulary.path when neither is given.
std::string ResolveVocabularyPath(const SystemOptions& options, const Settings& settings);

SearchThresholds SearchThresholdsFromSettings(const Settings& settings);
LocalMappingOptions LocalMappingOptionsFromSettings(const Settings& settings, SensorType sensor);
TrackerOptions TrackerOptionsFromSettings(const Settings& settings, SensorType sensor);
// Lowers the initialisation counts of `options` (ORB-SLAM2's, for 1000 features) in proportion
// to a smaller feature budget: stereo / RGB-D need num_features / 4 keypoints with depth,
// monocular max(30, num_features / 10) keypoints, matches and points. Never raises them.
void ScaleInitializationToBudget(int num_features, TrackerOptions* options);

// Checks a colour / grey input image: non-empty, CV_8UC1 or CV_8UC3, and `expected` size when
// expected has a positive area. `what` names the argument in messages ("TrackRGBD: image"),
// `expected_from` where the expected size comes from ("Camera.width x Camera.height ...").
// Throws InvalidArgument.
void CheckImage(const cv::Mat& image, const std::string& what, const cv::Size& expected,
                const std::string& expected_from);
// Checks a depth image: non-empty, CV_16UC1 or CV_32FC1, the size of the colour image.
void CheckDepth(const cv::Mat& depth, const std::string& what, const cv::Size& image_size);
// Throws InvalidArgument naming both values unless `timestamp` is finite and > *previous.
void CheckTimestamp(const std::optional<double>& previous, double timestamp,
                    const std::string& caller);

// Grey copy (or the image itself when already grey): Camera.RGB decides RGB vs BGR order.
cv::Mat ToGray(const cv::Mat& image, bool rgb);

}  // namespace dfslam::system_internal

#endif  // DFSLAM_SRC_SYSTEM_SYSTEM_SETUP_H_
