#include "dfslam/feature/extractor.h"

#include <gtest/gtest.h>
#include <filesystem>

#include "dfslam/feature/descriptor_computer.h"
#include "dfslam/feature/detector.h"
#include "dfslam/feature/orb.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "feature/feature_test_images.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

std::string SettingsMessage(const FeatureExtractorOptions& options) {
  try {
    FeatureExtractor::Create(options);
  } catch (const SettingsError& e) {
    return e.what();
  }
  return "";
}

TEST(FeatureExtractor, OrbExtractsDetectorKeypointsAndOrbDescriptors) {
  FeatureExtractorOptions options;
  options.descriptor = DescriptorType::kOrb;
  auto extractor = FeatureExtractor::Create(options);
  EXPECT_EQ(extractor->descriptor_type(), DescriptorType::kOrb);
  ASSERT_EQ(extractor->level_scales().size(), 8u);
  EXPECT_NEAR(extractor->level_scales()[3], 1.728, 1e-9);

  const cv::Mat image = testing::MakeTexturedImage(640, 480, 21);
  const Features f = extractor->Extract(image);
  EXPECT_GE(f.keypoints.size(), 980u);
  EXPECT_LE(f.keypoints.size(), 1000u);
  EXPECT_EQ(f.descriptors.type, DescriptorType::kOrb);
  ASSERT_EQ(f.descriptors.size(), static_cast<int>(f.keypoints.size()));

  // Same as running the parts by hand.
  const ImagePyramid pyramid(image, options.detector.pyramid);
  const std::vector<cv::KeyPoint> kps = KeypointDetector(options.detector).Detect(pyramid);
  const Descriptors d = OrbDescriptorComputer().Compute(pyramid, kps);
  ASSERT_EQ(kps.size(), f.keypoints.size());
  EXPECT_EQ(cv::norm(d.data, f.descriptors.data, cv::NORM_HAMMING), 0.0);
}

TEST(FeatureExtractor, ExtractWithPyramidHandsOutTheDetectionPyramid) {
  FeatureExtractorOptions options;
  auto extractor = FeatureExtractor::Create(options);
  const cv::Mat image = testing::MakeTexturedImage(640, 480, 22);
  ImagePyramid pyramid;
  const Features with = extractor->ExtractWithPyramid(image, &pyramid);
  const Features plain = extractor->Extract(image);
  ASSERT_EQ(with.keypoints.size(), plain.keypoints.size());
  EXPECT_EQ(cv::norm(with.descriptors.data, plain.descriptors.data, cv::NORM_HAMMING), 0.0);
  const ImagePyramid expected(image, options.detector.pyramid);
  ASSERT_EQ(pyramid.num_levels(), expected.num_levels());
  for (int l = 0; l < expected.num_levels(); ++l) {
    ASSERT_EQ(pyramid.level(l).size(), expected.level(l).size()) << "level " << l;
    EXPECT_EQ(cv::norm(pyramid.level(l), expected.level(l), cv::NORM_INF), 0.0) << "level " << l;
  }
  ImagePyramid unused;
  EXPECT_THROW(extractor->ExtractWithPyramid(cv::Mat(), &unused), InvalidArgument);
}

TEST(FeatureExtractor, BlackImageGivesNoFeatures) {
  auto extractor = FeatureExtractor::Create(FeatureExtractorOptions{});
  const Features f = extractor->Extract(cv::Mat::zeros(480, 640, CV_8UC1));
  EXPECT_TRUE(f.keypoints.empty());
  EXPECT_EQ(f.descriptors.size(), 0);
  EXPECT_EQ(f.descriptors.type, DescriptorType::kOrb);
}

TEST(FeatureExtractor, BadImagesAreInvalidArguments) {
  auto extractor = FeatureExtractor::Create(FeatureExtractorOptions{});
  EXPECT_THROW(extractor->Extract(cv::Mat()), InvalidArgument);
  EXPECT_THROW(extractor->Extract(cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0))), InvalidArgument);
}

TEST(FeatureExtractor, BadOptionsAreSettingsErrorsNamingTheField) {
  FeatureExtractorOptions o;
  o.detector.num_features = -1;
  EXPECT_NE(SettingsMessage(o).find("detector.num_features"), std::string::npos);
  o = {};
  o.detector.pyramid.num_levels = 0;
  EXPECT_NE(SettingsMessage(o).find("detector.pyramid.num_levels"), std::string::npos);
  o = {};
  o.detector.min_fast_threshold = 50;
  EXPECT_NE(SettingsMessage(o).find("detector.min_fast_threshold"), std::string::npos);
  o = {};
  o.descriptor = static_cast<DescriptorType>(7);
  EXPECT_NE(SettingsMessage(o).find("descriptor"), std::string::npos);
  o = {};
  o.descriptor = DescriptorType::kTFeat;
  o.tfeat.num_threads = -1;
  EXPECT_NE(SettingsMessage(o).find("tfeat.num_threads"), std::string::npos);
  o.tfeat.num_threads = 1;
  o.tfeat.model_path = "";
  EXPECT_NE(SettingsMessage(o).find("tfeat.model_path"), std::string::npos);
  // TFeat options are not checked for ORB.
  o.descriptor = DescriptorType::kOrb;
  EXPECT_EQ(SettingsMessage(o), "");
}

