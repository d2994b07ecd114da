// The generic ONNX patch descriptor: shape checks against the options, the executors (OpenCV DNN
// for any graph, TFeat's native one for TFeat-shaped graphs) and the DescriptorComputer.
#include "dfslam/feature/onnx_descriptor.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core/utility.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <utility>
#include <vector>

#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/feature/tfeat_model.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "feature/onnx_model.h"
#include "feature/tfeat_kernels.h"

namespace dfslam {
namespace {

constexpr uint64_t kCheckSeed = 20201220;  // fixed: the load-time check is the same every run

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

[[noreturn]] void Mismatch(const std::string& path, const std::string& key,
                           const std::string& problem) {
  throw ModelError(DescribeProblem(path, key, problem));
}

// A network on N x P*P float rows -> N x D float rows (not yet normalised).
class PatchNetwork {
 public:
  virtual ~PatchNetwork() = default;
  virtual cv::Mat Run(const cv::Mat& input) = 0;
  virtual std::string Describe() const = 0;
};

class OpenCvPatchNetwork final : public PatchNetwork {
 public:
  OpenCvPatchNetwork(const cv::dnn::Net& net, const OnnxDescriptorOptions& options)
      : net_(net), options_(options) {}

  cv::Mat Run(const cv::Mat& input) override {
    const int n = input.rows;
    const int d = options_.output_dims;
    cv::Mat output(n, d, CV_32FC1);
    if (n == 0) return output;
    const int p = options_.patch_size;
    const int dims[4] = {n, 1, p, p};
    const cv::Mat blob(4, dims, CV_32F, const_cast<float*>(input.ptr<float>()));
    net_.setInput(blob);
    const cv::Mat out = net_.forward();
    if (out.type() != CV_32F || !out.isContinuous() || out.total() != static_cast<size_t>(n) * d) {
      Mismatch(options_.model_path, kOnnxOutputDimsKey,
               "is " + std::to_string(d) + ", but the network returned " +
                   std::to_string(out.total()) + " values for " + std::to_string(n) + " patches (" +
                   Num(static_cast<double>(out.total()) / n) + " each)");
    }
    std::memcpy(output.ptr<float>(), out.ptr<float>(), sizeof(float) * n * d);
    return output;
  }

  std::string Describe() const override {
    const int threads = options_.num_threads > 0 ? options_.num_threads : cv::getNumThreads();
    return "opencv-dnn, " + std::to_string(threads) + (threads == 1 ? " thread" : " threads");
  }

 private:
  cv::dnn::Net net_;
  OnnxDescriptorOptions options_;
};

// TFeat's executors behind the generic interface (P = 32, D = 128, rows already unit length).
class TFeatPatchNetwork final : public PatchNetwork {
 public:
  explicit TFeatPatchNetwork(std::unique_ptr<TFeatNetwork> network)
      : network_(std::move(network)) {}
  cv::Mat Run(const cv::Mat& input) override { return RunTFeat(*network_, input); }
  std::string Describe() const override { return "tfeat-shaped, " + network_->Describe(); }

