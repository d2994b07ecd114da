// TFeat weights read from an ONNX file, with the checks that the file really holds TFeat.
//
// The architecture (Balntas et al., BMVC 2016) that dfslam runs:
//   input N x 1 x 32 x 32 (patch.h's normalised patch)
//   conv1 7x7, 1 -> 32 channels (26 x 26), tanh, max-pool 2x2 stride 2 (13 x 13)
//   conv2 6x6, 32 -> 64 channels (8 x 8), tanh
//   flatten (4096, channel-major as in NCHW), fully connected 4096 -> 128
// The unit-length L2 normalisation of the 128 outputs is done by dfslam; a graph may already
// contain one (torch.nn.functional.normalize exports as ReduceL2/Clip/Expand/Div), which is
// accepted and makes no difference.
//
// What is accepted, checked at load time (otherwise ModelError naming the file and the problem):
//   - exactly one graph input that is not an initializer, float, shape [N, 1, 32, 32] with N
//     symbolic or any value; exactly one graph output, shape [N, 128] (or [N, ?]: torch leaves
//     the dimension unknown after F.normalize; the fc weights then fix it at 128);
//   - nodes, in order and ignoring Identity/Constant/Flatten/Reshape/Dropout: Conv, Tanh,
//     MaxPool, Conv, Tanh, then Gemm or MatMul + Add, then optionally the normalisation tail;
//     Conv with stride 1, no padding, dilation 1, group 1; MaxPool 2x2 stride 2, no padding;
//   - float initializers of shapes [32,1,7,7], [32], [64,32,6,6], [64], [128,4096] (Gemm with
//     transB = 1) or [4096,128] (MatMul, Gemm with transB = 0), and [128], used by those nodes.
#ifndef DFSLAM_FEATURE_TFEAT_MODEL_H_
#define DFSLAM_FEATURE_TFEAT_MODEL_H_

#include <string>
#include <vector>

namespace dfslam {

constexpr int kTFeatConv1Channels = 32;
constexpr int kTFeatConv1Kernel = 7;
constexpr int kTFeatConv2Channels = 64;
constexpr int kTFeatConv2Kernel = 6;
constexpr int kTFeatFcInputs = 4096;  // 64 x 8 x 8
constexpr int kTFeatOutputs = 128;

// Plain weight arrays in ONNX/PyTorch order.
struct TFeatWeights {
  std::string source;               // the file they came from (for messages)
  std::vector<float> conv1_weight;  // [32][1][7][7]
  std::vector<float> conv1_bias;    // [32]
  std::vector<float> conv2_weight;  // [64][32][6][6]
  std::vector<float> conv2_bias;    // [64]
  std::vector<float> fc_weight;     // [128][4096]: output x input, input index c*64 + y*8 + x
  std::vector<float> fc_bias;       // [128]
};

// Reads and checks an ONNX file. Throws ModelError (missing, unreadable, truncated, malformed,
// or not TFeat as described above) with the path and what is wrong.
TFeatWeights LoadTFeatOnnx(const std::string& path);

// Same for the bytes of a file; `path` only names it in messages.
TFeatWeights ParseTFeatOnnx(const std::string& bytes, const std::string& path);

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_TFEAT_MODEL_H_
