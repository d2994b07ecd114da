// A minimal streaming JSON writer (objects, arrays, strings, numbers, booleans, null), enough
// for dfslam_eval's reports without a new dependency. Misuse (a value where a key is due,
// unbalanced End*) is a programming error and CHECK-fails.
#ifndef DFSLAM_SRC_EVAL_JSON_WRITER_H_
#define DFSLAM_SRC_EVAL_JSON_WRITER_H_

#include <string>
#include <vector>

namespace dfslam::eval {

class JsonWriter {
 public:
  // indent: spaces per level; 0 writes everything on one line.
  explicit JsonWriter(int indent = 2) : indent_(indent) {}

  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  // Inside an object: the key of the next value.
  JsonWriter& Key(const std::string& key);
  JsonWriter& String(const std::string& value);
  // Shortest text that reads back as the same double; NaN and infinities become null.
  JsonWriter& Number(double value);
  JsonWriter& Int(long long value);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();
  // Arrays of numbers on one line (vectors, matrices).
  JsonWriter& NumberArray(const std::vector<double>& values);

  // The document; CHECK-fails unless every object and array is closed.
  const std::string& str() const;

  // `value` quoted and escaped as a JSON string.
  static std::string Quote(const std::string& value);
  static std::string FormatNumber(double value);

 private:
  struct Level {
    bool is_object = false;
    int count = 0;  // values (or key/value pairs) written at this level
    bool key_pending = false;
  };
  void BeforeValue();
  void NewLine();

  int indent_;
  bool inline_array_ = false;
  std::vector<Level> stack_;
  std::string out_;
};

}  // namespace dfslam::eval

#endif  // DFSLAM_SRC_EVAL_JSON_WRITER_H_