 private:
  std::unique_ptr<TFeatNetwork> network_;
};

bool IsInitializer(const onnx::Graph& g, const std::string& name) {
  return std::any_of(g.initializers.begin(), g.initializers.end(),
                     [&](const onnx::Tensor& t) { return t.name == name; });
}

// The graph's one input must be float [N, 1, P, P] and its one output [N, D] (or [N, D, 1, 1]),
// P and D as the options say (symbolic dimensions pass; the forward check pins D).
void CheckGraphShapes(const onnx::Graph& g, const OnnxDescriptorOptions& o) {
  const std::string& path = o.model_path;
  std::vector<const onnx::ValueInfo*> inputs;
  for (const onnx::ValueInfo& v : g.inputs) {
    if (!IsInitializer(g, v.name)) inputs.push_back(&v);
  }
  if (inputs.size() != 1) {
    Mismatch(path, "graph.input",
             "found " + std::to_string(inputs.size()) + " inputs, expected one (N x 1 x P x P)");
  }
  const onnx::ValueInfo& in = *inputs[0];
  if (in.elem_type != onnx::kFloat) {
    Mismatch(path, "graph.input",
             "element type " + std::to_string(in.elem_type) + ", expected 1 (float)");
  }
  if (in.has_shape) {
    if (in.dims.size() != 4) {
      Mismatch(path, "graph.input",
               "shape " + onnx::ShapeString(in.dims) + ", expected [N,1,P,P] (grey patches)");
    }
    if (in.dims[1] > 0 && in.dims[1] != 1) {
      Mismatch(path, "graph.input",
               "takes " + std::to_string(in.dims[1]) + " channels (shape " +
                   onnx::ShapeString(in.dims) + "), dfslam feeds grey patches: 1 channel");
    }
    for (int k = 2; k < 4; ++k) {
      if (in.dims[k] > 0 && in.dims[k] != o.patch_size) {
        Mismatch(path, kOnnxPatchSizeKey,
                 "is " + std::to_string(o.patch_size) + ", but the graph input '" + in.name +
                     "' has shape " + onnx::ShapeString(in.dims) + " (patches of " +
                     std::to_string(in.dims[k]) + " pixels)");
      }
    }
  }
  if (g.outputs.size() != 1) {
    Mismatch(path, "graph.output",
             "found " + std::to_string(g.outputs.size()) + " outputs, expected one (N x D)");
  }
  const onnx::ValueInfo& out = g.outputs[0];
  if (!out.has_shape || out.dims.size() < 2) return;  // the forward check decides
  int64_t width = 1;
  for (size_t k = 1; k < out.dims.size(); ++k) {
    if (out.dims[k] < 0) return;
    width *= out.dims[k];
  }
  if (width != o.output_dims) {
    Mismatch(path, kOnnxOutputDimsKey,
             "is " + std::to_string(o.output_dims) + ", but the graph output '" + out.name +
                 "' has shape " + onnx::ShapeString(out.dims) + " (" + std::to_string(width) +
                 " values per patch)");
  }
}

bool IsTFeatShaped(const std::string& bytes, const std::string& path) {
  try {
    ParseTFeatOnnx(bytes, path);
    return true;
  } catch (const ModelError&) {
    return false;
  }
}

std::unique_ptr<PatchNetwork> CreateOpenCv(const std::string& bytes,
                                           const OnnxDescriptorOptions& o) {
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& e) {
    throw ModelError(
        DescribeProblem(o.model_path, "", std::string("OpenCV DNN cannot load it: ") + e.what()));
  }
  if (net.empty()) {
    throw ModelError(DescribeProblem(o.model_path, "", "OpenCV DNN loaded an empty network"));
  }
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // Once, at creation (process-wide; see CreateOpenCvTFeatNetwork).
  if (o.num_threads > 0 && cv::getNumThreads() != o.num_threads) cv::setNumThreads(o.num_threads);
  return std::make_unique<OpenCvPatchNetwork>(net, o);
}

// Scales each row of `rows` to unit length (rows of norm 0 stay 0).
void NormalizeRowsInPlace(cv::Mat* rows) {
  if (rows->rows > 0) tfeat_internal::NormalizeRows(rows->ptr<float>(), rows->rows, rows->cols);
}

class OnnxDescriptorComputer final : public DescriptorComputer {
 public:
  OnnxDescriptorComputer(std::unique_ptr<PatchNetwork> network, const OnnxDescriptorOptions& o,
                         bool network_normalizes)
      : network_(std::move(network)), options_(o), network_normalizes_(network_normalizes) {
    geometry_.size = o.patch_size;
    geometry_.support = o.patch_support;
    geometry_.rotate = o.rotate;
  }

  DescriptorType type() const override { return DescriptorType::kOnnx; }
  std::string Describe() const override {
    return "onnx " + std::to_string(options_.output_dims) + "-D " +
           std::to_string(options_.patch_size) + "x" + std::to_string(options_.patch_size) + " (" +
           options_.model_path + "), " + network_->Describe();
  }

  Descriptors Compute(const ImagePyramid& pyramid,
                      const std::vector<cv::KeyPoint>& keypoints) override {
    return FromInput(Prepare(CutPatches(pyramid, keypoints, geometry_)));
  }

  // Network input of N x P*P uint8 patches, as the options say.
  cv::Mat Prepare(const cv::Mat& patches) const {
    return options_.normalization == PatchNormalization::kPerPatch
               ? NormalizePatchesPerPatch(patches)
               : NormalizePatchesFixed(patches, options_.input_scale, options_.input_offset);
  }

  // Unpadded N x D outputs, unit rows when l2_normalize (or when the network normalises).
  cv::Mat RunNetwork(const cv::Mat& input) {
    cv::Mat out = network_->Run(input);
    if (options_.l2_normalize && !network_normalizes_) NormalizeRowsInPlace(&out);
    return out;
  }

