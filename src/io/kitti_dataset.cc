// KITTI odometry layout: sequences/XX/{times.txt, image_0/%06d.png, image_1/%06d.png}.
#include <cstdio>
#include <filesystem>

#include "dfslam/io/datasets.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;

size_t CountPngs(const std::string& dir) {
  size_t count = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".png") ++count;
  }
  if (ec) throw FileError(DescribeProblem(dir, "", "cannot list folder: " + ec.message()));
  return count;
}

std::string ImageName(size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06zu.png", i);
  return name;
}

}  // namespace

KittiReader::KittiReader(const std::string& sequence_dir, bool stereo)
    : sequence_dir_(sequence_dir), stereo_(stereo) {
  RequireDirectory(sequence_dir_, "KITTI sequence folder");
  const std::string left_dir = JoinPath(sequence_dir_, "image_0");
  RequireDirectory(left_dir, "KITTI left image folder");
  times_ = ReadKittiTimes(JoinPath(sequence_dir_, "times.txt"));
  if (stereo_) {
    const std::string right_dir = JoinPath(sequence_dir_, "image_1");
    RequireDirectory(right_dir, "KITTI right image folder");
    const size_t left = CountPngs(left_dir), right = CountPngs(right_dir);
    if (left != right) {
      throw DatasetError(DescribeProblem(sequence_dir_, "",
                                         "left/right count mismatch: image_0 has " +
                                             std::to_string(left) + " images, image_1 has " +
                                             std::to_string(right)));
    }
  }
}

double KittiReader::timestamp(size_t i) const {
  CheckIndex(i, sequence_dir_);
  return times_[i];
}

std::string KittiReader::groundtruth_path() const {
  fs::path seq = fs::path(sequence_dir_).lexically_normal();
  if (seq.filename().empty()) seq = seq.parent_path();  // trailing separator
  return (seq.parent_path().parent_path() / "poses" / (seq.filename().string() + ".txt")).string();
}

DatasetFrame KittiReader::Read(size_t i) const {
  CheckIndex(i, sequence_dir_);
  DatasetFrame frame;
  frame.index = i;
  frame.timestamp = times_[i];
  frame.image_path = JoinPath(sequence_dir_, "image_0/" + ImageName(i));
  frame.image = ReadDatasetImage(frame.image_path, "KITTI left image");
  if (stereo_) {
    frame.second_path = JoinPath(sequence_dir_, "image_1/" + ImageName(i));
    frame.second = ReadDatasetImage(frame.second_path, "KITTI right image");
  }
  return frame;
}

}  // namespace dfslam
