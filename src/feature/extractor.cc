#include "dfslam/feature/extractor.h"

#include <future>
#include <utility>

#include "dfslam/feature/descriptor_computer.h"
#include "dfslam/feature/detector.h"
#include "dfslam/feature/orb.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

// DFSLAM_HAVE_TFEAT is defined by src/feature/module.cmake once the TFeat sources are listed.
#if defined(DFSLAM_HAVE_TFEAT) && DFSLAM_HAVE_TFEAT
#include "dfslam/feature/onnx_descriptor.h"
#include "dfslam/feature/tfeat.h"
#define DFSLAM_WITH_TFEAT 1
#else
#define DFSLAM_WITH_TFEAT 0
#endif

namespace dfslam {
namespace {

// The one extractor: the shared detector, then the descriptor computer on the same pyramid.
// Not thread-safe (the computer may keep scratch buffers); use one extractor per thread.
class DetectAndDescribe : public FeatureExtractor {
 public:
  DetectAndDescribe(const DetectorOptions& options, std::unique_ptr<DescriptorComputer> computer)
      : detector_(options),
        computer_(std::move(computer)),
        level_scales_(ImagePyramid::LevelScales(options.pyramid)) {
    CHECK(computer_ != nullptr);
  }

  Features Extract(const cv::Mat& gray) override {
    ImagePyramid pyramid;
    return ExtractWithPyramid(gray, &pyramid);
  }

  Features ExtractWithPyramid(const cv::Mat& gray, ImagePyramid* pyramid) override {
    CHECK(pyramid != nullptr);
    if (gray.empty() || gray.type() != CV_8UC1) {
      throw InvalidArgument(
          "FeatureExtractor::Extract: the image must be a non-empty CV_8UC1 "
          "(grayscale) image");
    }
    *pyramid = ImagePyramid(gray, detector_.options().pyramid);
    Features features;
    if (computer_->DescribeWhileDetecting() && pyramid->num_levels() > 1) {
      DescribeWhileDetecting(*pyramid, &features);
    } else {
      features.keypoints = detector_.Detect(*pyramid);
      features.descriptors = computer_->Compute(*pyramid, features.keypoints);
    }
    CHECK_EQ(features.descriptors.size(), static_cast<int>(features.keypoints.size()));
    CHECK(features.descriptors.type == computer_->type());
    VLOG(2) << "extracted " << features.keypoints.size() << " "
            << DescriptorTypeName(computer_->type()) << " features";
    return features;
  }

  // Level 0 (the largest share of the keypoints) is described on a second thread while the
  // caller detects the other levels, then those are described; the keypoints and descriptors are
  // concatenated in Detect's order. Only for computers whose descriptors do not depend on the
  // batch, so the result equals the sequential one byte for byte (tested). The two Compute calls
  // never overlap.
  void DescribeWhileDetecting(const ImagePyramid& pyramid, Features* features) {
    std::vector<cv::KeyPoint> first = detector_.DetectLevels(pyramid, 0, 1);
    std::future<Descriptors> first_descriptors = std::async(
        std::launch::async, [&]() { return computer_->Compute(pyramid, first); });
    std::vector<cv::KeyPoint> rest;
    Descriptors first_done;
    try {
      rest = detector_.DetectLevels(pyramid, 1, pyramid.num_levels());
    } catch (...) {
      first_descriptors.wait();  // never leave the worker running on a dead frame
      throw;
    }
    first_done = first_descriptors.get();
    Descriptors rest_done = computer_->Compute(pyramid, rest);
    features->keypoints = std::move(first);
    features->keypoints.insert(features->keypoints.end(), rest.begin(), rest.end());
    features->descriptors.type = first_done.type;
    if (first_done.data.rows == 0) {
      features->descriptors.data = rest_done.data;
    } else if (rest_done.data.rows == 0) {
      features->descriptors.data = first_done.data;
    } else {
      cv::vconcat(first_done.data, rest_done.data, features->descriptors.data);
    }
  }

  DescriptorType descriptor_type() const override { return computer_->type(); }
  std::string DescribeDescriptor() const override { return computer_->Describe(); }
  std::string DescriptorWarning() const override { return computer_->Warning(); }
  const std::vector<double>& level_scales() const override { return level_scales_; }

 private:
  KeypointDetector detector_;
  std::unique_ptr<DescriptorComputer> computer_;
  std::vector<double> level_scales_;
};

}  // namespace

std::unique_ptr<DescriptorComputer> CreateDescriptorComputer(
    const FeatureExtractorOptions& options) {
  std::unique_ptr<DescriptorComputer> computer;
  switch (options.descriptor) {
    case DescriptorType::kOrb:
      computer = CreateOrbDescriptor();
      break;
    case DescriptorType::kTFeat:
#if DFSLAM_WITH_TFEAT
      computer = CreateTFeatDescriptor(options.tfeat);
#else
      throw SettingsError("descriptor: tfeat is not available in this build");
#endif
      break;
    case DescriptorType::kOnnx:
#if DFSLAM_WITH_TFEAT
      computer = CreateOnnxDescriptor(options.onnx);
#else
      throw SettingsError("descriptor: onnx is not available in this build");
#endif
      break;
  }
  return computer;
}

std::unique_ptr<FeatureExtractor> FeatureExtractor::Create(const FeatureExtractorOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError(why);
  return std::make_unique<DetectAndDescribe>(options.detector, CreateDescriptorComputer(options));
}

}  // namespace dfslam
