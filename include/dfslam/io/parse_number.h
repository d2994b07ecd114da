// Strict whole-string number parsing, for settings, data files and command-line options.
#pragma once

#include <cstdint>
#include <string>

namespace dfslam {

// Whole-string parses (a leading '+' is accepted); false on empty text, any trailing garbage,
// overflow, or a non-finite double. `value` is left unchanged on failure.
bool ParseDouble(const std::string& s, double* value);
bool ParseInt64(const std::string& s, int64_t* value);
bool ParseInt(const std::string& s, int* value);

}  // namespace dfslam
