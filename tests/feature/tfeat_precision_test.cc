// The reduced-precision TFeat executors (bf16, int8): agreement with fp32 on the shipped model,
// batch and thread independence, deterministic packing, the load-time precision check and the
// fallbacks of CreateTFeatNetwork.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "feature/tfeat_kernels.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using ::testing::HasSubstr;
using tfeat_internal::FloatToBf16;

std::string ShippedModelPath() { return testing::SourceDir() + "/models/tfeat.onnx"; }
std::string RandomModelPath() { return testing::SourceDir() + "/models/tfeat_random.onnx"; }

std::unique_ptr<TFeatNetwork> Native(const TFeatWeights& w, TFeatPrecision precision, int threads) {
  NativeTFeatOptions options;
  options.precision = precision;
  options.num_threads = threads;
  return CreateNativeTFeatNetwork(w, options);
}

// `n` normalised patches of a blurred-noise image with shapes, at random places and angles.
cv::Mat Patches(int n, uint64_t seed) {
  Random random(seed);
  cv::Mat noise(300, 400, CV_8UC1), image;
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::GaussianBlur(noise, image, cv::Size(0, 0), 2.0);
  for (int k = 0; k < 30; ++k) {
    // One draw per declarator, in the order GCC evaluated them as arguments of one call (right
    // to left; clang goes left to right, which drew another image).
    const int y = random.UniformInt(0, 300), x = random.UniformInt(0, 400);
    const int grey = random.UniformInt(0, 255), radius = random.UniformInt(4, 20);
    cv::circle(image, cv::Point(x, y), radius, cv::Scalar(grey), -1);
  }
  std::vector<PatchSpec> specs(n);
  for (PatchSpec& s : specs) {
    s = PatchSpec{random.Uniform(40, 360), random.Uniform(40, 260), random.Uniform(0, 360),
                  random.Uniform(0.8, 2.0)};
  }
  return NormalizePatches(CutPatches(image, specs));
}

// Largest L2 distance between corresponding rows.
double MaxRowDistance(const cv::Mat& a, const cv::Mat& b) {
  double worst = 0.0;
  for (int i = 0; i < a.rows; ++i) worst = std::max(worst, cv::norm(a.row(i), b.row(i)));
  return worst;
}

class TFeatPrecisionTest : public ::testing::TestWithParam<TFeatPrecision> {
 protected:
  void SetUp() override {
    if (!TFeatPrecisionSupported(GetParam())) {
      GTEST_SKIP() << "this CPU has no " << TFeatPrecisionRequirement(GetParam());
    }
  }
  // Bound on the L2 distance of a descriptor to its fp32 counterpart (measured on these 300
  // patches with the shipped model: bf16 0.0036, int8 0.035; deterministic, so the bounds need
  // little headroom).
  double RowBound() const { return GetParam() == TFeatPrecision::kBf16 ? 0.01 : 0.06; }
};

TEST_P(TFeatPrecisionTest, CloseToFp32OnTheShippedModel) {
  const TFeatWeights w = LoadTFeatOnnx(ShippedModelPath());
  const cv::Mat input = Patches(300, 7);
  const cv::Mat want = RunTFeat(*Native(w, TFeatPrecision::kFp32, 2), input);
  const auto network = Native(w, GetParam(), 2);
  EXPECT_EQ(network->precision(), GetParam());
  EXPECT_THAT(network->Describe(), HasSubstr(TFeatPrecisionName(GetParam())));
  const cv::Mat got = RunTFeat(*network, input);
  RecordProperty("max_row_distance", std::to_string(MaxRowDistance(want, got)));
  EXPECT_LT(MaxRowDistance(want, got), RowBound());
  for (int i = 0; i < got.rows; ++i) EXPECT_NEAR(cv::norm(got.row(i)), 1.0, 1e-5);
  // Not trivially equal: the arithmetic really is reduced.
  EXPECT_GT(cv::norm(want, got, cv::NORM_INF), 1e-5);
}

TEST_P(TFeatPrecisionTest, RowsIndependentOfBatchAndThreads) {
  const TFeatWeights w = LoadTFeatOnnx(ShippedModelPath());
  const cv::Mat input = Patches(77, 8);
  const cv::Mat all = RunTFeat(*Native(w, GetParam(), 2), input);
  const cv::Mat part = RunTFeat(*Native(w, GetParam(), 1), input.rowRange(10, 23).clone());
  EXPECT_EQ(cv::norm(all.rowRange(10, 23), part, cv::NORM_INF), 0.0);
}

