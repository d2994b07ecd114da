// Typed exceptions for everything a user can get wrong (paths, files, settings, models,
// vocabularies, datasets). Invariants of the code itself use CHECK/DCHECK instead.
//
// Every message names the file, the field (key, line, column, ...) and what was expected,
// so that an example binary can print it and exit non-zero without further context.
#ifndef DFSLAM_UTIL_ERROR_H_
#define DFSLAM_UTIL_ERROR_H_

#include <stdexcept>
#include <string>

namespace dfslam {

// Base of all dfslam exceptions.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A file or folder is missing, unreadable, truncated or corrupt.
class FileError : public Error {
 public:
  using Error::Error;
};

// A settings value is missing, malformed or out of range.
class SettingsError : public Error {
 public:
  using Error::Error;
};

// A dataset is malformed (bad line, timestamps out of order, missing images).
class DatasetError : public Error {
 public:
  using Error::Error;
};

// A model or vocabulary does not match what the configuration expects.
class ModelError : public Error {
 public:
  using Error::Error;
};

// An argument passed to an API is invalid (e.g. an empty image).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// "<file>: <field>: <problem>" with empty parts left out.
std::string DescribeProblem(const std::string& file, const std::string& field,
                            const std::string& problem);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_ERROR_H_
