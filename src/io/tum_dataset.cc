// TUM RGB-D benchmark layout: rgb.txt, depth.txt, association files.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "dfslam/io/datasets.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
using io_internal::TextLine;

std::string DepthTypeProblem(const cv::Mat& depth) {
  return "expected a 16-bit single-channel depth image (CV_16UC1), got " +
         std::to_string(depth.channels()) + " channel(s) of depth code " +
         std::to_string(depth.depth());
}

// Colour / depth timestamp difference above which an association line is reported.
constexpr double kAssociationWarnSeconds = 0.05;

}  // namespace

std::vector<TimedPath> ReadTumFileList(const std::string& path) {
  std::vector<TimedPath> entries;
  for (const TextLine& line : io_internal::ReadDataLines(path, "TUM file list")) {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    if (f.size() != 2) {
      io_internal::ThrowLineError(path, line.number,
                                  "expected 'timestamp path', got '" + line.text + "'");
    }
    const double t = io_internal::FieldAsDouble(path, line, f, 0);
    io_internal::RequireIncreasing(path, line, entries.empty() ? 0.0 : entries.back().timestamp, t,
                                   !entries.empty());
    entries.push_back({t, f[1]});
  }
  return entries;
}

std::vector<TumAssociation> ReadTumAssociations(const std::string& path) {
  std::vector<TumAssociation> entries;
  // Only the colour timestamp is used, as in ORB-SLAM2; a depth image far from its colour image
  // is probably a broken association, so say so (TUM's associate.py pairs within 0.02 s).
  int far_pairs = 0, first_far_line = 0;
  for (const TextLine& line : io_internal::ReadDataLines(path, "TUM association file")) {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    if (f.size() != 4) {
      io_internal::ThrowLineError(
          path, line.number,
          "expected 't_rgb rgb_path t_depth depth_path', got '" + line.text + "'");
    }
    TumAssociation a;
    a.rgb = {io_internal::FieldAsDouble(path, line, f, 0), f[1]};
    a.depth = {io_internal::FieldAsDouble(path, line, f, 2), f[3]};
    io_internal::RequireIncreasing(path, line, entries.empty() ? 0.0 : entries.back().rgb.timestamp,
                                   a.rgb.timestamp, !entries.empty());
    if (std::abs(a.depth.timestamp - a.rgb.timestamp) > kAssociationWarnSeconds &&
        far_pairs++ == 0) {
      first_far_line = line.number;
    }
    entries.push_back(a);
  }
  if (far_pairs > 0) {
    LOG(WARNING) << path << ": " << far_pairs << " line(s), the first line " << first_far_line
                 << ", pair a depth image more than " << kAssociationWarnSeconds
                 << " s from its colour image (only the colour timestamp is used)";
  }
  return entries;
}

std::vector<TumAssociation> AssociateTum(const std::vector<TimedPath>& rgb,
                                         const std::vector<TimedPath>& depth,
                                         double max_difference) {
  // Candidate pairs within the tolerance (both lists are sorted), then greedy by difference.
  struct Candidate {
    double difference;
    size_t rgb, depth;
  };
  std::vector<Candidate> candidates;
  size_t first = 0;
  for (size_t i = 0; i < rgb.size(); ++i) {
    while (first < depth.size() && depth[first].timestamp < rgb[i].timestamp - max_difference)
      ++first;
    for (size_t j = first;
         j < depth.size() && depth[j].timestamp <= rgb[i].timestamp + max_difference; ++j) {
      candidates.push_back({std::abs(depth[j].timestamp - rgb[i].timestamp), i, j});
    }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.difference < b.difference; });
  std::vector<bool> rgb_used(rgb.size(), false), depth_used(depth.size(), false);
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const Candidate& c : candidates) {
    if (rgb_used[c.rgb] || depth_used[c.depth]) continue;
    rgb_used[c.rgb] = depth_used[c.depth] = true;
    pairs.emplace_back(c.rgb, c.depth);
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<TumAssociation> result;
  result.reserve(pairs.size());
  for (const auto& [i, j] : pairs) result.push_back({rgb[i], depth[j]});
  return result;
}

TumReader::TumReader(std::string sequence_dir, bool rgbd, std::vector<TumAssociation> entries)
    : sequence_dir_(std::move(sequence_dir)), rgbd_(rgbd), entries_(std::move(entries)) {}

TumReader TumReader::Monocular(const std::string& sequence_dir) {
  RequireDirectory(sequence_dir, "TUM sequence folder");
  std::vector<TumAssociation> entries;
  for (const TimedPath& rgb : ReadTumFileList(JoinPath(sequence_dir, "rgb.txt"))) {
    entries.push_back({rgb, rgb});
  }
  return TumReader(sequence_dir, false, std::move(entries));
}

TumReader TumReader::Rgbd(const std::string& sequence_dir, const std::string& association_file) {
  RequireDirectory(sequence_dir, "TUM sequence folder");
  if (!association_file.empty()) {
    return TumReader(sequence_dir, true, ReadTumAssociations(association_file));
  }
  const std::vector<TimedPath> rgb = ReadTumFileList(JoinPath(sequence_dir, "rgb.txt"));
  const std::vector<TimedPath> depth = ReadTumFileList(JoinPath(sequence_dir, "depth.txt"));
  std::vector<TumAssociation> entries = AssociateTum(rgb, depth);
  if (entries.empty() && !rgb.empty()) {
    throw DatasetError(DescribeProblem(JoinPath(sequence_dir, "depth.txt"), "",
                                       "no depth image within 0.02 s of any entry of rgb.txt"));
  }
  if (entries.size() < rgb.size()) {
    LOG(WARNING) << sequence_dir << ": " << rgb.size() - entries.size()
                 << " rgb images have no depth image within 0.02 s and are skipped";
  }
  return TumReader(sequence_dir, true, std::move(entries));
}

double TumReader::timestamp(size_t i) const {
  CheckIndex(i, sequence_dir_);
  return entries_[i].rgb.timestamp;
}

double TumReader::depth_timestamp(size_t i) const {
  CheckIndex(i, sequence_dir_);
  return entries_[i].depth.timestamp;
}

std::string TumReader::groundtruth_path() const {
  return JoinPath(sequence_dir_, "groundtruth.txt");
}

DatasetFrame TumReader::Read(size_t i) const {
  CheckIndex(i, sequence_dir_);
  const TumAssociation& entry = entries_[i];
  DatasetFrame frame;
  frame.index = i;
  frame.timestamp = entry.rgb.timestamp;
  frame.image_path = JoinPath(sequence_dir_, entry.rgb.path);
  frame.image = ReadDatasetImage(frame.image_path, "TUM rgb image");
  if (rgbd_) {
    frame.second_path = JoinPath(sequence_dir_, entry.depth.path);
    frame.second = ReadDatasetImage(frame.second_path, "TUM depth image");
    if (frame.second.type() != CV_16UC1) {
      throw DatasetError(DescribeProblem(frame.second_path, "", DepthTypeProblem(frame.second)));
    }
  }
  return frame;
}

}  // namespace dfslam
