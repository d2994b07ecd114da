// The two TFeat executors: agreement on every ISA path, unit norm, batch and thread
// independence, the vectorised tanh, the load-time self-check and its fallback, and the
// DescriptorComputer.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "feature/tfeat_kernels.h"
#include "feature/tfeat_onnx_writer.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using ::testing::HasSubstr;

std::string RandomModelPath() { return testing::SourceDir() + "/models/tfeat_random.onnx"; }

// A textured synthetic scene: blurred noise at two scales, rectangles, discs and lines.
cv::Mat Scene(int width, int height, uint64_t seed) {
  Random random(seed);
  cv::Mat coarse(height / 8, width / 8, CV_8UC1), fine(height, width, CV_8UC1);
  for (int y = 0; y < coarse.rows; ++y) {
    for (int x = 0; x < coarse.cols; ++x) coarse.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) fine.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::Mat img;
  cv::resize(coarse, img, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.2);
  cv::addWeighted(img, 0.7, fine, 0.3, 0, img);
  for (int k = 0; k < 40; ++k) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which drew another image).
    const int y = random.UniformInt(0, height), x = random.UniformInt(0, width);
    const cv::Point p(x, y);
    const cv::Scalar c(random.UniformInt(0, 255));
    if (k % 3 == 0) cv::rectangle(img, p, p + cv::Point(random.UniformInt(5, 40), 20), c, -1);
    if (k % 3 == 1) cv::circle(img, p, random.UniformInt(3, 15), c, -1);
    if (k % 3 == 2) cv::line(img, p, p + cv::Point(30, random.UniformInt(-30, 30)), c, 2);
  }
  return img;
}

// `n` normalised patches cut from the scene at random positions, angles and scales.
cv::Mat RealishInput(int n, uint64_t seed) {
  const cv::Mat img = Scene(400, 300, seed);
  Random random(seed + 1);
  std::vector<PatchSpec> specs(n);
  for (PatchSpec& s : specs) {
    s = PatchSpec{random.Uniform(0, 400), random.Uniform(0, 300), random.Uniform(0, 360),
                  random.Uniform(0.8, 3.0)};
  }
  return NormalizePatches(CutPatches(img, specs));
}

std::vector<TFeatIsa> AllIsas() { return {TFeatIsa::kScalar, TFeatIsa::kAvx2, TFeatIsa::kAvx512}; }

std::unique_ptr<TFeatNetwork> Native(const TFeatWeights& w, TFeatIsa isa, int threads) {
  NativeTFeatOptions options;
  options.isa = isa;
  options.num_threads = threads;
  return CreateNativeTFeatNetwork(w, options);
}

double MaxRowNormError(const cv::Mat& out) {
  double worst = 0.0;
  for (int i = 0; i < out.rows; ++i) worst = std::max(worst, std::abs(cv::norm(out.row(i)) - 1.0));
  return worst;
}

class TFeatExecutorTest : public ::testing::TestWithParam<TFeatIsa> {
 protected:
  void SetUp() override {
    if (!TFeatIsaSupported(GetParam())) {
      GTEST_SKIP() << "this CPU or build has no " << TFeatIsaName(GetParam()) << " kernels";
    }
  }
};

TEST_P(TFeatExecutorTest, AgreesWithOpenCvOn200Patches) {
  const auto reference = CreateOpenCvTFeatNetwork(RandomModelPath(), 0);
  const auto native = Native(LoadTFeatOnnx(RandomModelPath()), GetParam(), 2);
  const cv::Mat input = RealishInput(200, 42);
  const cv::Mat expected = RunTFeat(*reference, input);
  const cv::Mat got = RunTFeat(*native, input);
  EXPECT_LT(cv::norm(expected, got, cv::NORM_INF), 1e-4) << native->Describe();
  EXPECT_LT(MaxRowNormError(got), 1e-5);
  EXPECT_LT(MaxRowNormError(expected), 1e-5);
  // Outputs are not degenerate: different patches give clearly different descriptors.
  EXPECT_GT(cv::norm(got.row(0), got.row(1)), 0.05);
}

// Weights 4x larger drive the tanh units into saturation, where approximations go wrong.
TEST_P(TFeatExecutorTest, AgreesWithOpenCvWhenTanhSaturates) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(99, 4.0);
  const std::string path = dir.File("strong.onnx");
  WriteFileAtomically(path, testing::WriteTFeatOnnx(spec));
  const auto reference = CreateOpenCvTFeatNetwork(path, 0);
  const auto native = Native(LoadTFeatOnnx(path), GetParam(), 1);
  const cv::Mat input = RealishInput(64, 7);
  EXPECT_LT(cv::norm(RunTFeat(*reference, input), RunTFeat(*native, input), cv::NORM_INF), 1e-4);
}

