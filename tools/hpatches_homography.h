// HPatches' homography files H_1_k, read by dfslam_descbench and dfslam_make_patches
// (tool-only code, header-only so that the feature tests can check it).
#ifndef DFSLAM_TOOLS_HPATCHES_HOMOGRAPHY_H_
#define DFSLAM_TOOLS_HPATCHES_HOMOGRAPHY_H_

#include <fstream>
#include <opencv2/core.hpp>
#include <string>

#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"

namespace dfslam {

// Exactly nine finite numbers (row-major 3x3, mapping image-1 pixels to image-k pixels),
// separated by whitespace (spaces, tabs, line breaks). Throws FileError when `path` cannot be
// opened, DatasetError naming `path` (and the value) for fewer or more than nine values or a
// value that is not a finite number ("1.0abc", "1,0", "nan").
inline cv::Matx33d ReadHPatchesHomography(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(DescribeProblem(path, "", "cannot open the homography file"));
  constexpr const char* kExpected = "expected 9 numbers (a row-major 3x3 homography)";
  cv::Matx33d h;
  int count = 0;
  for (std::string token; in >> token; ++count) {
    if (count == 9) {
      throw DatasetError(DescribeProblem(
          path, "", std::string(kExpected) + ", found more (unexpected '" + token + "')"));
    }
    if (!ParseDouble(token, &h.val[count])) {
      throw DatasetError(DescribeProblem(path, "value " + std::to_string(count + 1),
                                         "expected a finite number, got '" + token + "'"));
    }
  }
  if (in.bad()) throw FileError(DescribeProblem(path, "", "read error"));
  if (count < 9) {
    throw DatasetError(
        DescribeProblem(path, "", std::string(kExpected) + ", found " + std::to_string(count)));
  }
  return h;
}

}  // namespace dfslam

#endif  // DFSLAM_TOOLS_HPATCHES_HOMOGRAPHY_H_
