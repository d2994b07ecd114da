#include "dfslam/util/error.h"

namespace dfslam {

std::string DescribeProblem(const std::string& file, const std::string& field,
                            const std::string& problem) {
  std::string message;
  if (!file.empty()) message += file + ": ";
  if (!field.empty()) message += field + ": ";
  message += problem;
  return message;
}

}  // namespace dfslam
