#include "feature/onnx_model.h"

#include <cstring>
#include <optional>
#include <utility>

#include "dfslam/util/error.h"

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "onnx_model.cc reads little-endian raw tensor data by memcpy"
#endif

namespace dfslam::onnx {
namespace {

enum WireType : int { kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5 };

// Reads one protobuf message (a byte range) field by field. Every error throws ModelError with
// the file and the dotted path of the message being read.
class WireReader {
 public:
  WireReader(const char* begin, const char* end, const std::string* path, std::string where)
      : p_(reinterpret_cast<const uint8_t*>(begin)),
        end_(reinterpret_cast<const uint8_t*>(end)),
        path_(path),
        where_(std::move(where)) {}

  bool done() const { return p_ >= end_; }
  const std::string& where() const { return where_; }

  // Next field's number and wire type.
  void ReadTag(int* field, int* wire_type) {
    const uint64_t tag = ReadVarint();
    *field = static_cast<int>(tag >> 3);
    *wire_type = static_cast<int>(tag & 7);
    if (*field == 0 || (*wire_type != kVarint && *wire_type != kFixed64 &&
                        *wire_type != kLengthDelimited && *wire_type != kFixed32)) {
      Fail("invalid field tag " + std::to_string(tag) + " (not a protobuf / ONNX file?)");
    }
  }

  uint64_t ReadVarint() {
    uint64_t value = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ >= end_) Fail("truncated varint");
      const uint8_t byte = *p_++;
      value |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if ((byte & 0x80) == 0) return value;
    }
    Fail("varint longer than 10 bytes");
    return 0;
  }

  uint32_t ReadFixed32() {
    if (end_ - p_ < 4) Fail("truncated 32-bit field");
    uint32_t v;
    std::memcpy(&v, p_, 4);
    p_ += 4;
    return v;
  }

  // A length-delimited field's bytes [*begin, *end).
  void ReadBytes(const char** begin, const char** end) {
    const uint64_t length = ReadVarint();
    if (length > static_cast<uint64_t>(end_ - p_)) {
      Fail("field of " + std::to_string(length) + " bytes runs past the end (" +
           std::to_string(end_ - p_) + " bytes left): truncated file?");
    }
    *begin = reinterpret_cast<const char*>(p_);
    *end = *begin + length;
    p_ += length;
  }

  std::string ReadString() {
    const char* b;
    const char* e;
    ReadBytes(&b, &e);
    return std::string(b, e);
  }

  // A sub-message reader for a length-delimited field.
  WireReader ReadMessage(const std::string& name) {
    const char* b;
    const char* e;
    ReadBytes(&b, &e);
    return WireReader(b, e, path_, where_ + "." + name);
  }

  void Skip(int wire_type) {
    switch (wire_type) {
      case kVarint:
        ReadVarint();
        break;
      case kFixed64:
        if (end_ - p_ < 8) Fail("truncated 64-bit field");
        p_ += 8;
        break;
      case kFixed32:
        ReadFixed32();
        break;
      default: {
        const char* b;
        const char* e;
        ReadBytes(&b, &e);
      }
    }
  }

  // A repeated int64 field, packed (length-delimited) or not.
  void ReadInt64s(int wire_type, std::vector<int64_t>* out) {
    if (wire_type == kVarint) {
      out->push_back(static_cast<int64_t>(ReadVarint()));
    } else if (wire_type == kLengthDelimited) {
      WireReader packed = ReadMessage("packed");
      while (!packed.done()) out->push_back(static_cast<int64_t>(packed.ReadVarint()));
    } else {
      Fail("integer field has wire type " + std::to_string(wire_type));
    }
  }

  // A repeated float field, packed or not.
  void ReadFloats(int wire_type, std::vector<float>* out) {
    if (wire_type == kFixed32) {
      const uint32_t bits = ReadFixed32();
      float f;
      std::memcpy(&f, &bits, 4);
      out->push_back(f);
    } else if (wire_type == kLengthDelimited) {
      const char* b;
      const char* e;
      ReadBytes(&b, &e);
      if ((e - b) % 4 != 0) Fail("packed float field of " + std::to_string(e - b) + " bytes");
      if (e == b) return;  // an empty packed field: nothing to copy (memcpy to a null data())
      const size_t old = out->size();
      out->resize(old + (e - b) / 4);
      std::memcpy(out->data() + old, b, e - b);
    } else {
      Fail("float field has wire type " + std::to_string(wire_type));
    }
  }

