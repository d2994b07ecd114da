// The native TFeat kernels, written once over a vector type and included by each per-ISA file
// (tfeat_kernels_{scalar,avx2,avx512}.cc) inside its anonymous namespace and target pragma.
// Deliberately includes nothing: the including file brings its headers in BEFORE switching the
// target, so that no standard-library inline function is compiled for a wider ISA (that would
// break the one-binary-runs-everywhere rule through ODR merging).
//
// The including file defines, before including this header:
//   struct V { using R = <register type>; static constexpr int kWidth;
//              Zero, Load, Store, Set1, Fma(a, b, c) = a * b + c, Max, Add, Tanh };
//   constexpr int kConv1Ncv, kConv1Quads;   // conv1: vectors of channels x pooled outputs
//   constexpr int kConv2Ncv, kConv2Rows;    // conv2: vectors of channels x output pixels
//   constexpr int kFcNcv, kFcRows;          // fc: vectors of outputs x patches
//   constexpr int kChunk;                   // patches per RunChunk call
// Register blocking: each micro-kernel keeps (rows x vectors) accumulators in registers and
// loads, per reduction step, `vectors` weight registers and `rows` broadcast inputs.
//
// The algorithm (shapes fixed by TFeat):
//   conv1 + pool + tanh: for each pooled output (13 x 13) the four conv outputs of its 2x2
//     window are accumulated over the 49 taps; then max (pooling commutes with the monotonic
//     tanh and with the per-channel bias), + bias, tanh: only 169 x 32 tanh per patch.
//   conv2 + tanh: an implicit GEMM (no im2col) over k = (ky, kx, ci): in the HWC layout of
//     pool1 the 6 x 32 inputs of one kernel row are contiguous. k is split into 12 blocks of
//     96 (one half kernel row) so that a block's weights (96 x 64 floats = 24 KB) stay in L1
//     while all 64 output pixels use them; partial sums wait in a 64 x 64 buffer.
//   fc: a GEMM over the chunk, [n x 4096] x [4096 x 128], in blocks of fc_block outputs.

#include "feature/tfeat_kernels_static_count.h"

constexpr int kPool1Offsets[4] = {0, 1, kInputSide, kInputSide + 1};

template <int Q>
inline void Conv1Quads(const float* in, const PackedWeights& w, int q0, int c0, float* pool1) {
  using R = typename V::R;
  constexpr int NCV = kConv1Ncv;
  constexpr int W = V::kWidth;
  R acc[Q][4][NCV];
  int base[Q];
#pragma GCC unroll 16
  for (int q = 0; q < Q; ++q) {
    const int idx = q0 + q;
    base[q] = 2 * (idx / kPool1Side) * kInputSide + 2 * (idx % kPool1Side);
#pragma GCC unroll 16
    for (int p = 0; p < 4; ++p) {
#pragma GCC unroll 16
      for (int v = 0; v < NCV; ++v) acc[q][p][v] = V::Zero();
    }
  }
  const float* wp = w.conv1_w.get() + c0;
  for (int ky = 0; ky < 7; ++ky) {
    for (int kx = 0; kx < 7; ++kx, wp += kC1) {
      R wv[NCV];
#pragma GCC unroll 16
      for (int v = 0; v < NCV; ++v) wv[v] = V::Load(wp + v * W);
      const int off = ky * kInputSide + kx;
#pragma GCC unroll 16
      for (int q = 0; q < Q; ++q) {
#pragma GCC unroll 16
        for (int p = 0; p < 4; ++p) {
          const R b = V::Set1(in[base[q] + off + kPool1Offsets[p]]);
#pragma GCC unroll 16
          for (int v = 0; v < NCV; ++v) acc[q][p][v] = V::Fma(b, wv[v], acc[q][p][v]);
        }
      }
    }
  }
#pragma GCC unroll 16
  for (int q = 0; q < Q; ++q) {
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) {
      R m = V::Max(V::Max(acc[q][0][v], acc[q][1][v]), V::Max(acc[q][2][v], acc[q][3][v]));
      m = V::Add(m, V::Load(w.conv1_b.get() + c0 + v * W));
      V::Store(pool1 + (q0 + q) * kC1 + c0 + v * W, V::Tanh(m));
    }
  }
}

inline void Conv1PoolTanh(const float* in, const PackedWeights& w, float* pool1) {
  constexpr int Q = kConv1Quads;
  for (int c0 = 0; c0 < kC1; c0 += kConv1Ncv * V::kWidth) {
    int q = 0;
    for (; q + Q <= kPool1Pixels; q += Q) Conv1Quads<Q>(in, w, q, c0, pool1);
    ForStaticCount<Q - 1>(kPool1Pixels - q, [&](auto count) {
      Conv1Quads<decltype(count)::value>(in, w, q, c0, pool1);
    });
  }
}

#ifndef DFSLAM_TFEAT_CONV2_BLOCKS
#define DFSLAM_TFEAT_CONV2_BLOCKS 12
#endif
constexpr int kConv2Blocks = DFSLAM_TFEAT_CONV2_BLOCKS;
constexpr int kConv2BlockK = kConv2K / kConv2Blocks;  // 96
constexpr int kConv2BlocksPerRow = kConv2Blocks / 6;  // blocks per kernel row

