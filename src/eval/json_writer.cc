#include "eval/json_writer.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "dfslam/util/logging.h"

namespace dfslam::eval {

std::string JsonWriter::Quote(const std::string& value) {
  std::string out = "\"";
  for (unsigned char c : value) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);  // UTF-8 passes through unchanged
        }
    }
  }
  return out + "\"";
}

std::string JsonWriter::FormatNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char buf[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

void JsonWriter::NewLine() {
  if (indent_ <= 0 || inline_array_) return;
  out_ += '\n';
  out_.append(static_cast<size_t>(indent_) * stack_.size(), ' ');
}

void JsonWriter::BeforeValue() {
  if (stack_.empty()) {
    CHECK(out_.empty()) << "JSON: more than one top-level value";
    return;
  }
  Level& level = stack_.back();
  if (level.is_object) {
    CHECK(level.key_pending) << "JSON: a value inside an object needs a Key() first";
    level.key_pending = false;
    return;
  }
  if (level.count > 0) out_ += inline_array_ ? ", " : ",";
  NewLine();
  ++level.count;
}

JsonWriter& JsonWriter::Key(const std::string& key) {
  CHECK(!stack_.empty() && stack_.back().is_object) << "JSON: Key() outside an object";
  Level& level = stack_.back();
  CHECK(!level.key_pending) << "JSON: two keys in a row";
  if (level.count > 0) out_ += ',';
  NewLine();
  ++level.count;
  level.key_pending = true;
  out_ += Quote(key);
  out_ += indent_ > 0 ? ": " : ":";
  return *this;
}

JsonWriter& JsonWriter::BeginObject() {
  BeforeValue();
  out_ += '{';
  stack_.push_back({true, 0, false});
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  CHECK(!stack_.empty() && stack_.back().is_object) << "JSON: EndObject() without BeginObject()";
  CHECK(!stack_.back().key_pending) << "JSON: a key without a value";
  const bool empty = stack_.back().count == 0;
  stack_.pop_back();
  if (!empty) NewLine();
  out_ += '}';
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  BeforeValue();
  out_ += '[';
  stack_.push_back({false, 0, false});
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  CHECK(!stack_.empty() && !stack_.back().is_object) << "JSON: EndArray() without BeginArray()";
  const bool empty = stack_.back().count == 0;
  stack_.pop_back();
  if (!empty) NewLine();
  out_ += ']';
  return *this;
}

JsonWriter& JsonWriter::String(const std::string& value) {
  BeforeValue();
  out_ += Quote(value);
  return *this;
}

JsonWriter& JsonWriter::Number(double value) {
  BeforeValue();
  out_ += FormatNumber(value);
  return *this;
}

JsonWriter& JsonWriter::Int(long long value) {
  BeforeValue();
  out_ += std::to_string(value);
  return *this;
}

JsonWriter& JsonWriter::Bool(bool value) {
  BeforeValue();
  out_ += value ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::NumberArray(const std::vector<double>& values) {
  BeginArray();
  const bool was_inline = inline_array_;
  inline_array_ = true;
  for (double v : values) Number(v);
  stack_.back().count = 0;  // closing bracket on the same line
  inline_array_ = was_inline;
  return EndArray();
}

const std::string& JsonWriter::str() const {
  CHECK(stack_.empty()) << "JSON: unclosed object or array";
  return out_;
}

}  // namespace dfslam::eval
