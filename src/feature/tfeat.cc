// Executor selection with the load-time self-check, and the TFeat DescriptorComputer.
#include "dfslam/feature/tfeat.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "dfslam/feature/patch.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "feature/tfeat_precision.h"

namespace dfslam {
namespace {

constexpr uint64_t kSelfCheckSeed = 20160919;  // fixed: the check is the same on every run

void ValidateOptions(const TFeatOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("TFeat options: " + why);
}

class TFeatDescriptorComputer final : public DescriptorComputer {
 public:
  TFeatDescriptorComputer(std::unique_ptr<TFeatNetwork> network, std::string warning)
      : network_(std::move(network)), warning_(std::move(warning)) {}

  DescriptorType type() const override { return DescriptorType::kTFeat; }
  std::string Describe() const override { return "tfeat, " + network_->Describe(); }
  std::string Warning() const override { return warning_; }
  // The native executors describe every patch on its own (their blocks over patches do not mix
  // patches' sums, and int8's input scale is per patch); OpenCV DNN may pick other algorithms
  // for other batch sizes.
  bool DescribeWhileDetecting() const override {
    return network_->executor() == TFeatExecutor::kNative;
  }

  Descriptors Compute(const ImagePyramid& pyramid,
                      const std::vector<cv::KeyPoint>& keypoints) override {
    Descriptors d;
    d.type = DescriptorType::kTFeat;
    d.data = RunTFeat(*network_, NormalizePatches(CutPatches(pyramid, keypoints)));
    return d;
  }

 private:
  std::unique_ptr<TFeatNetwork> network_;
  std::string warning_;  // why the precision asked for is not used ("" when it is)
};

}  // namespace

cv::Mat RunTFeat(TFeatNetwork& network, const cv::Mat& input) {
  if (input.type() != CV_32FC1 || (input.rows > 0 && input.cols != kPatchPixels) ||
      !input.isContinuous()) {
    throw InvalidArgument("RunTFeat: expected continuous N x 1024 CV_32FC1 input");
  }
  cv::Mat output(input.rows, kTFeatOutputs, CV_32FC1);
  network.Run(input.ptr<float>(), input.rows, output.ptr<float>());
  return output;
}

cv::Mat TFeatSelfCheckInput() {
  // A smooth random texture with edges, cut at random positions, angles and scales.
  Random random(kSelfCheckSeed);
  cv::Mat noise(96, 96, CV_8UC1);
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(0, 0), 1.5);
  cv::rectangle(image, cv::Rect(20, 30, 30, 25), cv::Scalar(240), cv::FILLED);
  cv::circle(image, cv::Point(65, 60), 12, cv::Scalar(15), cv::FILLED);
  std::vector<PatchSpec> specs(kTFeatSelfCheckPatches);
  for (PatchSpec& s : specs) {
    s.x = random.Uniform(20, 76);
    s.y = random.Uniform(20, 76);
    s.angle_deg = random.Uniform(0, 360);
    s.scale = random.Uniform(0.7, 1.5);
  }
  return NormalizePatches(CutPatches(image, specs));
}

double MaxAbsDifference(TFeatNetwork& a, TFeatNetwork& b, const cv::Mat& input) {
  const cv::Mat out_a = RunTFeat(a, input);
  const cv::Mat out_b = RunTFeat(b, input);
  double max_diff = 0.0;
  for (int i = 0; i < out_a.rows; ++i) {
    for (int k = 0; k < kTFeatOutputs; ++k) {
      const double d = std::abs(static_cast<double>(out_a.at<float>(i, k)) - out_b.at<float>(i, k));
      if (!(d <= max_diff)) max_diff = std::isnan(d) ? HUGE_VAL : d;  // NaN counts as a mismatch
    }
  }
  return max_diff;
}

std::unique_ptr<TFeatNetwork> CreateTFeatNetwork(const TFeatOptions& options, TFeatIsa isa,
                                                 TFeatSelfCheck* check) {
  ValidateOptions(options);
  TFeatSelfCheck local_check;
  if (check == nullptr) check = &local_check;
  *check = TFeatSelfCheck();
  std::unique_ptr<TFeatNetwork> reference =
      CreateOpenCvTFeatNetwork(options.model_path, options.num_threads);
  if (options.executor == TFeatExecutor::kOpenCvDnn) return reference;

  NativeTFeatOptions native_options;
  native_options.isa = isa;
  native_options.num_threads = options.num_threads;
  std::string why;
  if (!native_options.Check(&why)) {
    throw SettingsError(DescribeProblem("", "TFeat native executor", why));
  }
  const TFeatWeights weights = LoadTFeatOnnx(options.model_path);
  std::unique_ptr<TFeatNetwork> fp32 =
      SelectCheckedTFeatNetwork(CreateNativeTFeatNetwork(weights, native_options),
                                std::move(reference), options.model_path, check);
  return tfeat_internal::ChooseTFeatPrecision(std::move(fp32), weights, native_options,
                                              options.precision, options.model_path, check);
}

std::unique_ptr<TFeatNetwork> SelectCheckedTFeatNetwork(std::unique_ptr<TFeatNetwork> candidate,
                                                        std::unique_ptr<TFeatNetwork> reference,
                                                        const std::string& model_path,
                                                        TFeatSelfCheck* check) {
  CHECK(candidate != nullptr && reference != nullptr);
  TFeatSelfCheck result;
  result.ran = true;
  const cv::Mat input = TFeatSelfCheckInput();
  result.num_patches = input.rows;
  result.max_abs_diff = MaxAbsDifference(*candidate, *reference, input);
  result.passed = result.max_abs_diff < kTFeatSelfCheckTolerance;  // false for NaN too
  if (check) *check = result;
  if (!result.passed) {
    LOG(WARNING) << model_path << ": TFeat " << candidate->Describe()
                 << " disagrees with OpenCV DNN (max abs difference " << result.max_abs_diff
                 << " on " << result.num_patches << " patches, tolerance "
                 << kTFeatSelfCheckTolerance << "); using OpenCV DNN instead";
    return reference;
  }
  VLOG(1) << model_path << ": TFeat " << candidate->Describe()
          << " agrees with OpenCV DNN (max abs difference " << result.max_abs_diff << ")";
  return candidate;
}

std::unique_ptr<DescriptorComputer> CreateTFeatDescriptor(const TFeatOptions& options) {
  TFeatSelfCheck check;
  std::unique_ptr<TFeatNetwork> network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
  return std::make_unique<TFeatDescriptorComputer>(std::move(network), check.warning);
}

std::unique_ptr<DescriptorComputer> CreateTFeatDescriptor(std::unique_ptr<TFeatNetwork> network) {
  CHECK(network != nullptr);
  return std::make_unique<TFeatDescriptorComputer>(std::move(network), "");
}

}  // namespace dfslam
