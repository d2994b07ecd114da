#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "dfslam/io/datasets.h"
#include "dfslam/util/error.h"

namespace dfslam {

bool DatasetReader::Next(DatasetFrame* frame) {
  if (next_ >= size()) return false;
  *frame = Read(next_);
  ++next_;
  return true;
}

std::vector<double> DatasetReader::timestamps() const {
  std::vector<double> times(size());
  for (size_t i = 0; i < times.size(); ++i) times[i] = timestamp(i);
  return times;
}

void DatasetReader::CheckIndex(size_t i, const std::string& what) const {
  if (i >= size()) {
    throw InvalidArgument(what + ": frame index " + std::to_string(i) + " out of range (" +
                          std::to_string(size()) + " frames)");
  }
}

cv::Mat ReadDatasetImage(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw DatasetError(DescribeProblem(path, "", what + " does not exist"));
  }
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw DatasetError(DescribeProblem(path, "", "cannot read or decode " + what));
  return image;
}

}  // namespace dfslam
