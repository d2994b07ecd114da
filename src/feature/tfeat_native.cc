// The native TFeat executor: weight packing, CPU dispatch and threads over the batch. The
// arithmetic lives in the per-ISA kernels (tfeat_kernels_*.cc).
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <thread>
#include <vector>

#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "feature/tfeat_kernels.h"

namespace dfslam {
namespace tfeat_internal {

AlignedFloats AllocateAligned(size_t count) {
  const size_t bytes = std::max<size_t>(64, (count * sizeof(float) + 63) / 64 * 64);
  void* p = std::aligned_alloc(64, bytes);
  CHECK(p != nullptr) << "out of memory allocating " << bytes << " bytes";
  std::memset(p, 0, bytes);
  return AlignedFloats(static_cast<float*>(p));
}

void NormalizeRows(float* rows, int n, int dims) {
  for (int i = 0; i < n; ++i) {
    float* row = rows + static_cast<size_t>(i) * dims;
    double sum_sq = 0.0;
    for (int k = 0; k < dims; ++k) sum_sq += static_cast<double>(row[k]) * row[k];
    // An all-zero output (impossible for a trained model) stays zero instead of NaN.
    const float inv = sum_sq > 0.0 ? static_cast<float>(1.0 / std::sqrt(sum_sq)) : 0.0f;
    for (int k = 0; k < dims; ++k) row[k] *= inv;
  }
}

}  // namespace tfeat_internal

namespace {

using namespace tfeat_internal;  // NOLINT(build/namespaces): the private kernel interface

const KernelTable* KernelsFor(TFeatIsa isa) {
  switch (isa) {
    case TFeatIsa::kScalar:
      return ScalarKernels();
    case TFeatIsa::kAvx2:
      return Avx2Kernels();
    case TFeatIsa::kAvx512:
      return Avx512Kernels();
    case TFeatIsa::kAuto:
      break;
  }
  return nullptr;
}

bool CpuSupports(TFeatIsa isa) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  if (isa == TFeatIsa::kAvx512) return __builtin_cpu_supports("avx512f");
  if (isa == TFeatIsa::kAvx2) {
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }
#endif
  return isa == TFeatIsa::kScalar || isa == TFeatIsa::kAuto;
}

// The reduced-precision kernels exist for AVX-512 only and need one more CPU feature each.
const KernelTable* ReducedPrecisionKernels(TFeatPrecision precision) {
  return precision == TFeatPrecision::kBf16 ? Avx512Bf16Kernels() : Avx512Int8Kernels();
}

bool CpuSupports(TFeatPrecision precision) {
  if (precision == TFeatPrecision::kFp32) return true;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  // The file is compiled for AVX512BW + VNNI + BF16 (tfeat_kernels_lowp.cc says why this set).
  if (!CpuSupports(TFeatIsa::kAvx512) || !__builtin_cpu_supports("avx512bw") ||
      !__builtin_cpu_supports("avx512vnni")) {
    return false;
  }
  if (precision == TFeatPrecision::kBf16) return __builtin_cpu_supports("avx512bf16");
  if (precision == TFeatPrecision::kInt8) return true;
#endif
  return false;
}

PackedWeights Pack(const TFeatWeights& w, int fc_block, TFeatPrecision precision) {
  PackedWeights p;
  p.fc_block = fc_block;
  p.conv1_w = AllocateAligned(static_cast<size_t>(kConv1Taps) * kC1);
  for (int c = 0; c < kC1; ++c) {
    for (int k = 0; k < kConv1Taps; ++k)
      p.conv1_w[k * kC1 + c] = w.conv1_weight[c * kConv1Taps + k];
  }
  p.conv1_b = AllocateAligned(kC1);
  std::copy(w.conv1_bias.begin(), w.conv1_bias.end(), p.conv1_b.get());
  // conv2: ONNX [co][ci][ky][kx] -> [(ky*6 + kx)*32 + ci][co].
  p.conv2_w = AllocateAligned(static_cast<size_t>(kConv2K) * kC2);
  for (int co = 0; co < kC2; ++co) {
    for (int ci = 0; ci < kC1; ++ci) {
      for (int t = 0; t < 36; ++t) {
        p.conv2_w[(t * kC1 + ci) * kC2 + co] = w.conv2_weight[(co * kC1 + ci) * 36 + t];
      }
    }
  }
  p.conv2_b = AllocateAligned(kC2);
  std::copy(w.conv2_bias.begin(), w.conv2_bias.end(), p.conv2_b.get());
  // fc: ONNX [o][c*64 + pixel] -> blocks [o / B][pixel*64 + c][o % B].
  p.fc_w = AllocateAligned(static_cast<size_t>(kFcIn) * kOut);
  for (int o = 0; o < kOut; ++o) {
    for (int c = 0; c < kC2; ++c) {
      for (int pix = 0; pix < kConv2Pixels; ++pix) {
        const size_t q = static_cast<size_t>(pix) * kC2 + c;
        p.fc_w[(static_cast<size_t>(o / fc_block) * kFcIn + q) * fc_block + o % fc_block] =
            w.fc_weight[static_cast<size_t>(o) * kFcIn + static_cast<size_t>(c) * kConv2Pixels +
                        pix];
      }
    }
  }
  p.fc_b = AllocateAligned(kOut);
  std::copy(w.fc_bias.begin(), w.fc_bias.end(), p.fc_b.get());
  if (precision != TFeatPrecision::kFp32) PackReducedPrecision(precision, &p);
  return p;
}

void CheckWeightSizes(const TFeatWeights& w) {
  const bool ok =
      w.conv1_weight.size() == static_cast<size_t>(kConv1Taps) * kC1 &&
      w.conv1_bias.size() == kC1 && w.conv2_weight.size() == static_cast<size_t>(kConv2K) * kC2 &&
      w.conv2_bias.size() == kC2 && w.fc_weight.size() == static_cast<size_t>(kFcIn) * kOut &&
      w.fc_bias.size() == kOut;
  if (!ok) {
    throw ModelError(DescribeProblem(w.source, "", "TFeat weight arrays have the wrong sizes"));
  }
}

int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

class NativeTFeatNetwork final : public TFeatNetwork {
 public:
  NativeTFeatNetwork(const TFeatWeights& weights, const KernelTable* kernels, int num_threads)
      : kernels_(kernels),
        weights_(Pack(weights, kernels->fc_block, kernels->precision)),
        num_threads_(num_threads),
        scratch_floats_(kernels->scratch_floats(kernels->max_chunk)) {
    for (int t = 0; t < num_threads_; ++t) scratch_.push_back(AllocateAligned(scratch_floats_));
  }

