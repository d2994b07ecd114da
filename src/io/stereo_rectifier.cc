#include "dfslam/io/stereo_rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"

namespace dfslam {
namespace {

const StereoRectification& RequireRectification(const Settings& settings) {
  if (!settings.rectification) {
    throw SettingsError(DescribeProblem(settings.source_path, "LEFT.K",
                                        "stereo rectification requested but the settings have no "
                                        "LEFT.* / RIGHT.* block"));
  }
  return *settings.rectification;
}

void BuildMaps(const RectificationSide& side, cv::Mat* map1, cv::Mat* map2) {
  // Fixed-point maps (CV_16SC2 + interpolation table) remap about twice as fast as float maps.
  cv::initUndistortRectifyMap(side.K, side.D, side.R, side.P.colRange(0, 3), side.size, CV_16SC2,
                              *map1, *map2);
}

std::string SizeText(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

}  // namespace

StereoRectifier::StereoRectifier(const Settings& settings)
    : StereoRectifier(RequireRectification(settings)) {}

StereoRectifier::StereoRectifier(const StereoRectification& rectification)
    : left_size_(rectification.left.size), right_size_(rectification.right.size) {
  BuildMaps(rectification.left, &left_map1_, &left_map2_);
  BuildMaps(rectification.right, &right_map1_, &right_map2_);
}

void StereoRectifier::Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rectified,
                              cv::Mat* right_rectified) const {
  if (left.size() != left_size_ || right.size() != right_size_) {
    throw InvalidArgument("StereoRectifier::Rectify: expected images of " + SizeText(left_size_) +
                          " and " + SizeText(right_size_) + " (LEFT/RIGHT.width/height), got " +
                          SizeText(left.size()) + " and " + SizeText(right.size()));
  }
  cv::remap(left, *left_rectified, left_map1_, left_map2_, cv::INTER_LINEAR);
  cv::remap(right, *right_rectified, right_map1_, right_map2_, cv::INTER_LINEAR);
}

}  // namespace dfslam