  // Throws unless a field has the wire type its declaration implies.
  void Expect(int wire_type, int expected, const char* field) {
    if (wire_type != expected) {
      Fail(std::string("field '") + field + "' has wire type " + std::to_string(wire_type) +
           ", expected " + std::to_string(expected));
    }
  }

  [[noreturn]] void Fail(const std::string& problem) const {
    throw ModelError(DescribeProblem(*path_, where_, problem));
  }

 private:
  const uint8_t* p_;
  const uint8_t* end_;
  const std::string* path_;
  std::string where_;
};

Attribute ParseAttribute(WireReader r) {
  Attribute a;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (field == 1) {
      r.Expect(wt, kLengthDelimited, "name");
      a.name = r.ReadString();
    } else if (field == 2) {
      r.Expect(wt, kFixed32, "f");
      const uint32_t bits = r.ReadFixed32();
      float f;
      std::memcpy(&f, &bits, 4);
      a.f = f;
    } else if (field == 3) {
      r.Expect(wt, kVarint, "i");
      a.i = static_cast<int64_t>(r.ReadVarint());
    } else if (field == 8) {
      r.ReadInt64s(wt, &a.ints);
    } else {
      r.Skip(wt);
    }
  }
  return a;
}

Node ParseNode(WireReader r) {
  Node n;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    switch (field) {
      case 1:
        r.Expect(wt, kLengthDelimited, "input");
        n.inputs.push_back(r.ReadString());
        break;
      case 2:
        r.Expect(wt, kLengthDelimited, "output");
        n.outputs.push_back(r.ReadString());
        break;
      case 3:
        r.Expect(wt, kLengthDelimited, "name");
        n.name = r.ReadString();
        break;
      case 4:
        r.Expect(wt, kLengthDelimited, "op_type");
        n.op_type = r.ReadString();
        break;
      case 5:
        r.Expect(wt, kLengthDelimited, "attribute");
        n.attributes.push_back(ParseAttribute(r.ReadMessage("attribute")));
        break;
      default:
        r.Skip(wt);
    }
  }
  return n;
}

Tensor ParseTensor(WireReader r) {
  Tensor t;
  const char* raw_begin = nullptr;
  const char* raw_end = nullptr;
  bool external = false;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (field == 1) {
      r.ReadInt64s(wt, &t.dims);
    } else if (field == 2) {
      r.Expect(wt, kVarint, "data_type");
      t.data_type = static_cast<int>(r.ReadVarint());
    } else if (field == 4) {
      r.ReadFloats(wt, &t.floats);
    } else if (field == 8) {
      r.Expect(wt, kLengthDelimited, "name");
      t.name = r.ReadString();
    } else if (field == 9) {
      r.Expect(wt, kLengthDelimited, "raw_data");
      r.ReadBytes(&raw_begin, &raw_end);
    } else if (field == 13) {
      external = true;
      r.Skip(wt);
    } else if (field == 14) {
      r.Expect(wt, kVarint, "data_location");
      external = external || r.ReadVarint() == 1;  // DataLocation.EXTERNAL
    } else {
      r.Skip(wt);
    }
  }
  if (t.data_type != kFloat) return t;  // not needed by dfslam; its data is ignored
  const std::string who = "initializer '" + t.name + "'";
  if (external) r.Fail(who + " keeps its data in an external file (not supported)");
  int64_t count = 1;
  for (int64_t d : t.dims) {
    if (d < 0 || d > (int64_t{1} << 31)) r.Fail(who + " has dimension " + std::to_string(d));
    count *= d;
    if (count > (int64_t{1} << 31)) r.Fail(who + " is too large");
  }
  if (raw_begin != nullptr) {
    if (!t.floats.empty()) r.Fail(who + " has both raw_data and float_data");
    if (raw_end - raw_begin != 4 * count) {
      r.Fail(who + " has " + std::to_string(raw_end - raw_begin) + " bytes of raw_data, its dims " +
             ShapeString(t.dims) + " need " + std::to_string(4 * count));
    }
    t.floats.resize(count);
    std::memcpy(t.floats.data(), raw_begin, 4 * count);
  } else if (static_cast<int64_t>(t.floats.size()) != count) {
    r.Fail(who + " has " + std::to_string(t.floats.size()) + " floats, its dims " +
           ShapeString(t.dims) + " need " + std::to_string(count));
  }
  return t;
}

