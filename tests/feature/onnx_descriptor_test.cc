// The generic ONNX patch descriptor (Descriptor.type onnx, issue 20): a TFeat-shaped graph run
// through the generic path gives TFeat's descriptors; rows are padded to 128 with zeros for a
// smaller output; settings that disagree with the graph name the key and the file; the model
// hash. (A network of another architecture end to end: onnx_descriptor_end_to_end.py.)
#include "dfslam/feature/onnx_descriptor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using ::testing::HasSubstr;

std::string RandomModelPath() { return testing::SourceDir() + "/models/tfeat_random.onnx"; }

cv::Mat Texture(uint64_t seed) {
  Random random(seed);
  cv::Mat noise(240, 320, CV_8UC1);
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::Mat img;
  cv::GaussianBlur(noise, img, cv::Size(0, 0), 2.0);
  cv::normalize(img, img, 0, 255, cv::NORM_MINMAX);
  return img;
}

struct Detected {
  ImagePyramid pyramid;
  std::vector<cv::KeyPoint> keypoints;
};

Detected Detect(const cv::Mat& img) {
  DetectorOptions options;
  options.num_features = 200;
  Detected d;
  d.pyramid = ImagePyramid(img, options.pyramid);
  d.keypoints = KeypointDetector(options).Detect(d.pyramid);
  return d;
}

OnnxDescriptorOptions TFeatShaped() {
  OnnxDescriptorOptions o;
  o.model_path = RandomModelPath();
  o.executor = TFeatExecutor::kOpenCvDnn;
  o.num_threads = 1;
  return o;
}

std::string ErrorOf(const OnnxDescriptorOptions& o) {
  try {
    CreateOnnxDescriptor(o);
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

TEST(OnnxDescriptorTest, TFeatShapedGraphGivesTFeatDescriptors) {
  const Detected d = Detect(Texture(3));
  ASSERT_GT(d.keypoints.size(), 50u);
  TFeatOptions tfeat;
  tfeat.model_path = RandomModelPath();
  tfeat.executor = TFeatExecutor::kOpenCvDnn;
  tfeat.num_threads = 1;
  const Descriptors reference = CreateTFeatDescriptor(tfeat)->Compute(d.pyramid, d.keypoints);
  for (TFeatExecutor executor : {TFeatExecutor::kOpenCvDnn, TFeatExecutor::kNative}) {
    OnnxDescriptorOptions o = TFeatShaped();
    o.executor = executor;
    auto computer = CreateOnnxDescriptor(o);
    EXPECT_EQ(computer->type(), DescriptorType::kOnnx);
    const Descriptors generic = computer->Compute(d.pyramid, d.keypoints);
    EXPECT_EQ(generic.type, DescriptorType::kOnnx);
    ASSERT_EQ(generic.data.size(), reference.data.size());
    EXPECT_LT(cv::norm(generic.data, reference.data, cv::NORM_INF), 1e-4) << computer->Describe();
  }
}

TEST(OnnxDescriptorTest, FixedNormalisationAndUprightPatchesChangeTheInput) {
  const Detected d = Detect(Texture(4));
  const Descriptors rotated = CreateOnnxDescriptor(TFeatShaped())->Compute(d.pyramid, d.keypoints);
  OnnxDescriptorOptions upright = TFeatShaped();
  upright.rotate = false;
  OnnxDescriptorOptions fixed = TFeatShaped();
  fixed.normalization = PatchNormalization::kFixed;
  fixed.input_scale = 1.0 / 255.0;
  for (const OnnxDescriptorOptions& o : {upright, fixed}) {
    const Descriptors other = CreateOnnxDescriptor(o)->Compute(d.pyramid, d.keypoints);
    EXPECT_GT(cv::norm(other.data, rotated.data, cv::NORM_INF), 1e-3);
    for (int i = 0; i < other.data.rows; ++i) {
      EXPECT_NEAR(cv::norm(other.data.row(i)), 1.0, 1e-4);
    }
  }
}

TEST(OnnxDescriptorTest, MismatchingSettingsNameTheKeyAndTheFile) {
  OnnxDescriptorOptions size = TFeatShaped();
  size.patch_size = 48;
  EXPECT_THAT(ErrorOf(size), HasSubstr(kOnnxPatchSizeKey));
  EXPECT_THAT(ErrorOf(size), HasSubstr(RandomModelPath()));
  EXPECT_THAT(ErrorOf(size), HasSubstr("[?,1,32,32]"));
  OnnxDescriptorOptions dims = TFeatShaped();
  dims.output_dims = 64;
  EXPECT_THAT(ErrorOf(dims), HasSubstr(kOnnxOutputDimsKey));
  EXPECT_THAT(ErrorOf(dims), HasSubstr(RandomModelPath()));
  // tfeat_random.onnx has no normalisation in the graph, so its rows are not unit length.
  OnnxDescriptorOptions norm = TFeatShaped();
  norm.l2_normalize = false;
  EXPECT_THAT(ErrorOf(norm), HasSubstr(kOnnxL2NormalizeKey));
  OnnxDescriptorOptions missing = TFeatShaped();
  missing.model_path = testing::SourceDir() + "/models/no_such_model.onnx";
  EXPECT_THAT(ErrorOf(missing), HasSubstr("no_such_model.onnx"));
  OnnxDescriptorOptions invalid = TFeatShaped();
  invalid.output_dims = 129;
  EXPECT_THROW(CreateOnnxDescriptor(invalid), SettingsError);
}

TEST(OnnxDescriptorTest, ModelHashIsOfTheFileBytes) {
  testing::TempDir dir;
  const std::string copy = dir.File("copy.onnx");
  const std::string bytes = ReadFileToString(RandomModelPath());
  WriteFileAtomically(copy, bytes);
  EXPECT_EQ(ModelFileHash(copy), ModelFileHash(RandomModelPath()));
  std::string changed = bytes;
  changed[changed.size() / 2] ^= 1;
  WriteFileAtomically(copy, changed);
  EXPECT_NE(ModelFileHash(copy), ModelFileHash(RandomModelPath()));
  EXPECT_THROW(ModelFileHash(dir.File("none.onnx")), ModelError);
}

}  // namespace
}  // namespace dfslam