// A graph that L2-normalises in the graph (F.normalize's export) gives the same descriptors.
TEST_P(TFeatExecutorTest, AgreesWithOpenCvOnAGraphWithAnL2Tail) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(12);
  spec.l2_tail = true;
  spec.output_dims = {-1, -1};
  const std::string path = dir.File("normalised.onnx");
  WriteFileAtomically(path, testing::WriteTFeatOnnx(spec));
  const auto reference = CreateOpenCvTFeatNetwork(path, 0);
  const auto native = Native(LoadTFeatOnnx(path), GetParam(), 1);
  const cv::Mat input = RealishInput(40, 8);
  const cv::Mat expected = RunTFeat(*reference, input);
  EXPECT_LT(cv::norm(expected, RunTFeat(*native, input), cv::NORM_INF), 1e-4);
  EXPECT_LT(MaxRowNormError(expected), 1e-5);
}

TEST_P(TFeatExecutorTest, BatchOfOneEqualsBatchOfN) {
  const TFeatWeights w = LoadTFeatOnnx(RandomModelPath());
  const auto native = Native(w, GetParam(), 2);
  const cv::Mat input = RealishInput(77, 3);  // not a multiple of any block size
  const cv::Mat batch = RunTFeat(*native, input);
  for (int i : {0, 1, 13, 40, 76}) {
    const cv::Mat single = RunTFeat(*native, input.row(i).clone());
    EXPECT_LT(cv::norm(single, batch.row(i), cv::NORM_INF), 1e-6) << "row " << i;
  }
  // One thread or three: the same numbers.
  EXPECT_LT(cv::norm(RunTFeat(*Native(w, GetParam(), 1), input), batch, cv::NORM_INF), 1e-6);
  EXPECT_LT(cv::norm(RunTFeat(*Native(w, GetParam(), 3), input), batch, cv::NORM_INF), 1e-6);
  EXPECT_EQ(RunTFeat(*native, cv::Mat(0, kPatchPixels, CV_32FC1)).rows, 0);
}

INSTANTIATE_TEST_SUITE_P(AllIsas, TFeatExecutorTest, ::testing::ValuesIn(AllIsas()),
                         [](const auto& info) { return std::string(TFeatIsaName(info.param)); });

TEST(TFeatOpenCvTest, BatchOfOneEqualsBatchOfN) {
  const auto reference = CreateOpenCvTFeatNetwork(RandomModelPath(), 1);
  const cv::Mat input = RealishInput(20, 5);
  const cv::Mat batch = RunTFeat(*reference, input);
  for (int i : {0, 19}) {
    EXPECT_LT(cv::norm(RunTFeat(*reference, input.row(i).clone()), batch.row(i), cv::NORM_INF),
              1e-6);
  }
}

TEST(TFeatTanhTest, VectorisedTanhIsAccurate) {
  std::vector<float> x;
  for (double v = -12.0; v <= 12.0; v += 1.0 / 1024) x.push_back(static_cast<float>(v));
  x.push_back(0.0f);
  x.push_back(-0.0f);
  x.push_back(1e-30f);
  x.push_back(100.0f);
  x.push_back(-1e30f);
  std::vector<float> y(x.size());
  for (TFeatIsa isa : {TFeatIsa::kAvx2, TFeatIsa::kAvx512}) {
    if (!TFeatIsaSupported(isa)) continue;
    if (isa == TFeatIsa::kAvx2)
      tfeat_internal::TanhAvx2(x.data(), static_cast<int>(x.size()), y.data());
    if (isa == TFeatIsa::kAvx512) {
      tfeat_internal::TanhAvx512(x.data(), static_cast<int>(x.size()), y.data());
    }
    double worst = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      worst = std::max(worst, std::abs(y[i] - std::tanh(static_cast<double>(x[i]))));
    }
    EXPECT_LT(worst, 1e-6) << TFeatIsaName(isa);
    EXPECT_EQ(y[y.size() - 1], -1.0f);
    EXPECT_EQ(y[y.size() - 2], 1.0f);
  }
}

TEST(TFeatSelfCheckTest, NativePassesAndIsChosen) {
  TFeatOptions options;
  options.model_path = RandomModelPath();
  options.num_threads = 2;
  TFeatSelfCheck check;
  const auto network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
  EXPECT_TRUE(check.ran);
  EXPECT_TRUE(check.passed);
  EXPECT_EQ(check.num_patches, kTFeatSelfCheckPatches);
  EXPECT_LT(check.max_abs_diff, 1e-5);
  EXPECT_EQ(network->executor(), TFeatExecutor::kNative);
  EXPECT_THAT(network->Describe(), HasSubstr(TFeatIsaName(BestTFeatIsa())));

  options.executor = TFeatExecutor::kOpenCvDnn;
  const auto reference = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
  EXPECT_FALSE(check.ran);
  EXPECT_EQ(reference->executor(), TFeatExecutor::kOpenCvDnn);
}

