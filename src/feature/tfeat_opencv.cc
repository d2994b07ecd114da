// The reference TFeat executor: OpenCV DNN on the CPU, one forward pass per batch.
#include <cstring>
#include <opencv2/core/utility.hpp>
#include <opencv2/dnn.hpp>
#include <utility>

#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "feature/tfeat_kernels.h"

namespace dfslam {
namespace {

class OpenCvTFeatNetwork final : public TFeatNetwork {
 public:
  // cv::dnn::Net is a reference-counted handle: copying it shares the network.
  OpenCvTFeatNetwork(const cv::dnn::Net& net, int num_threads, std::string path)
      : net_(net), num_threads_(num_threads), path_(std::move(path)) {}

  void Run(const float* input, int n, float* output) override {
    if (n <= 0) return;
    const int dims[4] = {n, 1, kPatchSize, kPatchSize};
    // OpenCV only reads the blob; the const_cast avoids copying the batch.
    const cv::Mat blob(4, dims, CV_32F, const_cast<float*>(input));
    net_.setInput(blob);
    const cv::Mat out = net_.forward();
    if (out.total() != static_cast<size_t>(n) * kTFeatOutputs || out.type() != CV_32F ||
        !out.isContinuous()) {
      throw ModelError(DescribeProblem(path_, "",
                                       "OpenCV DNN returned " + std::to_string(out.total()) +
                                           " values for " + std::to_string(n) +
                                           " patches, expected 128 each"));
    }
    std::memcpy(output, out.ptr<float>(), sizeof(float) * n * kTFeatOutputs);
    tfeat_internal::NormalizeRows(output, n, kTFeatOutputs);
  }

  TFeatExecutor executor() const override { return TFeatExecutor::kOpenCvDnn; }
  std::string Describe() const override {
    const int threads = num_threads_ > 0 ? num_threads_ : cv::getNumThreads();
    return "opencv-dnn, " + std::to_string(threads) + (threads == 1 ? " thread" : " threads");
  }

 private:
  cv::dnn::Net net_;
  int num_threads_;
  std::string path_;
};

}  // namespace

std::unique_ptr<TFeatNetwork> CreateOpenCvTFeatNetwork(const std::string& model_path,
                                                       int num_threads) {
  if (num_threads < 0) {
    throw InvalidArgument("CreateOpenCvTFeatNetwork: num_threads must be >= 0, got " +
                          std::to_string(num_threads));
  }
  std::string bytes;
  try {
    RequireFile(model_path, "TFeat model (ONNX)");
    bytes = ReadFileToString(model_path);
  } catch (const FileError& e) {
    throw ModelError(e.what());
  }
  ParseTFeatOnnx(bytes, model_path);  // the same architecture checks as the native executor
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& e) {
    throw ModelError(
        DescribeProblem(model_path, "", std::string("OpenCV DNN cannot load it: ") + e.what()));
  }
  if (net.empty()) {
    throw ModelError(DescribeProblem(model_path, "", "OpenCV DNN loaded an empty network"));
  }
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // Once, here, not before each batch: the stereo System runs two extractors on two threads, and
  // OpenCV's thread-count setting is process-wide and not safe to change while another thread is
  // inside cv::parallel_for_.
  if (num_threads > 0 && cv::getNumThreads() != num_threads) cv::setNumThreads(num_threads);
  return std::make_unique<OpenCvTFeatNetwork>(net, num_threads, model_path);
}

}  // namespace dfslam
