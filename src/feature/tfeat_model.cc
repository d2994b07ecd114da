#include "dfslam/feature/tfeat_model.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "feature/onnx_model.h"

namespace dfslam {
namespace {

using onnx::ShapeString;

const char* const kArchitecture =
    "TFeat expects Conv 7x7 (1->32), Tanh, MaxPool 2x2, Conv 6x6 (32->64), Tanh, "
    "Flatten, Gemm (4096->128)";

class TFeatChecker {
 public:
  TFeatChecker(const onnx::Graph& graph, const std::string& path) : g_(graph), path_(path) {}

  TFeatWeights Run() {
    CheckInputsAndOutputs();
    CheckNodes();
    return CollectWeights();
  }

 private:
  [[noreturn]] void Fail(const std::string& field, const std::string& problem) const {
    throw ModelError(DescribeProblem(path_, field, problem));
  }

  bool IsInitializer(const std::string& name) const {
    return std::any_of(g_.initializers.begin(), g_.initializers.end(),
                       [&](const onnx::Tensor& t) { return t.name == name; });
  }

  // `allow_unknown`: a symbolic or unknown non-batch dimension passes (torch leaves the output
  // shape unknown after F.normalize; the fc bias shape pins it to 128 then).
  void CheckValue(const onnx::ValueInfo& v, const char* what, const std::vector<int64_t>& expected,
                  bool allow_unknown) const {
    const std::string field = std::string(what) + " '" + v.name + "'";
    if (v.elem_type != onnx::kFloat) {
      Fail(field, "element type " + std::to_string(v.elem_type) + ", expected 1 (float)");
    }
    bool ok = v.has_shape && v.dims.size() == expected.size();
    for (size_t k = 1; ok && k < expected.size(); ++k) {
      ok = v.dims[k] == expected[k] || (allow_unknown && v.dims[k] < 0);
    }
    if (!ok) {
      std::vector<int64_t> shown = expected;
      shown[0] = -1;
      Fail(field, "shape " + (v.has_shape ? ShapeString(v.dims) : std::string("unknown")) +
                      ", expected " + ShapeString(shown) + " (N = batch)");
    }
  }

  void CheckInputsAndOutputs() const {
    std::vector<const onnx::ValueInfo*> inputs;
    for (const onnx::ValueInfo& v : g_.inputs) {
      if (!IsInitializer(v.name)) inputs.push_back(&v);
    }
    if (inputs.size() != 1) {
      Fail("graph.input", "found " + std::to_string(inputs.size()) +
                              " inputs, expected one (the N x 1 x 32 x 32 patches)");
    }
    CheckValue(*inputs[0], "input", {-1, 1, 32, 32}, /*allow_unknown=*/false);
    if (g_.outputs.size() != 1) {
      Fail("graph.output", "found " + std::to_string(g_.outputs.size()) +
                               " outputs, expected one (the N x 128 descriptors)");
    }
    CheckValue(g_.outputs[0], "output", {-1, kTFeatOutputs}, /*allow_unknown=*/true);
  }

  // Integer-list attribute, or `fallback` when absent.
  std::vector<int64_t> Ints(const onnx::Node& n, const char* name,
                            const std::vector<int64_t>& fallback) const {
    const onnx::Attribute* a = n.FindAttribute(name);
    return a == nullptr ? fallback : a->ints;
  }
  int64_t Int(const onnx::Node& n, const char* name, int64_t fallback) const {
    const onnx::Attribute* a = n.FindAttribute(name);
    return a == nullptr || !a->i ? fallback : *a->i;
  }

  void RequireAttr(const onnx::Node& n, size_t index, const char* name,
                   const std::vector<int64_t>& value, const std::vector<int64_t>& expected) const {
    if (value != expected) {
      Fail("node " + std::to_string(index) + " (" + n.op_type + " '" + n.name + "')",
           std::string("attribute ") + name + " = " + ShapeString(value) + ", expected " +
               ShapeString(expected) + "; " + kArchitecture);
    }
  }