  void Run(const float* input, int n, float* output) override {
    if (n <= 0) return;
    const int threads = std::min(num_threads_, n);
    const int chunk = std::min(kernels_->max_chunk, (n + threads - 1) / threads);
    const int num_chunks = (n + chunk - 1) / chunk;
    std::atomic<int> next{0};
    auto work = [&](int t) {
      for (int c = next++; c < num_chunks; c = next++) {
        const int begin = c * chunk;
        const int count = std::min(chunk, n - begin);
        float* out = output + static_cast<size_t>(begin) * kOut;
        kernels_->run_chunk(weights_, input + static_cast<size_t>(begin) * kInputSide * kInputSide,
                            count, out, scratch_[t].get());
        NormalizeRows(out, count, kOut);
      }
    };
    std::vector<std::thread> workers;
    const int used = std::min(threads, num_chunks);
    for (int t = 1; t < used; ++t) workers.emplace_back(work, t);
    work(0);
    for (std::thread& w : workers) w.join();
  }

  TFeatExecutor executor() const override { return TFeatExecutor::kNative; }
  TFeatPrecision precision() const override { return kernels_->precision; }
  std::string Describe() const override {
    return std::string("native ") + kernels_->name + " " + TFeatPrecisionName(kernels_->precision) +
           ", " + std::to_string(num_threads_) + (num_threads_ == 1 ? " thread" : " threads");
  }

 private:
  const KernelTable* kernels_;
  PackedWeights weights_;
  int num_threads_;
  size_t scratch_floats_;
  std::vector<AlignedFloats> scratch_;  // one per worker thread
};

}  // namespace

