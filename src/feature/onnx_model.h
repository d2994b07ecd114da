// A minimal reader of ONNX model files (the protobuf wire format of onnx.proto, read by hand so
// that dfslam needs no protobuf dependency). It keeps only what a small feed-forward CNN needs:
// the graph's nodes (op type, inputs, outputs, int/float attributes), its float initializers,
// and the names, element types and shapes of the graph's inputs and outputs. Everything else
// (doc strings, metadata, opset imports, value_info, ...) is skipped.
//
// Field numbers follow onnx.proto (ONNX 1.x; stable since IR version 3):
//   ModelProto:  7 graph
//   GraphProto:  1 node, 5 initializer, 11 input, 12 output
//   NodeProto:   1 input, 2 output, 3 name, 4 op_type, 5 attribute
//   AttributeProto: 1 name, 2 f, 3 i, 7 floats, 8 ints
//   TensorProto: 1 dims, 2 data_type, 4 float_data, 8 name, 9 raw_data, 13 external_data,
//                14 data_location
//   ValueInfoProto: 1 name, 2 type; TypeProto: 1 tensor_type; TypeProto.Tensor: 1 elem_type,
//                2 shape; TensorShapeProto: 1 dim; Dimension: 1 dim_value, 2 dim_param
// Private to the feature module.
#ifndef DFSLAM_SRC_FEATURE_ONNX_MODEL_H_
#define DFSLAM_SRC_FEATURE_ONNX_MODEL_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace dfslam::onnx {

constexpr int kFloat = 1;  // TensorProto.DataType.FLOAT

struct Tensor {
  std::string name;
  std::vector<int64_t> dims;
  int data_type = 0;
  std::vector<float> floats;  // filled for data_type kFloat (from raw_data or float_data)
};

struct Attribute {
  std::string name;
  std::optional<int64_t> i;
  std::optional<float> f;
  std::vector<int64_t> ints;
};

struct Node {
  std::string name;
  std::string op_type;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::vector<Attribute> attributes;

  const Attribute* FindAttribute(const std::string& attribute_name) const;
};

// A graph input or output. dims[k] = -1 for a symbolic or unknown dimension.
struct ValueInfo {
  std::string name;
  int elem_type = 0;
  bool has_shape = false;
  std::vector<int64_t> dims;
};

struct Graph {
  std::vector<Node> nodes;  // in file order (ONNX requires a topological order)
  std::vector<Tensor> initializers;
  std::vector<ValueInfo> inputs;  // may include initializers (older exporters list them)
  std::vector<ValueInfo> outputs;
};

// Parses a serialised ModelProto. `path` is used in messages only. Throws ModelError naming the
// file and the field when the bytes are truncated or malformed, when there is no graph, or when
// a float tensor's data does not match its dims (or lives in an external file).
Graph ParseModel(const std::string& bytes, const std::string& path);

// "[?,1,32,32]" (symbolic dimensions as '?').
std::string ShapeString(const std::vector<int64_t>& dims);

}  // namespace dfslam::onnx

#endif  // DFSLAM_SRC_FEATURE_ONNX_MODEL_H_