void ParseShape(WireReader r, ValueInfo* v) {
  v->has_shape = true;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (field != 1) {
      r.Skip(wt);
      continue;
    }
    r.Expect(wt, kLengthDelimited, "dim");
    WireReader dim = r.ReadMessage("dim");
    int64_t value = -1;
    int dfield, dwt;
    while (!dim.done()) {
      dim.ReadTag(&dfield, &dwt);
      if (dfield == 1 && dwt == kVarint) {
        value = static_cast<int64_t>(dim.ReadVarint());
      } else {
        dim.Skip(dwt);  // dim_param (symbolic), denotation
      }
    }
    v->dims.push_back(value);
  }
}

ValueInfo ParseValueInfo(WireReader r) {
  ValueInfo v;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (field == 1) {
      r.Expect(wt, kLengthDelimited, "name");
      v.name = r.ReadString();
    } else if (field == 2) {
      r.Expect(wt, kLengthDelimited, "type");
      WireReader type = r.ReadMessage("type");
      while (!type.done()) {
        type.ReadTag(&field, &wt);
        if (field != 1) {
          type.Skip(wt);
          continue;
        }
        type.Expect(wt, kLengthDelimited, "tensor_type");
        WireReader tensor = type.ReadMessage("tensor_type");
        while (!tensor.done()) {
          tensor.ReadTag(&field, &wt);
          if (field == 1 && wt == kVarint) {
            v.elem_type = static_cast<int>(tensor.ReadVarint());
          } else if (field == 2 && wt == kLengthDelimited) {
            ParseShape(tensor.ReadMessage("shape"), &v);
          } else {
            tensor.Skip(wt);
          }
        }
      }
    } else {
      r.Skip(wt);
    }
  }
  return v;
}

Graph ParseGraph(WireReader r) {
  Graph g;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (wt != kLengthDelimited || (field != 1 && field != 5 && field != 11 && field != 12)) {
      r.Skip(wt);
      continue;
    }
    if (field == 1) g.nodes.push_back(ParseNode(r.ReadMessage("node")));
    if (field == 5) g.initializers.push_back(ParseTensor(r.ReadMessage("initializer")));
    if (field == 11) g.inputs.push_back(ParseValueInfo(r.ReadMessage("input")));
    if (field == 12) g.outputs.push_back(ParseValueInfo(r.ReadMessage("output")));
  }
  return g;
}

}  // namespace

const Attribute* Node::FindAttribute(const std::string& attribute_name) const {
  for (const Attribute& a : attributes) {
    if (a.name == attribute_name) return &a;
  }
  return nullptr;
}

Graph ParseModel(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw ModelError(DescribeProblem(path, "", "the file is empty"));
  WireReader r(bytes.data(), bytes.data() + bytes.size(), &path, "ModelProto");
  std::optional<Graph> graph;
  int field, wt;
  while (!r.done()) {
    r.ReadTag(&field, &wt);
    if (field == 7) {
      r.Expect(wt, kLengthDelimited, "graph");
      if (graph) r.Fail("more than one graph");
      graph = ParseGraph(r.ReadMessage("graph"));
    } else {
      r.Skip(wt);
    }
  }
  if (!graph || graph->nodes.empty()) {
    r.Fail("no graph with nodes (not an ONNX model?)");
  }
  return std::move(*graph);
}

std::string ShapeString(const std::vector<int64_t>& dims) {
  std::string s = "[";
  for (size_t k = 0; k < dims.size(); ++k) {
    if (k) s += ",";
    s += dims[k] < 0 ? std::string("?") : std::to_string(dims[k]);
  }
  return s + "]";
}

}  // namespace dfslam::onnx
