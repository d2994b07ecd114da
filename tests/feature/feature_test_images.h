// Deterministic test images for the feature tests (no files needed).
#ifndef DFSLAM_TESTS_FEATURE_FEATURE_TEST_IMAGES_H_
#define DFSLAM_TESTS_FEATURE_FEATURE_TEST_IMAGES_H_

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace dfslam::testing {

// Multi-scale blurred noise plus random filled rectangles and circles: corners at every
// scale, everywhere. `contrast` scales the texture around mid-grey.
inline cv::Mat MakeTexturedImage(int width, int height, uint64_t seed, double contrast = 1.0) {
  cv::RNG rng(seed);
  cv::Mat sum(height, width, CV_32F, cv::Scalar(0));
  for (int cell : {2, 5, 13, 31}) {
    cv::Mat coarse(height / cell + 2, width / cell + 2, CV_32F);
    rng.fill(coarse, cv::RNG::UNIFORM, -1.0, 1.0);
    cv::Mat up;
    cv::resize(coarse, up, cv::Size(), cell, cell, cv::INTER_CUBIC);
    sum += up(cv::Rect(0, 0, width, height)) * (0.3 + 0.02 * cell);
  }
  cv::Mat image;
  sum.convertTo(image, CV_8U, 60.0, 128.0);
  for (int i = 0; i < 120; ++i) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which drew another image).
    const int py = rng.uniform(0, height), px = rng.uniform(0, width);
    const cv::Point p(px, py);
    const int grey = rng.uniform(0, 256);
    if (i % 2 == 0) {
      const int dy = rng.uniform(8, 60), dx = rng.uniform(8, 60);
      const cv::Point q = p + cv::Point(dx, dy);
      cv::rectangle(image, p, q, cv::Scalar(grey), cv::FILLED);
    } else {
      cv::circle(image, p, rng.uniform(4, 30), cv::Scalar(grey), cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0.8);
  if (contrast != 1.0) image.convertTo(image, CV_8U, contrast, 128.0 * (1.0 - contrast));
  return image;
}

// Left part strongly textured, the rest faint: plain FAST top-N piles up on the left.
inline cv::Mat MakeUnevenImage(int width, int height, uint64_t seed) {
  cv::Mat image = MakeTexturedImage(width, height, seed, 0.35);
  const cv::Rect strong(0, 0, width / 3, height);
  MakeTexturedImage(width, height, seed + 1)(strong).copyTo(image(strong));
  return image;
}

}  // namespace dfslam::testing

#endif  // DFSLAM_TESTS_FEATURE_FEATURE_TEST_IMAGES_H_
