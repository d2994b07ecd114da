// Portable kernels of the native TFeat executor (see tfeat_kernels_impl.h): the same blocking
// with a one-float "vector", for CPUs without AVX2. Correct everywhere, not fast.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "feature/tfeat_kernels.h"

namespace dfslam::tfeat_internal {
namespace {

struct V {
  using R = float;
  static constexpr int kWidth = 1;
  static R Zero() { return 0.0f; }
  static R Load(const float* p) { return *p; }
  static void Store(float* p, R v) { *p = v; }
  static R Set1(float f) { return f; }
  static R Fma(R a, R b, R c) { return a * b + c; }
  static R Max(R a, R b) { return std::max(a, b); }
  static R Add(R a, R b) { return a + b; }
  static R Tanh(R x) { return std::tanh(x); }
};

constexpr int kConv1Ncv = 8;
constexpr int kConv1Quads = 1;
constexpr int kConv2Ncv = 8;
constexpr int kConv2Rows = 2;
constexpr int kFcNcv = 8;
constexpr int kFcRows = 2;
constexpr int kChunk = 32;

#include "feature/tfeat_kernels_impl.h"

}  // namespace

const KernelTable* ScalarKernels() {
  static constexpr KernelTable kTable = {"scalar", TFeatPrecision::kFp32, kFcNcv * V::kWidth,
                                         kChunk,   &ScratchFloats,        &RunChunk};
  return &kTable;
}

}  // namespace dfslam::tfeat_internal
