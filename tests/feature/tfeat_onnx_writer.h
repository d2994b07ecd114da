// Test helper: writes TFeat-like ONNX models from bytes (a tiny protobuf encoder), so that the
// TFeat tests can make well-formed, subtly wrong and badly wrong models without committing them.
#ifndef DFSLAM_TESTS_FEATURE_TFEAT_ONNX_WRITER_H_
#define DFSLAM_TESTS_FEATURE_TFEAT_ONNX_WRITER_H_

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "dfslam/feature/tfeat_model.h"
#include "dfslam/util/random.h"

namespace dfslam::testing {

// TFeat weights uniform in +-scale / sqrt(fan_in) (PyTorch's default init when scale = 1).
inline TFeatWeights RandomTFeatWeights(uint64_t seed, double scale = 1.0) {
  Random random(seed);
  auto fill = [&](size_t n, double fan_in) {
    std::vector<float> v(n);
    const double bound = scale / std::sqrt(fan_in);
    for (float& x : v) x = static_cast<float>(random.Uniform(-bound, bound));
    return v;
  };
  TFeatWeights w;
  w.source = "random";
  w.conv1_weight = fill(32 * 49, 49);
  w.conv1_bias = fill(32, 49);
  w.conv2_weight = fill(64 * 32 * 36, 1152);
  w.conv2_bias = fill(64, 1152);
  w.fc_weight = fill(128 * 4096, 4096);
  w.fc_bias = fill(128, 4096);
  return w;
}

struct TestModelSpec {
  TFeatWeights weights;
  std::vector<int64_t> input_dims = {-1, 1, 32, 32};  // -1: symbolic "batch"
  std::vector<int64_t> output_dims = {-1, 128};
  std::string activation = "Tanh";
  bool float_data = false;  // store weights in float_data instead of raw_data
  bool matmul_add = false;  // MatMul + Add instead of Gemm (fc weight stored [4096][128])
  bool fc_shape_128_by_4096_for_matmul = false;  // a deliberately wrong fc weight shape
  bool l2_tail = false;  // end with F.normalize's export: ReduceL2, Clip, Shape, Expand, Div
  std::string tail_op;   // if set: one extra op of this type after the fc layer
};

class ProtoWriter {
 public:
  void Varint(int field, uint64_t v) {
    Tag(field, 0);
    Raw(v);
  }
  void Bytes(int field, const std::string& bytes) {
    Tag(field, 2);
    Raw(bytes.size());
    out_ += bytes;
  }
  void Fixed32(int field, float f) {
    Tag(field, 5);
    char b[4];
    std::memcpy(b, &f, 4);
    out_.append(b, 4);
  }
  const std::string& str() const { return out_; }

