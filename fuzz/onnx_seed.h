// A small ONNX protobuf for the onnx fuzz corpus: TFeat's node sequence (Conv, Tanh, MaxPool,
// Conv, Tanh, Flatten, Gemm) with its attributes, graph input / output value infos and float
// initializers of the right ranks but tiny sizes (raw_data and float_data), so that mutations
// exercise every message type the reader knows within a few hundred bytes. (A real TFeat file
// is 2.4 MB; models/tfeat.onnx is added to the corpus by scripts/fuzz.sh as well.)
#ifndef DFSLAM_FUZZ_ONNX_SEED_H_
#define DFSLAM_FUZZ_ONNX_SEED_H_

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace dfslam::fuzz {

inline void PutVarint(uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

inline void PutTag(int field, int wire_type, std::string* out) {
  PutVarint(static_cast<uint64_t>(field) << 3 | wire_type, out);
}

inline void PutBytes(int field, const std::string& bytes, std::string* out) {
  PutTag(field, 2, out);
  PutVarint(bytes.size(), out);
  out->append(bytes);
}

inline std::string IntsAttribute(const std::string& name, const std::vector<int64_t>& values) {
  std::string a;
  PutBytes(1, name, &a);
  std::string packed;
  for (int64_t v : values) PutVarint(static_cast<uint64_t>(v), &packed);
  PutBytes(8, packed, &a);
  return a;
}

inline std::string OnnxNode(const std::string& op, const std::vector<std::string>& inputs,
                            const std::string& output, const std::vector<std::string>& attributes) {
  std::string n;
  for (const auto& i : inputs) PutBytes(1, i, &n);
  PutBytes(2, output, &n);
  PutBytes(3, op + "_" + output, &n);
  PutBytes(4, op, &n);
  for (const auto& a : attributes) PutBytes(5, a, &n);
  return n;
}

// A float initializer; raw_data when `raw`, packed float_data otherwise.
inline std::string OnnxTensor(const std::string& name, const std::vector<int64_t>& dims, bool raw) {
  std::string t, packed_dims, data;
  for (int64_t d : dims) PutVarint(static_cast<uint64_t>(d), &packed_dims);
  PutBytes(1, packed_dims, &t);
  PutTag(2, 0, &t);
  PutVarint(1, &t);  // FLOAT
  PutBytes(8, name, &t);
  int64_t count = 1;
  for (int64_t d : dims) count *= d;
  for (int64_t i = 0; i < count; ++i) {
    const float f = 0.01f * static_cast<float>(i % 17) - 0.05f;
    char b[4];
    std::memcpy(b, &f, 4);
    data.append(b, 4);
  }
  PutBytes(raw ? 9 : 4, data, &t);
  return t;
}

// ValueInfo with a float tensor type; a negative dim is written as dim_param "N".
inline std::string OnnxValueInfo(const std::string& name, const std::vector<int64_t>& dims) {
  std::string shape;
  for (int64_t d : dims) {
    std::string dim;
    if (d < 0) {
      PutBytes(2, "N", &dim);
    } else {
      PutTag(1, 0, &dim);
      PutVarint(static_cast<uint64_t>(d), &dim);
    }
    PutBytes(1, dim, &shape);
  }
  std::string tensor;
  PutTag(1, 0, &tensor);
  PutVarint(1, &tensor);
  PutBytes(2, shape, &tensor);
  std::string type;
  PutBytes(1, tensor, &type);
  std::string v;
  PutBytes(1, name, &v);
  PutBytes(2, type, &v);
  return v;
}

inline std::string SmallTFeatGraph() {
  const std::vector<std::string> conv = {IntsAttribute("strides", {1, 1}),
                                         IntsAttribute("pads", {0, 0, 0, 0})};
  const std::vector<std::string> pool = {IntsAttribute("kernel_shape", {2, 2}),
                                         IntsAttribute("strides", {2, 2})};
  std::string g;
  PutBytes(1, OnnxNode("Conv", {"x", "w1", "b1"}, "c1", conv), &g);
  PutBytes(1, OnnxNode("Tanh", {"c1"}, "t1", {}), &g);
  PutBytes(1, OnnxNode("MaxPool", {"t1"}, "p1", pool), &g);
  PutBytes(1, OnnxNode("Conv", {"p1", "w2", "b2"}, "c2", conv), &g);
  PutBytes(1, OnnxNode("Tanh", {"c2"}, "t2", {}), &g);
  PutBytes(1, OnnxNode("Flatten", {"t2"}, "f", {}), &g);
  std::string trans_b;
  PutBytes(1, "transB", &trans_b);
  PutTag(3, 0, &trans_b);
  PutVarint(1, &trans_b);
  PutBytes(1, OnnxNode("Gemm", {"f", "w3", "b3"}, "y", {trans_b}), &g);
  PutBytes(5, OnnxTensor("w1", {2, 1, 7, 7}, true), &g);
  PutBytes(5, OnnxTensor("b1", {2}, false), &g);
  PutBytes(5, OnnxTensor("w2", {2, 2, 6, 6}, true), &g);
  PutBytes(5, OnnxTensor("b2", {2}, false), &g);
  PutBytes(5, OnnxTensor("w3", {4, 8}, true), &g);
  PutBytes(5, OnnxTensor("b3", {4}, false), &g);
  PutBytes(11, OnnxValueInfo("x", {-1, 1, 32, 32}), &g);
  PutBytes(12, OnnxValueInfo("y", {-1, 128}), &g);
  std::string model;
  PutTag(1, 0, &model);
  PutVarint(7, &model);  // ir_version
  PutBytes(7, g, &model);
  return model;
}

}  // namespace dfslam::fuzz

#endif  // DFSLAM_FUZZ_ONNX_SEED_H_