const char* TFeatIsaName(TFeatIsa isa) {
  switch (isa) {
    case TFeatIsa::kAuto:
      return "auto";
    case TFeatIsa::kScalar:
      return "scalar";
    case TFeatIsa::kAvx2:
      return "avx2";
    case TFeatIsa::kAvx512:
      return "avx512";
  }
  return "?";
}

bool TFeatIsaSupported(TFeatIsa isa) {
  if (isa == TFeatIsa::kAuto) return true;
  return KernelsFor(isa) != nullptr && CpuSupports(isa);
}

TFeatIsa BestTFeatIsa() {
  for (TFeatIsa isa : {TFeatIsa::kAvx512, TFeatIsa::kAvx2}) {
    if (TFeatIsaSupported(isa)) return isa;
  }
  return TFeatIsa::kScalar;
}

const char* TFeatPrecisionName(TFeatPrecision precision) {
  switch (precision) {
    case TFeatPrecision::kAuto:
      return "auto";
    case TFeatPrecision::kFp32:
      return "fp32";
    case TFeatPrecision::kBf16:
      return "bf16";
    case TFeatPrecision::kInt8:
      return "int8";
  }
  return "?";
}

std::optional<TFeatPrecision> ParseTFeatPrecision(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (TFeatPrecision p : {TFeatPrecision::kAuto, TFeatPrecision::kFp32, TFeatPrecision::kBf16,
                           TFeatPrecision::kInt8}) {
    if (lower == TFeatPrecisionName(p)) return p;
  }
  return std::nullopt;
}

bool TFeatPrecisionSupported(TFeatPrecision precision) {
  if (precision == TFeatPrecision::kAuto || precision == TFeatPrecision::kFp32) return true;
  return ReducedPrecisionKernels(precision) != nullptr && CpuSupports(precision);
}

std::string TFeatPrecisionRequirement(TFeatPrecision precision) {
  switch (precision) {
    case TFeatPrecision::kBf16:
      return "AVX-512F, AVX512BW, AVX512_VNNI and AVX512_BF16 (vdpbf16ps)";
    case TFeatPrecision::kInt8:
      return "AVX-512F, AVX512BW and AVX512_VNNI (vpdpbusd)";
    default:
      return "nothing";
  }
}

bool NativeTFeatOptions::Check(std::string* why) const {
  if (num_threads < 0) {
    if (why) *why = "num_threads must be >= 0 (0: all cores), got " + std::to_string(num_threads);
    return false;
  }
  if (!TFeatIsaSupported(isa)) {
    if (why)
      *why = std::string("this CPU or build cannot run the ") + TFeatIsaName(isa) + " kernels";
    return false;
  }
  if (precision == TFeatPrecision::kAuto) {
    if (why) *why = "precision must be fp32, bf16 or int8 (CreateTFeatNetwork resolves auto)";
    return false;
  }
  if (precision != TFeatPrecision::kFp32) {
    if (isa != TFeatIsa::kAuto && isa != TFeatIsa::kAvx512) {
      if (why) *why = std::string(TFeatPrecisionName(precision)) + " kernels exist for avx512 only";
      return false;
    }
    if (!TFeatPrecisionSupported(precision)) {
      if (why) {
        *why = std::string("this CPU or build cannot run the ") + TFeatPrecisionName(precision) +
               " kernels (they need " + TFeatPrecisionRequirement(precision) + ")";
      }
      return false;
    }
  }
  return true;
}

std::unique_ptr<TFeatNetwork> CreateNativeTFeatNetwork(const TFeatWeights& weights,
                                                       const NativeTFeatOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("NativeTFeatOptions: " + why);
  CheckWeightSizes(weights);
  const TFeatIsa isa = options.isa == TFeatIsa::kAuto ? BestTFeatIsa() : options.isa;
  const KernelTable* kernels = options.precision == TFeatPrecision::kFp32
                                   ? KernelsFor(isa)
                                   : ReducedPrecisionKernels(options.precision);
  return std::make_unique<NativeTFeatNetwork>(weights, kernels,
                                              ResolveThreads(options.num_threads));
}

}  // namespace dfslam