#if defined(DFSLAM_HAVE_TFEAT) && DFSLAM_HAVE_TFEAT
TEST(FeatureExtractor, TFeatMissingModelIsAModelErrorNamingThePath) {
  FeatureExtractorOptions o;
  o.descriptor = DescriptorType::kTFeat;
  o.tfeat.model_path = "/nonexistent/tfeat.onnx";
  try {
    FeatureExtractor::Create(o);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/tfeat.onnx"), std::string::npos);
  }
}

TEST(FeatureExtractor, TFeatUsesTheSameKeypointsAsOrb) {
  // The trained model if present, else the committed random-weights model (same shapes).
  std::string model = testing::SourceDir() + "/models/tfeat.onnx";
  if (!std::filesystem::exists(model)) model = testing::SourceDir() + "/models/tfeat_random.onnx";
  FeatureExtractorOptions o;
  o.descriptor = DescriptorType::kTFeat;
  o.tfeat.model_path = model;
  o.tfeat.num_threads = 1;
  o.detector.num_features = 300;
  std::unique_ptr<FeatureExtractor> tfeat;
  try {
    tfeat = FeatureExtractor::Create(o);
  } catch (const Error& e) {
    GTEST_SKIP() << "no usable TFeat model at " << model << ": " << e.what();
  }
  EXPECT_EQ(tfeat->descriptor_type(), DescriptorType::kTFeat);
  const cv::Mat image = testing::MakeTexturedImage(640, 480, 22);
  const Features ft = tfeat->Extract(image);
  o.descriptor = DescriptorType::kOrb;
  const Features fo = FeatureExtractor::Create(o)->Extract(image);
  ASSERT_EQ(ft.keypoints.size(), fo.keypoints.size());
  for (size_t i = 0; i < ft.keypoints.size(); ++i)
    EXPECT_EQ(ft.keypoints[i].pt, fo.keypoints[i].pt);
  ASSERT_EQ(ft.descriptors.size(), static_cast<int>(ft.keypoints.size()));
  EXPECT_EQ(ft.descriptors.data.type(), CV_32FC1);
  EXPECT_EQ(ft.descriptors.data.cols, kTFeatDescriptorDims);
  for (int i = 0; i < ft.descriptors.size(); ++i) {
    EXPECT_NEAR(cv::norm(ft.descriptors.data.row(i)), 1.0, 1e-4);
  }
}

// The native TFeat executors describe level 0 while the other levels are detected
// (DescribeWhileDetecting): the keypoints and descriptors must equal the sequential
// detect-then-describe ones byte for byte, for every precision this CPU runs, and with 2 threads.
TEST(FeatureExtractor, TFeatDescribedWhileDetectingEqualsSequentialExtraction) {
  std::string model = testing::SourceDir() + "/models/tfeat.onnx";
  if (!std::filesystem::exists(model)) model = testing::SourceDir() + "/models/tfeat_random.onnx";
  const cv::Mat image = testing::MakeTexturedImage(640, 480, 23);
  for (const TFeatPrecision precision :
       {TFeatPrecision::kFp32, TFeatPrecision::kBf16, TFeatPrecision::kInt8}) {
    SCOPED_TRACE(TFeatPrecisionName(precision));
    FeatureExtractorOptions o;
    o.descriptor = DescriptorType::kTFeat;
    o.tfeat.model_path = model;
    o.tfeat.num_threads = 2;
    o.tfeat.precision = precision;
    o.detector.num_features = 1000;
    std::unique_ptr<FeatureExtractor> extractor;
    std::unique_ptr<DescriptorComputer> computer;
    try {
      extractor = FeatureExtractor::Create(o);
      computer = CreateDescriptorComputer(o);
    } catch (const Error& e) {
      GTEST_SKIP() << "no usable TFeat model at " << model << ": " << e.what();
    }
    ASSERT_TRUE(computer->DescribeWhileDetecting()) << computer->Describe();
    const Features overlapped = extractor->Extract(image);
    const ImagePyramid pyramid(image, o.detector.pyramid);
    const std::vector<cv::KeyPoint> keypoints = KeypointDetector(o.detector).Detect(pyramid);
    const Descriptors sequential = computer->Compute(pyramid, keypoints);
    ASSERT_EQ(overlapped.keypoints.size(), keypoints.size());
    ASSERT_GT(keypoints.size(), 500u);
    for (size_t i = 0; i < keypoints.size(); ++i) {
      ASSERT_EQ(overlapped.keypoints[i].pt, keypoints[i].pt) << i;
      ASSERT_EQ(overlapped.keypoints[i].octave, keypoints[i].octave) << i;
      ASSERT_EQ(overlapped.keypoints[i].angle, keypoints[i].angle) << i;
    }
    ASSERT_EQ(overlapped.descriptors.data.size(), sequential.data.size());
    ASSERT_EQ(overlapped.descriptors.data.type(), sequential.data.type());
    EXPECT_EQ(0, cv::norm(overlapped.descriptors.data, sequential.data, cv::NORM_INF));
  }
}
#endif

}  // namespace
}  // namespace dfslam