  void CheckConv(const onnx::Node& n, size_t index, int64_t kernel) {
    RequireAttr(n, index, "strides", Ints(n, "strides", {1, 1}), {1, 1});
    RequireAttr(n, index, "pads", Ints(n, "pads", {0, 0, 0, 0}), {0, 0, 0, 0});
    RequireAttr(n, index, "dilations", Ints(n, "dilations", {1, 1}), {1, 1});
    RequireAttr(n, index, "group", {Int(n, "group", 1)}, {1});
    const std::vector<int64_t> k = Ints(n, "kernel_shape", {kernel, kernel});
    RequireAttr(n, index, "kernel_shape", k, {kernel, kernel});
    if (n.inputs.size() != 3) {
      Fail("node " + std::to_string(index) + " (Conv '" + n.name + "')",
           "expected inputs (x, weight, bias)");
    }
    conv_weight_names_.push_back(n.inputs[1]);
    conv_bias_names_.push_back(n.inputs[2]);
  }

  void CheckNodes() {
    static const std::set<std::string> kIgnored = {"Identity", "Constant", "Flatten", "Reshape",
                                                   "Dropout"};
    static const std::set<std::string> kNormalisationTail = {
        "ReduceL2", "Clip",     "Expand", "Shape",          "Div", "Unsqueeze", "Max",
        "Identity", "Constant", "Sqrt",   "ReduceSumSquare"};
    const std::vector<std::string> expected = {"Conv", "Tanh", "MaxPool", "Conv", "Tanh"};
    size_t matched = 0;
    bool fc_done = false;
    for (size_t i = 0; i < g_.nodes.size(); ++i) {
      const onnx::Node& n = g_.nodes[i];
      const std::string where =
          "node " + std::to_string(i) + " (" + n.op_type + " '" + n.name + "')";
      if (fc_done) {
        if (!kNormalisationTail.count(n.op_type)) {
          Fail(where, "unexpected op after the fully connected layer; " +
                          std::string(kArchitecture) + " (and at most an L2 normalisation)");
        }
        continue;
      }
      if (kIgnored.count(n.op_type)) continue;
      if (matched < expected.size()) {
        if (n.op_type != expected[matched]) {
          Fail(where, "expected op " + expected[matched] + "; " + kArchitecture);
        }
        if (n.op_type == "Conv") CheckConv(n, i, matched == 0 ? 7 : 6);
        if (n.op_type == "MaxPool") {
          RequireAttr(n, i, "kernel_shape", Ints(n, "kernel_shape", {}), {2, 2});
          RequireAttr(n, i, "strides", Ints(n, "strides", {1, 1}), {2, 2});
          RequireAttr(n, i, "pads", Ints(n, "pads", {0, 0, 0, 0}), {0, 0, 0, 0});
        }
        ++matched;
        continue;
      }
      fc_done = CheckFullyConnected(n, i, where);
    }
    if (!fc_done) {
      Fail("graph",
           "the graph ends after " + std::to_string(matched) + " of the layers; " + kArchitecture);
    }
  }

  // Gemm, or MatMul followed by Add. Returns true once the layer is complete.
  bool CheckFullyConnected(const onnx::Node& n, size_t i, const std::string& where) {
    if (n.op_type == "Gemm") {
      RequireAttr(n, i, "transA", {Int(n, "transA", 0)}, {0});
      const onnx::Attribute* alpha = n.FindAttribute("alpha");
      const onnx::Attribute* beta = n.FindAttribute("beta");
      if ((alpha && alpha->f && *alpha->f != 1.0f) || (beta && beta->f && *beta->f != 1.0f)) {
        Fail(where, "alpha and beta must be 1");
      }
      if (n.inputs.size() != 3) Fail(where, "expected inputs (x, weight, bias)");
      fc_transposed_ = Int(n, "transB", 0) != 0;
      fc_weight_name_ = n.inputs[1];
      fc_bias_name_ = n.inputs[2];
      return true;
    }
    if (n.op_type == "MatMul" && fc_weight_name_.empty()) {
      if (n.inputs.size() != 2) Fail(where, "expected inputs (x, weight)");
      fc_transposed_ = false;
      fc_weight_name_ = n.inputs[1];
      return false;
    }
    if (n.op_type == "Add" && !fc_weight_name_.empty()) {
      if (n.inputs.size() != 2) Fail(where, "expected inputs (x, bias)");
      fc_bias_name_ = IsInitializer(n.inputs[1]) ? n.inputs[1] : n.inputs[0];
      return true;
    }
    Fail(where, std::string("expected the fully connected layer (Gemm or MatMul + Add); ") +
                    kArchitecture);
  }

