#include "io/text_util.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"

namespace dfslam::io_internal {

std::vector<TextLine> ReadDataLines(const std::string& path, const std::string& what) {
  RequireFile(path, what);
  return SplitDataLines(ReadFileToString(path));
}

std::vector<TextLine> SplitDataLines(const std::string& contents) {
  std::vector<TextLine> lines;
  std::istringstream in(contents);
  std::string raw;
  int number = 0;
  while (std::getline(in, raw)) {
    ++number;
    std::string text = Trim(raw);
    if (text.empty() || text[0] == '#') continue;
    lines.push_back({number, std::move(text)});
  }
  return lines;
}

std::string Trim(const std::string& s) {
  const char* kSpace = " \t\r\n\f\v";
  const size_t begin = s.find_first_not_of(kSpace);
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(kSpace);
  return s.substr(begin, end - begin + 1);
}

std::vector<std::string> SplitWhitespace(const std::string& s) {
  std::vector<std::string> fields;
  std::istringstream in(s);
  std::string field;
  while (in >> field) fields.push_back(field);
  return fields;
}

std::vector<std::string> SplitOn(const std::string& s, char separator) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t end = s.find(separator, start);
    fields.push_back(
        Trim(s.substr(start, end == std::string::npos ? std::string::npos : end - start)));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return fields;
}

void ThrowLineError(const std::string& path, int line, const std::string& problem) {
  // The problem quotes the line: control bytes (of a binary file: escape sequences) are shown as
  // '?' and a very long line is cut, so the message stays one readable line.
  constexpr size_t kMaxProblem = 300;
  std::string shown;
  for (const char c : problem.substr(0, kMaxProblem)) {
    const unsigned char u = static_cast<unsigned char>(c);
    shown += (u < 0x20 && c != '\t') || u == 0x7f ? '?' : c;
  }
  if (problem.size() > kMaxProblem) shown += "... (" + std::to_string(problem.size()) + " bytes)";
  throw DatasetError(DescribeProblem(path, "line " + std::to_string(line), shown));
}

double FieldAsDouble(const std::string& path, const TextLine& line,
                     const std::vector<std::string>& fields, size_t i) {
  double value = 0.0;
  if (i >= fields.size() || !ParseDouble(fields[i], &value)) {
    ThrowLineError(path, line.number,
                   "column " + std::to_string(i + 1) + ": expected a number, got '" +
                       (i < fields.size() ? fields[i] : std::string()) + "' in '" + line.text +
                       "'");
  }
  return value;
}

void RequireIncreasing(const std::string& path, const TextLine& line, double previous,
                       double current, bool has_previous) {
  if (has_previous && !(current > previous)) {
    ThrowLineError(path, line.number,
                   "timestamp " + FormatDouble(current) + " does not increase (previous " +
                       FormatDouble(previous) + ")");
  }
}

std::string FormatDouble(double value) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (ec != std::errc()) return std::to_string(value);
  return std::string(buffer, end);
}

std::string FormatFixed(double value, int min_decimals) {
  char buffer[400];
  const auto [end, ec] =
      std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed);
  if (ec != std::errc()) return FormatDouble(value);
  std::string text(buffer, end);
  size_t dot = text.find('.');
  if (dot == std::string::npos) {
    text += '.';
    dot = text.size() - 1;
  }
  const int decimals = static_cast<int>(text.size() - dot - 1);
  if (decimals < min_decimals) text.append(static_cast<size_t>(min_decimals - decimals), '0');
  return text;
}

}  // namespace dfslam::io_internal

namespace dfslam {
namespace {

// Where std::from_chars should start reading `s`: after one leading '+' (from_chars rejects it,
// text files may have it), or nullptr when the text is empty or a sign follows that '+' ("+-5").
const char* NumberStart(const std::string& s) {
  if (s.empty()) return nullptr;
  const char* begin = s.data();
  if (*begin != '+') return begin;
  ++begin;
  if (begin == s.data() + s.size() || *begin == '-' || *begin == '+') return nullptr;
  return begin;
}

}  // namespace

bool ParseDouble(const std::string& s, double* value) {
  const char* begin = NumberStart(s);
  if (begin == nullptr) return false;
  double parsed = 0.0;
  const auto [end, ec] = std::from_chars(begin, s.data() + s.size(), parsed);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(parsed)) return false;
  *value = parsed;
  return true;
}

bool ParseInt64(const std::string& s, int64_t* value) {
  const char* begin = NumberStart(s);
  if (begin == nullptr) return false;
  int64_t parsed = 0;
  const auto [end, ec] = std::from_chars(begin, s.data() + s.size(), parsed);
  if (ec != std::errc() || end != s.data() + s.size()) return false;
  *value = parsed;
  return true;
}

bool ParseInt(const std::string& s, int* value) {
  int64_t wide = 0;
  if (!ParseInt64(s, &wide) || wide < INT32_MIN || wide > INT32_MAX) return false;
  *value = static_cast<int>(wide);
  return true;
}

}  // namespace dfslam
