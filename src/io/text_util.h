// Private helpers of the io module: line-oriented text parsing with file/line error messages,
// and number formatting that round-trips exactly.
#ifndef DFSLAM_SRC_IO_TEXT_UTIL_H_
#define DFSLAM_SRC_IO_TEXT_UTIL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "dfslam/io/parse_number.h"

namespace dfslam::io_internal {

struct TextLine {
  int number = 0;    // 1-based line number in the file
  std::string text;  // without the line break, leading and trailing whitespace
};

// Reads `path` (FileError naming `what` if missing or unreadable) and returns its non-empty
// lines that do not start with '#'.
std::vector<TextLine> ReadDataLines(const std::string& path, const std::string& what);
// Same, from text already in memory.
std::vector<TextLine> SplitDataLines(const std::string& contents);

std::string Trim(const std::string& s);
// Whitespace-separated fields.
std::vector<std::string> SplitWhitespace(const std::string& s);
// Fields separated by `separator`, each trimmed (empty fields kept).
std::vector<std::string> SplitOn(const std::string& s, char separator);

// Whole-string number parses, public in dfslam/io/parse_number.h.
using dfslam::ParseDouble;
using dfslam::ParseInt;
using dfslam::ParseInt64;

// "<path>: line <n>: <problem>" as a DatasetError.
[[noreturn]] void ThrowLineError(const std::string& path, int line, const std::string& problem);
// Parses fields[i] as a double or throws a line error naming the column.
double FieldAsDouble(const std::string& path, const TextLine& line,
                     const std::vector<std::string>& fields, size_t i);
// Throws a line error unless previous < current (seconds, or any unit in `unit`).
void RequireIncreasing(const std::string& path, const TextLine& line, double previous,
                       double current, bool has_previous);

// Shortest decimal text that parses back to exactly `value` ("0.1", "1e-20", "1403715273.2621429").
std::string FormatDouble(double value);
// Fixed notation (no exponent) with at least `min_decimals` decimals, round-tripping exactly.
std::string FormatFixed(double value, int min_decimals);

}  // namespace dfslam::io_internal

#endif  // DFSLAM_SRC_IO_TEXT_UTIL_H_
