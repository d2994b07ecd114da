// Weight packing of the reduced-precision TFeat kernels (layouts in tfeat_kernels.h): bf16
// rounding and the int8 quantisation, both re-derived from the fp32 weights at load time by
// plain C++, so that one model gives bit-identical packed weights on every machine.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "dfslam/util/logging.h"
#include "feature/tfeat_kernels.h"

namespace dfslam::tfeat_internal {
namespace {

constexpr float kActivationScale = 1.0f / 127.0f;  // tanh outputs in [-1, 1] -> [-127, 127]
constexpr int kZeroPoint = 128;                    // uint8 activation = round(127 x) + 128

uint32_t FloatBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof(u));
  return u;
}

// One layer's reduced-precision weights: `weight(k, o)` for k < k_count, o < outputs, packed so
// that word `index(kg, o)` holds the group kg of output o.
struct LayerView {
  int k_count;
  int outputs;
  const float* bias;
  float activation_scale;  // folded into scale (1 for conv1, whose input scale is per patch)
};

template <class Weight, class Index>
void PackLayer(TFeatPrecision precision, const LayerView& layer, Weight weight, Index index,
               uint32_t* packed, uint32_t* acc0, float* scale) {
  const int group = precision == TFeatPrecision::kBf16 ? 2 : 4;
  for (int o = 0; o < layer.outputs; ++o) {
    if (precision == TFeatPrecision::kBf16) {
      for (int k = 0; k < layer.k_count; k += 2) {
        packed[index(k / 2, o)] = static_cast<uint32_t>(FloatToBf16(weight(k, o))) |
                                  static_cast<uint32_t>(FloatToBf16(weight(k + 1, o))) << 16;
      }
      acc0[o] = FloatBits(layer.bias[o]);
      scale[o] = 1.0f;
      continue;
    }
    float max_abs = 0.0f;
    for (int k = 0; k < layer.k_count; ++k) max_abs = std::max(max_abs, std::abs(weight(k, o)));
    const float weight_scale = max_abs > 0.0f ? max_abs / 127.0f : 1.0f;
    int32_t sum = 0;
    for (int kg = 0; kg < layer.k_count / group; ++kg) {
      uint32_t word = 0;
      for (int i = 0; i < group; ++i) {
        const long q = std::lround(weight(kg * group + i, o) / weight_scale);
        const int8_t q8 = static_cast<int8_t>(std::clamp<long>(q, -127, 127));
        sum += q8;
        word |= static_cast<uint32_t>(static_cast<uint8_t>(q8)) << (8 * i);
      }
      packed[index(kg, o)] = word;
    }
    const int32_t start = -kZeroPoint * sum;
    std::memcpy(&acc0[o], &start, sizeof(start));
    scale[o] = layer.activation_scale * weight_scale;
  }
}

}  // namespace

std::unique_ptr<uint32_t[], AlignedFree> AllocateAlignedWords(size_t count) {
  static_assert(sizeof(uint32_t) == sizeof(float), "words and floats share the allocator");
  return std::unique_ptr<uint32_t[], AlignedFree>(
      reinterpret_cast<uint32_t*>(AllocateAligned(count).release()));
}

uint16_t FloatToBf16(float f) {
  const uint32_t u = FloatBits(f);
  return static_cast<uint16_t>((u + 0x7FFFu + ((u >> 16) & 1u)) >> 16);
}

void PackReducedPrecision(TFeatPrecision precision, PackedWeights* p) {
  CHECK(precision == TFeatPrecision::kBf16 || precision == TFeatPrecision::kInt8);
  CHECK(p->fc_block > 0 && p->conv2_w && p->fc_w);
  p->precision = precision;
  const int group = precision == TFeatPrecision::kBf16 ? 2 : 4;
  const int block = p->fc_block;

  p->conv2_q = AllocateAlignedWords(static_cast<size_t>(kConv2K) / group * kC2);
  p->conv2_acc0 = AllocateAlignedWords(kC2);
  p->conv2_scale = AllocateAligned(kC2);
  const float* conv2 = p->conv2_w.get();  // [k][64]
  PackLayer(
      precision, LayerView{kConv2K, kC2, p->conv2_b.get(), kActivationScale},
      [conv2](int k, int o) { return conv2[static_cast<size_t>(k) * kC2 + o]; },
      [](int kg, int o) { return static_cast<size_t>(kg) * kC2 + o; }, p->conv2_q.get(),
      p->conv2_acc0.get(), p->conv2_scale.get());

  p->fc_q = AllocateAlignedWords(static_cast<size_t>(kFcIn) / group * kOut);
  p->fc_acc0 = AllocateAlignedWords(kOut);
  p->fc_scale = AllocateAligned(kOut);
  const float* fc = p->fc_w.get();  // [o / B][q][o % B]
  const size_t groups = static_cast<size_t>(kFcIn) / group;
  PackLayer(
      precision, LayerView{kFcIn, kOut, p->fc_b.get(), kActivationScale},
      [fc, block](int k, int o) {
        return fc[(static_cast<size_t>(o / block) * kFcIn + k) * block + o % block];
      },
      [block, groups](int kg, int o) {
        return (static_cast<size_t>(o / block) * groups + kg) * block + o % block;
      },
      p->fc_q.get(), p->fc_acc0.get(), p->fc_scale.get());

  if (precision != TFeatPrecision::kInt8) return;
  // conv1 (int8 only): k = ky * 8 + kx over kernel rows padded to 8 taps (tap 7 is zero).
  p->conv1_q = AllocateAlignedWords(static_cast<size_t>(7 * 2) * kC1);
  p->conv1_acc0 = AllocateAlignedWords(kC1);
  p->conv1_scale = AllocateAligned(kC1);
  const float* conv1 = p->conv1_w.get();  // [ky * 7 + kx][32]
  PackLayer(
      precision, LayerView{7 * 8, kC1, p->conv1_b.get(), 1.0f},
      [conv1](int k, int o) {
        return k % 8 == 7 ? 0.0f : conv1[static_cast<size_t>(k / 8 * 7 + k % 8) * kC1 + o];
      },
      [](int kg, int o) { return static_cast<size_t>(kg) * kC1 + o; }, p->conv1_q.get(),
      p->conv1_acc0.get(), p->conv1_scale.get());
}

}  // namespace dfslam::tfeat_internal