  // The float initializer named `name`, which must have shape `dims`.
  const std::vector<float>& Weight(const std::string& name, const std::vector<int64_t>& dims,
                                   const char* what) const {
    for (const onnx::Tensor& t : g_.initializers) {
      if (t.name != name) continue;
      if (t.data_type != onnx::kFloat) {
        Fail(std::string(what) + " '" + name + "'",
             "data type " + std::to_string(t.data_type) + ", expected 1 (float)");
      }
      if (t.dims != dims) {
        Fail(std::string(what) + " '" + name + "'", "shape " + ShapeString(t.dims) + ", expected " +
                                                        ShapeString(dims) + "; " + kArchitecture);
      }
      const auto bad = std::find_if(t.floats.begin(), t.floats.end(),
                                    [](float v) { return !std::isfinite(v); });
      if (bad != t.floats.end()) {
        Fail(std::string(what) + " '" + name + "'",
             "value " + std::to_string(bad - t.floats.begin()) + " is not finite (" +
                 std::to_string(*bad) + "): the model is broken");
      }
      return t.floats;
    }
    Fail(what, "no initializer named '" + name + "' (weights must be stored in the file)");
  }

  TFeatWeights CollectWeights() const {
    TFeatWeights w;
    w.source = path_;
    w.conv1_weight = Weight(conv_weight_names_[0], {32, 1, 7, 7}, "conv1 weight");
    w.conv1_bias = Weight(conv_bias_names_[0], {32}, "conv1 bias");
    w.conv2_weight = Weight(conv_weight_names_[1], {64, 32, 6, 6}, "conv2 weight");
    w.conv2_bias = Weight(conv_bias_names_[1], {64}, "conv2 bias");
    w.fc_bias = Weight(fc_bias_name_, {kTFeatOutputs}, "fc bias");
    if (fc_transposed_) {
      w.fc_weight = Weight(fc_weight_name_, {kTFeatOutputs, kTFeatFcInputs}, "fc weight");
    } else {
      const std::vector<float>& in_out =
          Weight(fc_weight_name_, {kTFeatFcInputs, kTFeatOutputs}, "fc weight");
      w.fc_weight.resize(in_out.size());
      for (int i = 0; i < kTFeatFcInputs; ++i) {
        for (int o = 0; o < kTFeatOutputs; ++o) {
          w.fc_weight[o * kTFeatFcInputs + i] = in_out[i * kTFeatOutputs + o];
        }
      }
    }
    return w;
  }

  const onnx::Graph& g_;
  const std::string& path_;
  std::vector<std::string> conv_weight_names_, conv_bias_names_;
  std::string fc_weight_name_, fc_bias_name_;
  bool fc_transposed_ = false;
};

}  // namespace

TFeatWeights ParseTFeatOnnx(const std::string& bytes, const std::string& path) {
  const onnx::Graph graph = onnx::ParseModel(bytes, path);
  return TFeatChecker(graph, path).Run();
}

TFeatWeights LoadTFeatOnnx(const std::string& path) {
  std::string bytes;
  try {
    RequireFile(path, "TFeat model (ONNX)");
    bytes = ReadFileToString(path);
  } catch (const FileError& e) {
    throw ModelError(e.what());
  }
  return ParseTFeatOnnx(bytes, path);
}

}  // namespace dfslam
