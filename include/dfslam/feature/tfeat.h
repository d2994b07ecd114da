// TFeat descriptors: 32x32 patch (patch.h) -> small CNN (tfeat_model.h) -> 128-D unit vector.
//
// Two executors run the same network on a batch of normalised patches:
//   - OpenCV DNN (cv::dnn::readNetFromONNX, CPU): the reference;
//   - native: batched kernels written for TFeat's fixed shapes (direct convolution with pooling
//     and tanh fused, the fully connected layer as a GEMM over the batch), with runtime CPU
//     dispatch between AVX-512, AVX2+FMA and a scalar fallback, threads over the batch.
// CreateTFeatNetwork() builds the native executor checked against OpenCV DNN on deterministic
// patches at load time (max abs difference < kTFeatSelfCheckTolerance), falling back to OpenCV
// DNN with a LOG(WARNING) when they disagree.
//
// The native executor also runs in reduced precision (TFeatPrecision, AVX-512 only): bf16 conv2
// and fc (conv1 fp32), or int8 throughout. A reduced-precision network is checked against fp32
// at load time on a fixed set of query / database patches (TFeatPrecisionCheckInput): the
// nearest database patch of at least kTFeatMinNnAgreement of the queries must be the same, and
// every query-database distance must differ from fp32's by less than
// TFeatMaxDistanceDifference(precision). A precision that fails, or that this CPU cannot run,
// falls back to fp32 with a LOG(WARNING) when it was asked for by name; kAuto tries int8, then
// bf16, then takes fp32.
//
// Both executors return rows of unit L2 norm. A network object is not thread-safe: use one per
// thread (each frame's batch is already spread over num_threads workers).
#ifndef DFSLAM_FEATURE_TFEAT_H_
#define DFSLAM_FEATURE_TFEAT_H_

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/feature/descriptor_computer.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/feature/tfeat_model.h"