// Rows output pixels [p0, p0 + Rows) x kConv2Ncv channel vectors from c0, over k-block `b`.
template <int Rows>
inline void Conv2Block(const float* pool1, const PackedWeights& w, int b, int p0, int c0,
                       float* partial, float* act) {
  using R = typename V::R;
  constexpr int NCV = kConv2Ncv;
  constexpr int W = V::kWidth;
  const bool first = b == 0;
  const bool last = b == kConv2Blocks - 1;
  const int in_off =
      (b / kConv2BlocksPerRow) * kPool1Side * kC1 + (b % kConv2BlocksPerRow) * kConv2BlockK;
  const float* src[Rows];
  R acc[Rows][NCV];
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
    const int pix = p0 + r;
    src[r] = pool1 + ((pix / kConv2Side) * kPool1Side + pix % kConv2Side) * kC1 + in_off;
    const float* init = first ? w.conv2_b.get() + c0 : partial + pix * kC2 + c0;
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) acc[r][v] = V::Load(init + v * W);
  }
  const float* wp = w.conv2_w.get() + b * kConv2BlockK * kC2 + c0;
  for (int j = 0; j < kConv2BlockK; ++j, wp += kC2) {
    R wv[NCV];
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) wv[v] = V::Load(wp + v * W);
#pragma GCC unroll 16
    for (int r = 0; r < Rows; ++r) {
      const R x = V::Set1(src[r][j]);
#pragma GCC unroll 16
      for (int v = 0; v < NCV; ++v) acc[r][v] = V::Fma(x, wv[v], acc[r][v]);
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
    float* dst = (last ? act : partial) + (p0 + r) * kC2 + c0;
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) V::Store(dst + v * W, last ? V::Tanh(acc[r][v]) : acc[r][v]);
  }
}

inline void Conv2Tanh(const float* pool1, const PackedWeights& w, float* partial, float* act) {
  constexpr int Rows = kConv2Rows;
  for (int b = 0; b < kConv2Blocks; ++b) {
    for (int c0 = 0; c0 < kC2; c0 += kConv2Ncv * V::kWidth) {
      int p = 0;
      for (; p + Rows <= kConv2Pixels; p += Rows)
        Conv2Block<Rows>(pool1, w, b, p, c0, partial, act);
      ForStaticCount<Rows - 1>(kConv2Pixels - p, [&](auto count) {
        Conv2Block<decltype(count)::value>(pool1, w, b, p, c0, partial, act);
      });
    }
  }
}

// Patches [r0, r0 + Rows) x output block `ob` (kFcNcv vectors).
template <int Rows>
inline void FcBlock(const float* act, const PackedWeights& w, int r0, int ob, float* out) {
  using R = typename V::R;
  constexpr int NCV = kFcNcv;
  constexpr int W = V::kWidth;
  constexpr int B = NCV * W;
  const float* src[Rows];
  R acc[Rows][NCV];
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
    src[r] = act + (r0 + r) * kFcIn;
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) acc[r][v] = V::Load(w.fc_b.get() + ob * B + v * W);
  }
  const float* wp = w.fc_w.get() + ob * kFcIn * B;
  for (int k = 0; k < kFcIn; ++k, wp += B) {
    R wv[NCV];
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) wv[v] = V::Load(wp + v * W);
#pragma GCC unroll 16
    for (int r = 0; r < Rows; ++r) {
      const R x = V::Set1(src[r][k]);
#pragma GCC unroll 16
      for (int v = 0; v < NCV; ++v) acc[r][v] = V::Fma(x, wv[v], acc[r][v]);
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < Rows; ++r) {
#pragma GCC unroll 16
    for (int v = 0; v < NCV; ++v) V::Store(out + (r0 + r) * kOut + ob * B + v * W, acc[r][v]);
  }
}

inline void FullyConnected(const float* act, int n, const PackedWeights& w, float* out) {
  constexpr int Rows = kFcRows;
  constexpr int B = kFcNcv * V::kWidth;
  for (int ob = 0; ob < kOut / B; ++ob) {
    int r = 0;
    for (; r + Rows <= n; r += Rows) FcBlock<Rows>(act, w, r, ob, out);
    ForStaticCount<Rows - 1>(
        n - r, [&](auto count) { FcBlock<decltype(count)::value>(act, w, r, ob, out); });
  }
}

size_t ScratchFloats(int chunk) {
  return static_cast<size_t>(kPool1Pixels) * kC1 + kConv2Pixels * kC2 +
         static_cast<size_t>(chunk) * kFcIn;
}

void RunChunk(const PackedWeights& w, const float* input, int n, float* output, float* scratch) {
  float* pool1 = scratch;
  float* partial = pool1 + kPool1Pixels * kC1;
  float* act = partial + kConv2Pixels * kC2;
  for (int i = 0; i < n; ++i) {
    Conv1PoolTanh(input + static_cast<size_t>(i) * kInputSide * kInputSide, w, pool1);
    Conv2Tanh(pool1, w, partial, act + static_cast<size_t>(i) * kFcIn);
  }
  FullyConnected(act, n, w, output);
}

static_assert(kC1 % (kConv1Ncv * V::kWidth) == 0, "conv1 channel blocking");
static_assert(kC2 % (kConv2Ncv * V::kWidth) == 0, "conv2 channel blocking");
static_assert(kOut % (kFcNcv * V::kWidth) == 0, "fc output blocking");