  Descriptors FromInput(const cv::Mat& input) {
    const cv::Mat out = RunNetwork(input);
    Descriptors d;
    d.type = DescriptorType::kOnnx;
    if (out.cols == kFloatDescriptorDims) {
      d.data = out;
    } else {
      d.data = cv::Mat::zeros(out.rows, kFloatDescriptorDims, CV_32FC1);
      if (out.rows > 0) out.copyTo(d.data.colRange(0, out.cols));
    }
    return d;
  }

 private:
  std::unique_ptr<PatchNetwork> network_;
  OnnxDescriptorOptions options_;
  bool network_normalizes_;
  PatchGeometry geometry_;
};

// Fixed textured patches of the options' size (the forward check's input, uint8).
cv::Mat CheckPatches(const OnnxDescriptorOptions& o) {
  Random random(kCheckSeed);
  cv::Mat noise(96, 96, CV_8UC1);
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(0, 0), 1.5);
  cv::Mat patches(kOnnxCheckPatches, o.patch_size * o.patch_size, CV_8UC1);
  for (int i = 0; i < kOnnxCheckPatches; ++i) {
    // One draw per declarator, in the order GCC evaluated the former call's arguments (right to
    // left; clang goes left to right): several draws as arguments of one call made the check
    // patches depend on the compiler.
    const double angle = random.Uniform(0, 360), y = random.Uniform(30, 66),
                 x = random.Uniform(30, 66);
    CutPatchOfSize(image, x, y, angle, 32.0 / o.patch_size, o.patch_size, patches.ptr<uint8_t>(i));
  }
  return patches;
}

// One forward pass: the output width must be D (OpenCvPatchNetwork throws otherwise) and, when
// dfslam does not normalise, every row must already be of unit length.
void CheckForward(OnnxDescriptorComputer& computer, const OnnxDescriptorOptions& o) {
  const cv::Mat out = computer.RunNetwork(computer.Prepare(CheckPatches(o)));
  for (int i = 0; i < out.rows; ++i) {
    const double norm = cv::norm(out.row(i), cv::NORM_L2);
    if (!std::isfinite(norm)) {
      Mismatch(o.model_path, "", "the network returned non-finite values on the check patches");
    }
    if (!o.l2_normalize && !(std::abs(norm - 1.0) < kOnnxUnitNormTolerance)) {
      Mismatch(o.model_path, kOnnxL2NormalizeKey,
               "is 0, but the network's outputs are not of unit length (norm " + Num(norm) +
                   " on a check patch): set it to 1 so that dfslam normalises them");
    }
  }
}

}  // namespace

uint64_t ModelFileHash(const std::string& path) {
  std::string bytes;
  try {
    RequireFile(path, "descriptor model (ONNX)");
    bytes = ReadFileToString(path);
  } catch (const FileError& e) {
    throw ModelError(e.what());
  }
  uint64_t state = 0xCBF29CE484222325ull;
  for (unsigned char c : bytes) {
    state ^= c;
    state *= 0x100000001B3ull;
  }
  return state;
}

std::unique_ptr<DescriptorComputer> CreateOnnxDescriptor(const OnnxDescriptorOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("onnx descriptor options: " + why);
  std::string bytes;
  try {
    RequireFile(options.model_path, "descriptor model (ONNX)");
    bytes = ReadFileToString(options.model_path);
  } catch (const FileError& e) {
    throw ModelError(e.what());
  }
  CheckGraphShapes(onnx::ParseModel(bytes, options.model_path), options);
  std::unique_ptr<PatchNetwork> network;
  bool network_normalizes = false;
  if (options.executor == TFeatExecutor::kNative && options.patch_size == kPatchSize &&
      options.output_dims == kTFeatOutputs && IsTFeatShaped(bytes, options.model_path)) {
    TFeatOptions tfeat;
    tfeat.model_path = options.model_path;
    tfeat.executor = TFeatExecutor::kNative;
    tfeat.num_threads = options.num_threads;
    network = std::make_unique<TFeatPatchNetwork>(CreateTFeatNetwork(tfeat));
    network_normalizes = true;  // TFeat's executors return unit rows
  } else {
    if (options.executor == TFeatExecutor::kNative) {
      VLOG(1) << options.model_path
              << ": not of TFeat's shape, so the native executor does not apply; OpenCV DNN";
    }
    network = CreateOpenCv(bytes, options);
  }
  auto computer =
      std::make_unique<OnnxDescriptorComputer>(std::move(network), options, network_normalizes);
  CheckForward(*computer, options);
  return computer;
}

}  // namespace dfslam
