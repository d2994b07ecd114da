#include "dfslam/feature/pyramid.h"

#include <cmath>

#include <gtest/gtest.h>

#include "dfslam/util/error.h"
#include "feature/feature_test_images.h"

namespace dfslam {
namespace {

TEST(ImagePyramid, LevelSizesAndScales) {
  const cv::Mat image = testing::MakeTexturedImage(752, 480, 1);
  PyramidOptions options;
  const ImagePyramid pyramid(image, options);
  ASSERT_EQ(pyramid.num_levels(), 8);
  EXPECT_EQ(pyramid.level(0).data, image.data);  // level 0 is shared, not copied
  EXPECT_DOUBLE_EQ(pyramid.scale_factor(), 1.2);
  for (int l = 0; l < 8; ++l) {
    const double scale = std::pow(1.2, l);
    EXPECT_NEAR(pyramid.ScaleOfLevel(l), scale, 1e-12);
    EXPECT_EQ(pyramid.level(l).cols, std::lround(752 / scale));
    EXPECT_EQ(pyramid.level(l).rows, std::lround(480 / scale));
    EXPECT_EQ(pyramid.level(l).type(), CV_8UC1);
    // Shrinking keeps the mean brightness.
    EXPECT_NEAR(cv::mean(pyramid.level(l))[0], cv::mean(image)[0], 1.5);
  }
  EXPECT_EQ(pyramid.scales(), ImagePyramid::LevelScales(options));
}

TEST(ImagePyramid, TinyImageKeepsOnePixelLevels) {
  const cv::Mat image(3, 2, CV_8UC1, cv::Scalar(7));
  PyramidOptions options;
  options.num_levels = 12;
  options.scale_factor = 2.0;
  const ImagePyramid pyramid(image, options);
  EXPECT_EQ(pyramid.level(11).cols, 1);
  EXPECT_EQ(pyramid.level(11).rows, 1);
}

TEST(ImagePyramid, RejectsBadInput) {
  EXPECT_THROW(ImagePyramid(cv::Mat(), PyramidOptions{}), InvalidArgument);
  EXPECT_THROW(ImagePyramid(cv::Mat(10, 10, CV_8UC3), PyramidOptions{}), InvalidArgument);
  EXPECT_THROW(ImagePyramid(cv::Mat(10, 10, CV_32FC1), PyramidOptions{}), InvalidArgument);
  PyramidOptions bad;
  bad.scale_factor = 0.9;
  try {
    ImagePyramid(cv::Mat(10, 10, CV_8UC1), bad);
    FAIL() << "no exception";
  } catch (const SettingsError& e) {
    EXPECT_NE(std::string(e.what()).find("pyramid.scale_factor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dfslam