namespace dfslam {

// Instruction set of the native executor's kernels.
enum class TFeatIsa {
  kAuto,    // the best one this CPU supports
  kScalar,  // portable C++ (any CPU)
  kAvx2,    // AVX2 + FMA (x86-64, 256-bit)
  kAvx512,  // AVX-512F (x86-64, 512-bit)
};

// "auto", "scalar", "avx2", "avx512".
const char* TFeatIsaName(TFeatIsa isa);
// Whether this binary has the kernels and this CPU (and OS) can run them. kAuto: always true.
bool TFeatIsaSupported(TFeatIsa isa);
// The best supported ISA (never kAuto).
TFeatIsa BestTFeatIsa();

// "auto", "fp32", "bf16", "int8"; Parse takes those names (any case), nullopt otherwise.
const char* TFeatPrecisionName(TFeatPrecision precision);
std::optional<TFeatPrecision> ParseTFeatPrecision(const std::string& name);
// The CPU features a precision's kernels need, in words.
std::string TFeatPrecisionRequirement(TFeatPrecision precision);
// Whether this binary has the kernels and this CPU can run them (kAuto, kFp32: always true).
bool TFeatPrecisionSupported(TFeatPrecision precision);

// A loaded network.
class TFeatNetwork {
 public:
  virtual ~TFeatNetwork() = default;
  // input: n x kPatchPixels floats (NormalizePatches' rows, contiguous);
  // output: n x kTFeatOutputs floats, each row of unit L2 norm. n = 0 is allowed.
  virtual void Run(const float* input, int n, float* output) = 0;
  virtual TFeatExecutor executor() const = 0;
  virtual TFeatPrecision precision() const { return TFeatPrecision::kFp32; }
  // E.g. "opencv-dnn, 2 threads" or "native avx512 int8, 2 threads".
  virtual std::string Describe() const = 0;
};

// input: N x kPatchPixels CV_32FC1 (continuous) -> N x kTFeatOutputs CV_32FC1, unit rows.
cv::Mat RunTFeat(TFeatNetwork& network, const cv::Mat& input);

// The OpenCV DNN executor. num_threads > 0 is passed to cv::setNumThreads (a process-wide
// OpenCV setting) once, when the network is created (not per batch: changing it while another
// thread runs OpenCV is unsafe); 0 leaves OpenCV's setting alone (all cores by default).
// Throws ModelError if the file is missing or is not a TFeat model (tfeat_model.h's checks),
// or if OpenCV cannot load it.
std::unique_ptr<TFeatNetwork> CreateOpenCvTFeatNetwork(const std::string& model_path,
                                                       int num_threads);

struct NativeTFeatOptions {
  TFeatIsa isa = TFeatIsa::kAuto;  // kernels to use; must be supported by this CPU
  // fp32, bf16 or int8 (not kAuto); bf16 and int8 need isa kAuto or kAvx512 and CPU support.
  TFeatPrecision precision = TFeatPrecision::kFp32;
  int num_threads = 0;             // worker threads over the batch; 0: all cores
  bool Check(std::string* why) const;
};

// The native executor, unchecked. Throws InvalidArgument for unsupported options.
std::unique_ptr<TFeatNetwork> CreateNativeTFeatNetwork(const TFeatWeights& weights,
                                                       const NativeTFeatOptions& options);

// Result of comparing the native executor with OpenCV DNN.
constexpr double kTFeatSelfCheckTolerance = 1e-4;
constexpr int kTFeatSelfCheckPatches = 16;

// Result of comparing a reduced-precision network with the fp32 one.
constexpr double kTFeatMinNnAgreement = 0.99;
constexpr int kTFeatPrecisionCheckPatches = 256;  // queries, and as many database patches
// The bound on |d - d_fp32| over all query-database L2 distances (bf16: 0.02, int8: 0.05;
// measured on the shipped model: docs/features.md).
double TFeatMaxDistanceDifference(TFeatPrecision precision);
struct TFeatPrecisionCheck {
  TFeatPrecision precision = TFeatPrecision::kFp32;
  bool passed = false;
  std::string problem;                   // why it did not pass (unsupported, or the numbers)
  int num_queries = 0;                   // 0 when it did not run (unsupported)
  double nn_agreement = 0.0;             // fraction of queries with the same nearest database patch
  double max_distance_difference = 0.0;  // over all query-database pairs
};

struct TFeatSelfCheck {
  bool ran = false;           // false when the OpenCV executor was requested directly
  bool passed = false;        // max_abs_diff < kTFeatSelfCheckTolerance
  double max_abs_diff = 0.0;  // over all outputs of all self-check patches
  int num_patches = 0;
  // Precision: what the options asked for, what the returned network runs, the reduced
  // precisions tried (in order), and a warning when a precision asked for by name was not used.
  TFeatPrecision requested = TFeatPrecision::kFp32;
  TFeatPrecision used = TFeatPrecision::kFp32;
  std::vector<TFeatPrecisionCheck> precision_checks;
  std::string warning;
};

// Deterministic normalised patches for the precision check: `database` (N x 1024) and
// `queries`, each query the same place of the same texture as its database patch, slightly
// shifted, turned and scaled (N = kTFeatPrecisionCheckPatches).
void TFeatPrecisionCheckInput(cv::Mat* database, cv::Mat* queries);
// Compares `candidate` with `reference` (fp32) on TFeatPrecisionCheckInput() by the criterion
// above for `candidate->precision()`.
TFeatPrecisionCheck CheckTFeatPrecision(TFeatNetwork& candidate, TFeatNetwork& reference);

// kTFeatSelfCheckPatches deterministic, textured normalised patches (N x 1024 CV_32FC1).
cv::Mat TFeatSelfCheckInput();
// Largest |a - b| over all outputs of the two networks on `input` (N x 1024 CV_32FC1).
double MaxAbsDifference(TFeatNetwork& a, TFeatNetwork& b, const cv::Mat& input);

// The check and fallback of CreateTFeatNetwork on given networks: `candidate` if it agrees with
// `reference` on TFeatSelfCheckInput(), else `reference` with a LOG(WARNING) naming
// `model_path`. `check`, if given, receives the result.
std::unique_ptr<TFeatNetwork> SelectCheckedTFeatNetwork(std::unique_ptr<TFeatNetwork> candidate,
                                                        std::unique_ptr<TFeatNetwork> reference,
                                                        const std::string& model_path,
                                                        TFeatSelfCheck* check);

// The executor that `options` asks for. For kNative: the native executor with `isa`, checked
// against OpenCV DNN (falls back to it with LOG(WARNING) when the check fails; `check`, if
// given, receives the result), in options.precision checked against fp32 as described at the
// top (falls back to fp32, with LOG(WARNING) and check->warning when the precision was asked for
// by name). Throws ModelError for a bad model, SettingsError for bad options.
std::unique_ptr<TFeatNetwork> CreateTFeatNetwork(const TFeatOptions& options,
                                                 TFeatIsa isa = TFeatIsa::kAuto,
                                                 TFeatSelfCheck* check = nullptr);

// The TFeat DescriptorComputer: cuts a patch per keypoint (CutPatches), runs one batched
// forward pass and returns Descriptors{kTFeat, N x 128 CV_32FC1, unit rows}. Throws ModelError
// or SettingsError at creation, like CreateTFeatNetwork.
std::unique_ptr<DescriptorComputer> CreateTFeatDescriptor(const TFeatOptions& options);

// Same, around an existing network (e.g. one whose ISA was forced).
std::unique_ptr<DescriptorComputer> CreateTFeatDescriptor(std::unique_ptr<TFeatNetwork> network);

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_TFEAT_H_