 private:
  void Tag(int field, int wire) { Raw(static_cast<uint64_t>(field) << 3 | wire); }
  void Raw(uint64_t v) {
    while (v >= 0x80) {
      out_.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    out_.push_back(static_cast<char>(v));
  }
  std::string out_;
};

inline std::string IntsAttribute(const std::string& name, const std::vector<int64_t>& ints) {
  ProtoWriter a;
  a.Bytes(1, name);
  for (int64_t i : ints) a.Varint(8, static_cast<uint64_t>(i));
  a.Varint(20, 7);  // AttributeType.INTS
  return a.str();
}

inline std::string IntAttribute(const std::string& name, int64_t i) {
  ProtoWriter a;
  a.Bytes(1, name);
  a.Varint(3, static_cast<uint64_t>(i));
  a.Varint(20, 2);  // AttributeType.INT
  return a.str();
}

inline std::string NodeProto(const std::string& op, const std::vector<std::string>& inputs,
                             const std::string& output,
                             const std::vector<std::string>& attributes = {}) {
  ProtoWriter n;
  for (const std::string& in : inputs) n.Bytes(1, in);
  n.Bytes(2, output);
  n.Bytes(3, op + "_" + output);
  n.Bytes(4, op);
  for (const std::string& a : attributes) n.Bytes(5, a);
  return n.str();
}

inline std::string TensorProto(const std::string& name, const std::vector<int64_t>& dims,
                               const std::vector<float>& data, bool float_data) {
  ProtoWriter t;
  for (int64_t d : dims) t.Varint(1, static_cast<uint64_t>(d));
  t.Varint(2, 1);  // FLOAT
  t.Bytes(8, name);
  std::string bytes(data.size() * 4, '\0');
  std::memcpy(bytes.data(), data.data(), bytes.size());
  t.Bytes(float_data ? 4 : 9, bytes);  // float_data is [packed = true]
  return t.str();
}

inline std::string ValueInfoProto(const std::string& name, const std::vector<int64_t>& dims) {
  ProtoWriter shape;
  for (int64_t d : dims) {
    ProtoWriter dim;
    if (d < 0) {
      dim.Bytes(2, "batch");
    } else {
      dim.Varint(1, static_cast<uint64_t>(d));
    }
    shape.Bytes(1, dim.str());
  }
  ProtoWriter tensor;
  tensor.Varint(1, 1);  // FLOAT
  tensor.Bytes(2, shape.str());
  ProtoWriter type;
  type.Bytes(1, tensor.str());
  ProtoWriter v;
  v.Bytes(1, name);
  v.Bytes(2, type.str());
  return v.str();
}

// A serialised ModelProto for `spec`.
inline std::string WriteTFeatOnnx(const TestModelSpec& spec) {
  const TFeatWeights& w = spec.weights;
  ProtoWriter g;
  const std::vector<std::string> conv_attrs1 = {
      IntsAttribute("kernel_shape", {7, 7}), IntsAttribute("strides", {1, 1}),
      IntsAttribute("pads", {0, 0, 0, 0}), IntsAttribute("dilations", {1, 1}),
      IntAttribute("group", 1)};
  const std::vector<std::string> conv_attrs2 = {IntsAttribute("kernel_shape", {6, 6}),
                                                IntsAttribute("strides", {1, 1})};
  g.Bytes(1, NodeProto("Conv", {"patches", "c1.w", "c1.b"}, "x1", conv_attrs1));
  g.Bytes(1, NodeProto(spec.activation, {"x1"}, "x2"));
  g.Bytes(1, NodeProto("MaxPool", {"x2"}, "x3",
                       {IntsAttribute("kernel_shape", {2, 2}), IntsAttribute("strides", {2, 2})}));
  g.Bytes(1, NodeProto("Conv", {"x3", "c2.w", "c2.b"}, "x4", conv_attrs2));
  g.Bytes(1, NodeProto(spec.activation, {"x4"}, "x5"));
  g.Bytes(1, NodeProto("Flatten", {"x5"}, "x6", {IntAttribute("axis", 1)}));
  // The fc layer writes `fc_out`; an optional tail turns it into "descriptors".
  const bool has_tail = spec.l2_tail || !spec.tail_op.empty();
  const std::string fc_out = has_tail ? "fc_out" : "descriptors";
  std::vector<float> fc = w.fc_weight;
  std::vector<int64_t> fc_dims = {128, 4096};
  if (spec.matmul_add) {
    g.Bytes(1, NodeProto("MatMul", {"x6", "fc.w"}, "x7"));
    g.Bytes(1, NodeProto("Add", {"x7", "fc.b"}, fc_out));
    if (!spec.fc_shape_128_by_4096_for_matmul) {
      fc_dims = {4096, 128};
      for (int o = 0; o < 128; ++o) {
        for (int i = 0; i < 4096; ++i) fc[i * 128 + o] = w.fc_weight[o * 4096 + i];
      }
    }
  } else {
    g.Bytes(1, NodeProto("Gemm", {"x6", "fc.w", "fc.b"}, fc_out, {IntAttribute("transB", 1)}));
  }
  if (spec.l2_tail) {
    ProtoWriter eps;  // Constant's `value` attribute: a scalar float tensor
    eps.Bytes(1, "value");
    eps.Bytes(5, TensorProto("", {}, {1e-12f}, false));
    eps.Varint(20, 4);  // AttributeType.TENSOR
    g.Bytes(1, NodeProto("ReduceL2", {fc_out}, "norm",
                         {IntsAttribute("axes", {1}), IntAttribute("keepdims", 1)}));
    g.Bytes(1, NodeProto("Constant", {}, "eps", {eps.str()}));
    g.Bytes(1, NodeProto("Clip", {"norm", "eps", ""}, "norm_clipped"));  // as torch writes it
    g.Bytes(1, NodeProto("Shape", {fc_out}, "shape"));
    g.Bytes(1, NodeProto("Expand", {"norm_clipped", "shape"}, "norm_expanded"));
    g.Bytes(1, NodeProto("Div", {fc_out, "norm_expanded"}, "descriptors"));
  } else if (!spec.tail_op.empty()) {
    g.Bytes(1, NodeProto(spec.tail_op, {fc_out}, "descriptors"));
  }
  g.Bytes(2, "tfeat");
  const int out_channels = static_cast<int>(w.fc_bias.size());
  g.Bytes(5, TensorProto("c1.w", {32, 1, 7, 7}, w.conv1_weight, spec.float_data));
  g.Bytes(5, TensorProto("c1.b", {32}, w.conv1_bias, spec.float_data));
  g.Bytes(5, TensorProto("c2.w", {64, 32, 6, 6}, w.conv2_weight, spec.float_data));
  g.Bytes(5, TensorProto("c2.b", {64}, w.conv2_bias, spec.float_data));
  g.Bytes(5, TensorProto("fc.w", fc_dims, fc, spec.float_data));
  g.Bytes(5, TensorProto("fc.b", {out_channels}, w.fc_bias, spec.float_data));
  g.Bytes(11, ValueInfoProto("patches", spec.input_dims));
  g.Bytes(12, ValueInfoProto("descriptors", spec.output_dims));

  ProtoWriter opset;
  opset.Bytes(1, "");
  opset.Varint(2, 11);
  ProtoWriter m;
  m.Varint(1, 6);  // ir_version
  m.Bytes(2, "dfslam-test");
  m.Bytes(7, g.str());
  m.Bytes(8, opset.str());
  return m.str();
}

}  // namespace dfslam::testing

#endif  // DFSLAM_TESTS_FEATURE_TFEAT_ONNX_WRITER_H_