// Flat patches: int8 quantises the input with scale max |x| / 127, which is 0 for a zero patch.
TEST_P(TFeatPrecisionTest, FlatPatchesMatchFp32) {
  const TFeatWeights w = LoadTFeatOnnx(ShippedModelPath());
  cv::Mat input(3, kPatchPixels, CV_32FC1);
  input.row(0).setTo(0.0f);
  input.row(1).setTo(1.5f);
  input.row(2).setTo(-2.0f);
  const cv::Mat want = RunTFeat(*Native(w, TFeatPrecision::kFp32, 1), input);
  const cv::Mat got = RunTFeat(*Native(w, GetParam(), 1), input);
  EXPECT_TRUE(cv::checkRange(got));
  EXPECT_LT(MaxRowDistance(want, got), RowBound());
}

TEST_P(TFeatPrecisionTest, PassesItsLoadTimeCheck) {
  const TFeatWeights w = LoadTFeatOnnx(ShippedModelPath());
  const auto fp32 = Native(w, TFeatPrecision::kFp32, 2);
  const auto network = Native(w, GetParam(), 2);
  const TFeatPrecisionCheck c = CheckTFeatPrecision(*network, *fp32);
  RecordProperty("max_distance_difference", std::to_string(c.max_distance_difference));
  EXPECT_TRUE(c.passed) << c.problem;
  EXPECT_EQ(c.num_queries, kTFeatPrecisionCheckPatches);
  EXPECT_GE(c.nn_agreement, kTFeatMinNnAgreement);
  EXPECT_LT(c.max_distance_difference, TFeatMaxDistanceDifference(GetParam()) / 2);
  EXPECT_GT(c.max_distance_difference, 0.0);
  // fp32 against itself: exact.
  const TFeatPrecisionCheck same = CheckTFeatPrecision(*fp32, *fp32);
  EXPECT_TRUE(same.passed);
  EXPECT_EQ(same.nn_agreement, 1.0);
  EXPECT_EQ(same.max_distance_difference, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Precisions, TFeatPrecisionTest,
                         ::testing::Values(TFeatPrecision::kBf16, TFeatPrecision::kInt8),
                         [](const auto& info) { return TFeatPrecisionName(info.param); });

TEST(TFeatQuantizeTest, Bf16RoundsToNearestEven) {
  EXPECT_EQ(FloatToBf16(1.0f), 0x3F80);
  EXPECT_EQ(FloatToBf16(-2.0f), 0xC000);
  EXPECT_EQ(FloatToBf16(1.0f + 1.0f / 256), 0x3F80);          // tie: to the even 1.0
  EXPECT_EQ(FloatToBf16(1.0f + 3.0f / 256), 0x3F82);          // tie: to the even 1 + 2/128
  EXPECT_EQ(FloatToBf16(1.0f + 1.0f / 256 + 1e-6f), 0x3F81);  // above the tie: up
}

// A network whose outputs are those of another plus noise of a given size.
class NoisyNetwork final : public TFeatNetwork {
 public:
  NoisyNetwork(std::unique_ptr<TFeatNetwork> inner, float noise)
      : inner_(std::move(inner)), noise_(noise) {}
  void Run(const float* input, int n, float* output) override {
    inner_->Run(input, n, output);
    Random random(5);
    for (int i = 0; i < n * kTFeatOutputs; ++i) output[i] += random.Uniform(-noise_, noise_);
  }
  TFeatExecutor executor() const override { return TFeatExecutor::kNative; }
  TFeatPrecision precision() const override { return TFeatPrecision::kInt8; }
  std::string Describe() const override { return "noisy"; }

 private:
  std::unique_ptr<TFeatNetwork> inner_;
  float noise_;
};

TEST(TFeatPrecisionCheckTest, CatchesANetworkThatIsTooNoisy) {
  const TFeatWeights w = LoadTFeatOnnx(ShippedModelPath());
  auto fp32 = Native(w, TFeatPrecision::kFp32, 2);
  NoisyNetwork slightly(Native(w, TFeatPrecision::kFp32, 2), 0.001f);
  EXPECT_TRUE(CheckTFeatPrecision(slightly, *fp32).passed);
  NoisyNetwork very(Native(w, TFeatPrecision::kFp32, 2), 0.1f);
  const TFeatPrecisionCheck c = CheckTFeatPrecision(very, *fp32);
  EXPECT_FALSE(c.passed);
  EXPECT_GT(c.max_distance_difference, TFeatMaxDistanceDifference(TFeatPrecision::kInt8));
  EXPECT_THAT(c.problem, HasSubstr("nearest neighbours agree with fp32"));
}

TEST(TFeatPrecisionChoiceTest, ForcedUnsupportedPrecisionFallsBackToFp32WithWarning) {
  TFeatOptions options;
  options.model_path = ShippedModelPath();
  options.num_threads = 1;
  for (TFeatPrecision precision : {TFeatPrecision::kBf16, TFeatPrecision::kInt8}) {
    options.precision = precision;
    TFeatSelfCheck check;
    // The reduced-precision kernels are AVX-512 only: forcing AVX2 makes them unsupported on
    // every CPU.
    if (!TFeatIsaSupported(TFeatIsa::kAvx2)) GTEST_SKIP() << "no AVX2";
    const auto network = CreateTFeatNetwork(options, TFeatIsa::kAvx2, &check);
    EXPECT_EQ(network->precision(), TFeatPrecision::kFp32);
    EXPECT_THAT(network->Describe(), HasSubstr("avx2 fp32"));
    EXPECT_EQ(check.requested, precision);
    EXPECT_EQ(check.used, TFeatPrecision::kFp32);
    ASSERT_EQ(check.precision_checks.size(), 1u);
    EXPECT_FALSE(check.precision_checks[0].passed);
    EXPECT_EQ(check.precision_checks[0].num_queries, 0);
    EXPECT_THAT(check.warning,
                HasSubstr(std::string("precision ") + TFeatPrecisionName(precision) + " not used"));
    EXPECT_THAT(check.warning, HasSubstr("avx512 only"));
  }
}

TEST(TFeatPrecisionChoiceTest, AutoTakesTheFastestPassingPrecision) {
  TFeatOptions options;
  options.model_path = ShippedModelPath();
  options.num_threads = 1;
  options.precision = TFeatPrecision::kAuto;
  TFeatSelfCheck check;
  const auto network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
  EXPECT_TRUE(check.warning.empty()) << check.warning;
  const TFeatPrecision want = TFeatPrecisionSupported(TFeatPrecision::kInt8) ? TFeatPrecision::kInt8
                              : TFeatPrecisionSupported(TFeatPrecision::kBf16)
                                  ? TFeatPrecision::kBf16
                                  : TFeatPrecision::kFp32;
  EXPECT_EQ(network->precision(), want);
  EXPECT_EQ(check.used, want);
  // On a CPU without AVX2 the forced ISA below is unsupported anyway; skip then.
  if (!TFeatIsaSupported(TFeatIsa::kAvx2)) return;
  // auto on AVX2 kernels: both reduced precisions skipped silently, fp32 used.
  const auto avx2 = CreateTFeatNetwork(options, TFeatIsa::kAvx2, &check);
  EXPECT_EQ(avx2->precision(), TFeatPrecision::kFp32);
  EXPECT_EQ(check.precision_checks.size(), 2u);
  EXPECT_TRUE(check.warning.empty());
}

TEST(TFeatPrecisionChoiceTest, OptionsRejectImpossibleCombinations) {
  std::string why;
  NativeTFeatOptions native;
  native.precision = TFeatPrecision::kAuto;
  EXPECT_FALSE(native.Check(&why));
  EXPECT_THAT(why, HasSubstr("precision must be fp32, bf16 or int8"));
  TFeatOptions options;
  options.executor = TFeatExecutor::kOpenCvDnn;
  options.precision = TFeatPrecision::kInt8;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, HasSubstr("precision: the OpenCV DNN executor runs fp32 only"));
  options.model_path = RandomModelPath();
  EXPECT_THROW(CreateTFeatNetwork(options), SettingsError);
}

TEST(TFeatPrecisionChoiceTest, DescriptorComputerReportsPrecisionAndWarning) {
  TFeatOptions options;
  options.model_path = ShippedModelPath();
  options.num_threads = 1;
  options.precision = TFeatPrecision::kFp32;
  EXPECT_THAT(CreateTFeatDescriptor(options)->Describe(), HasSubstr("tfeat, native"));
  EXPECT_THAT(CreateTFeatDescriptor(options)->Describe(), HasSubstr("fp32, 1 thread"));
  EXPECT_EQ(CreateTFeatDescriptor(options)->Warning(), "");
}

}  // namespace
}  // namespace dfslam
