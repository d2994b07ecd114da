#include "dfslam/feature/pyramid.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"

namespace dfslam {

std::vector<double> ImagePyramid::LevelScales(const PyramidOptions& options) {
  std::vector<double> scales(std::max(options.num_levels, 0));
  double scale = 1.0;
  for (double& s : scales) {
    s = scale;
    scale *= options.scale_factor;
  }
  return scales;
}

ImagePyramid::ImagePyramid(const cv::Mat& gray, const PyramidOptions& options) : options_(options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("pyramid." + why);
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw InvalidArgument("ImagePyramid: the image must be a non-empty CV_8UC1 (grayscale) image");
  }
  scales_ = LevelScales(options);
  levels_.resize(scales_.size());
  levels_[0] = gray;
  for (size_t l = 1; l < levels_.size(); ++l) {
    const cv::Size size(std::max(1, static_cast<int>(std::lround(gray.cols / scales_[l]))),
                        std::max(1, static_cast<int>(std::lround(gray.rows / scales_[l]))));
    cv::resize(levels_[l - 1], levels_[l], size, 0.0, 0.0, cv::INTER_LINEAR);
  }
}

}  // namespace dfslam