// A network that is subtly wrong: the fallback must catch it.
class PerturbedNetwork final : public TFeatNetwork {
 public:
  explicit PerturbedNetwork(std::unique_ptr<TFeatNetwork> inner) : inner_(std::move(inner)) {}
  void Run(const float* input, int n, float* output) override {
    inner_->Run(input, n, output);
    if (n > 3) output[3 * kTFeatOutputs + 5] += 2e-4f;
  }
  TFeatExecutor executor() const override { return TFeatExecutor::kNative; }
  std::string Describe() const override { return "perturbed"; }

 private:
  std::unique_ptr<TFeatNetwork> inner_;
};

TEST(TFeatSelfCheckTest, DisagreeingNetworkFallsBackToOpenCv) {
  auto bad = std::make_unique<PerturbedNetwork>(
      Native(LoadTFeatOnnx(RandomModelPath()), TFeatIsa::kAuto, 1));
  TFeatSelfCheck check;
  const auto chosen = SelectCheckedTFeatNetwork(
      std::move(bad), CreateOpenCvTFeatNetwork(RandomModelPath(), 1), RandomModelPath(), &check);
  EXPECT_TRUE(check.ran);
  EXPECT_FALSE(check.passed);
  EXPECT_NEAR(check.max_abs_diff, 2e-4, 2e-5);
  EXPECT_EQ(chosen->executor(), TFeatExecutor::kOpenCvDnn);
}

TEST(TFeatSelfCheckTest, BadModelsAndOptionsThrowAtCreation) {
  TFeatOptions options;
  options.model_path = "/nonexistent/tfeat_nope.onnx";
  try {
    CreateTFeatDescriptor(options);
    FAIL() << "expected ModelError";
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("tfeat_nope.onnx"));
  }
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.output_dims = {-1, 64};
  options.model_path = dir.File("dim64.onnx");
  WriteFileAtomically(options.model_path, testing::WriteTFeatOnnx(spec));
  for (TFeatExecutor executor : {TFeatExecutor::kNative, TFeatExecutor::kOpenCvDnn}) {
    options.executor = executor;
    try {
      CreateTFeatDescriptor(options);
      FAIL() << "expected ModelError";
    } catch (const ModelError& e) {
      EXPECT_THAT(e.what(), HasSubstr("dim64.onnx"));
    }
  }
  options.model_path = RandomModelPath();
  options.num_threads = -1;
  EXPECT_THROW(CreateTFeatDescriptor(options), SettingsError);
}

TEST(TFeatDescriptorTest, ComputesUnitRowsForDetectedKeypoints) {
  const cv::Mat img = Scene(640, 480, 17);
  DetectorOptions detector_options;
  detector_options.num_features = 500;
  const ImagePyramid pyramid(img, detector_options.pyramid);
  const std::vector<cv::KeyPoint> keypoints = KeypointDetector(detector_options).Detect(pyramid);
  ASSERT_GT(keypoints.size(), 300u);

  TFeatOptions options;
  options.model_path = RandomModelPath();
  options.num_threads = 2;
  const auto computer = CreateTFeatDescriptor(options);
  EXPECT_EQ(computer->type(), DescriptorType::kTFeat);
  const Descriptors d = computer->Compute(pyramid, keypoints);
  EXPECT_EQ(d.type, DescriptorType::kTFeat);
  ASSERT_EQ(d.data.rows, static_cast<int>(keypoints.size()));
  ASSERT_EQ(d.data.cols, kTFeatDescriptorDims);
  ASSERT_EQ(d.data.type(), CV_32FC1);
  EXPECT_LT(MaxRowNormError(d.data), 1e-5);
  // The same as cutting, normalising and running the OpenCV reference by hand.
  const auto reference = CreateOpenCvTFeatNetwork(RandomModelPath(), 2);
  const cv::Mat expected = RunTFeat(*reference, NormalizePatches(CutPatches(pyramid, keypoints)));
  EXPECT_LT(cv::norm(expected, d.data, cv::NORM_INF), 1e-4);
  // No keypoints: an empty 0 x 128 float matrix.
  const Descriptors none = computer->Compute(pyramid, {});
  EXPECT_EQ(none.data.rows, 0);
  EXPECT_EQ(none.data.type(), CV_32FC1);
}

}  // namespace
}  // namespace dfslam
