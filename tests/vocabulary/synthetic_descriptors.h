// Synthetic "places" for vocabulary tests: each place owns a set of prototype descriptors
// (binary 256-bit or float 128-D unit), and an image of a place is a noisy draw of its
// prototypes (bit flips / Gaussian noise, re-normalised) plus a few random background features.
#ifndef DFSLAM_TESTS_VOCABULARY_SYNTHETIC_DESCRIPTORS_H_
#define DFSLAM_TESTS_VOCABULARY_SYNTHETIC_DESCRIPTORS_H_

#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/util/random.h"

namespace dfslam::testing {

struct SyntheticPlacesOptions {
  DescriptorType type = DescriptorType::kOrb;
  int num_places = 30;
  int prototypes_per_place = 40;
  int features_per_image = 200;
  double background_fraction = 0.1;    // features drawn uniformly at random
  double bit_flip_probability = 0.06;  // binary noise
  double float_noise = 0.04;           // float noise (per dimension, before normalising)
  uint64_t seed = 7;
};

class SyntheticPlaces {
 public:
  explicit SyntheticPlaces(const SyntheticPlacesOptions& options)
      : options_(options), random_(options.seed) {
    for (int p = 0; p < options_.num_places; ++p) {
      prototypes_.push_back(RandomDescriptors(options_.prototypes_per_place));
    }
  }

  const SyntheticPlacesOptions& options() const { return options_; }

  // A new noisy image of `place`.
  Descriptors Image(int place) {
    Descriptors d;
    d.type = options_.type;
    const int n = options_.features_per_image;
    d.data.create(n, DescriptorCols(options_.type), DescriptorMatType(options_.type));
    const cv::Mat& proto = prototypes_[place];
    for (int i = 0; i < n; ++i) {
      if (random_.Uniform() < options_.background_fraction) {
        RandomDescriptors(1).copyTo(d.data.row(i));
      } else {
        const int j = random_.UniformInt(0, proto.rows - 1);
        Perturb(proto.row(j), d.data.row(i));
      }
    }
    return d;
  }

  // `n` uniformly random descriptors (float ones of unit length).
  cv::Mat RandomDescriptors(int n) {
    cv::Mat m(n, DescriptorCols(options_.type), DescriptorMatType(options_.type));
    for (int i = 0; i < n; ++i) {
      if (options_.type == DescriptorType::kOrb) {
        for (int j = 0; j < m.cols; ++j)
          m.at<uint8_t>(i, j) = static_cast<uint8_t>(random_.UniformInt(0, 255));
      } else {
        double norm2 = 0.0;
        for (int j = 0; j < m.cols; ++j) {
          const double v = random_.Gaussian();
          m.at<float>(i, j) = static_cast<float>(v);
          norm2 += v * v;
        }
        m.row(i) *= 1.0 / std::sqrt(norm2);
      }
    }
    return m;
  }

 private:
  void Perturb(const cv::Mat& src, cv::Mat dst) {
    if (options_.type == DescriptorType::kOrb) {
      for (int j = 0; j < src.cols; ++j) {
        unsigned v = src.at<uint8_t>(0, j);
        for (int b = 0; b < 8; ++b) {
          if (random_.Uniform() < options_.bit_flip_probability) v ^= 1u << b;
        }
        dst.at<uint8_t>(0, j) = static_cast<uint8_t>(v);
      }
    } else {
      double norm2 = 0.0;
      for (int j = 0; j < src.cols; ++j) {
        const double v = src.at<float>(0, j) + random_.Gaussian(0.0, options_.float_noise);
        dst.at<float>(0, j) = static_cast<float>(v);
        norm2 += v * v;
      }
      dst *= 1.0 / std::sqrt(norm2);
    }
  }

  SyntheticPlacesOptions options_;
  Random random_;
  std::vector<cv::Mat> prototypes_;
};

}  // namespace dfslam::testing

#endif  // DFSLAM_TESTS_VOCABULARY_SYNTHETIC_DESCRIPTORS_H_
