// EuRoC MAV layout (ASL format): mav0/camN/data.csv + data/*.png + sensor.yaml.
#include <filesystem>
#include <map>
#include <sstream>

#include "dfslam/io/datasets.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;
using io_internal::TextLine;

// --- sensor.yaml -----------------------------------------------------------------------------
// The files are YAML 1.0 with a `%YAML:1.0` directive, a nested `T_BS:` map and bracketed lists
// spanning several lines; cv::FileStorage rejects some of them, so they get this small reader of
// the subset they use: "key: value", one level of indented children ("T_BS.data"), lists.
struct YamlValue {
  std::string text;  // value without comments; lists keep their brackets
  int line = 0;
};
using FlatYaml = std::map<std::string, YamlValue>;

std::string StripComment(const std::string& line) {
  for (size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t'))
      return line.substr(0, i);
  }
  return line;
}

FlatYaml ParseFlatYaml(const std::string& path) {
  RequireFile(path, "EuRoC sensor.yaml");
  std::istringstream in(ReadFileToString(path));
  FlatYaml values;
  std::string raw, parent, pending_key;
  int number = 0;
  while (std::getline(in, raw)) {
    ++number;
    const std::string text = io_internal::Trim(StripComment(raw));
    if (text.empty() || text[0] == '%' || text == "---") continue;
    if (!pending_key.empty()) {  // continuation of a multi-line list
      values[pending_key].text += " " + text;
      if (text.find(']') != std::string::npos) pending_key.clear();
      continue;
    }
    const size_t colon = text.find(':');
    if (colon == std::string::npos) {
      io_internal::ThrowLineError(path, number, "expected 'key: value', got '" + text + "'");
    }
    const std::string key = io_internal::Trim(text.substr(0, colon));
    std::string value = io_internal::Trim(text.substr(colon + 1));
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
        value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    // Indented keys under a key with an empty value (T_BS: cols/rows/data) become "T_BS.data".
    const bool indented = raw.find_first_not_of(" \t") > 0;
    if (indented && parent.empty()) {
      io_internal::ThrowLineError(path, number, "indented key '" + key + "' has no parent key");
    }
    std::string full = key;
    if (indented) full.insert(0, parent + ".");  // "T_BS.data"
    if (!indented) parent = value.empty() ? key : "";
    if (value.empty()) continue;
    values[full] = {value, number};
    if (value.front() == '[' && value.find(']') == std::string::npos) pending_key = full;
  }
  if (!pending_key.empty()) {
    throw DatasetError(DescribeProblem(path, pending_key, "list is not closed by ']'"));
  }
  return values;
}

const YamlValue& RequireKey(const std::string& path, const FlatYaml& yaml, const std::string& key) {
  const auto it = yaml.find(key);
  if (it == yaml.end()) throw DatasetError(DescribeProblem(path, key, "required key is missing"));
  return it->second;
}

std::vector<double> NumberList(const std::string& path, const FlatYaml& yaml,
                               const std::string& key, size_t min_count, size_t max_count) {
  const YamlValue& v = RequireKey(path, yaml, key);
  const std::string where = key + " (line " + std::to_string(v.line) + ")";
  std::string text = io_internal::Trim(v.text);
  if (text.size() < 2 || text.front() != '[' || text.back() != ']') {
    throw DatasetError(
        DescribeProblem(path, where, "expected a list [a, b, ...], got '" + text + "'"));
  }
  std::vector<double> numbers;
  for (const std::string& field : io_internal::SplitOn(text.substr(1, text.size() - 2), ',')) {
    double x = 0.0;
    if (!io_internal::ParseDouble(field, &x)) {
      throw DatasetError(DescribeProblem(path, where, "expected a number, got '" + field + "'"));
    }
    numbers.push_back(x);
  }
  if (numbers.size() < min_count || numbers.size() > max_count) {
    throw DatasetError(
        DescribeProblem(path, where,
                        "expected " + std::to_string(min_count) +
                            (max_count != min_count ? " to " + std::to_string(max_count) : "") +
                            " numbers, got " + std::to_string(numbers.size())));
  }
  return numbers;
}

double Number(const std::string& path, const FlatYaml& yaml, const std::string& key) {
  const YamlValue& v = RequireKey(path, yaml, key);
  double x = 0.0;
  if (!io_internal::ParseDouble(v.text, &x)) {
    throw DatasetError(DescribeProblem(path, key + " (line " + std::to_string(v.line) + ")",
                                       "expected a number, got '" + v.text + "'"));
  }
  return x;
}

Rigid3d BodyFromSensor(const std::string& path, const FlatYaml& yaml) {
  const std::vector<double> data = NumberList(path, yaml, "T_BS.data", 16, 16);
  for (const char* dim : {"T_BS.rows", "T_BS.cols"}) {
    if (yaml.count(dim) && Number(path, yaml, dim) != 4.0) {
      throw DatasetError(DescribeProblem(path, dim, "expected 4 (T_BS is a 4x4 matrix)"));
    }
  }
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = data[static_cast<size_t>(i)];
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
      r.determinant() < 0.0 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    throw DatasetError(
        DescribeProblem(path, "T_BS.data", "expected a rigid 4x4 transform [R t; 0 0 0 1]"));
  }
  return Rigid3d::FromMatrix(m);
}

// --- data.csv ---------------------------------------------------------------------------------
struct CamEntry {
  int64_t ns = 0;
  std::string file;
  int line = 0;
};

std::vector<CamEntry> ReadCamCsv(const std::string& path) {
  std::vector<CamEntry> entries;
  for (const TextLine& line : io_internal::ReadDataLines(path, "EuRoC camera index")) {
    const std::vector<std::string> f = io_internal::SplitOn(line.text, ',');
    int64_t ns = 0;
    if (f.size() != 2 || !io_internal::ParseInt64(f[0], &ns) || ns < 0 || f[1].empty()) {
      io_internal::ThrowLineError(path, line.number,
                                  "expected 'timestamp [ns],filename', got '" + line.text + "'");
    }
    if (!entries.empty() && ns <= entries.back().ns) {
      io_internal::ThrowLineError(path, line.number,
                                  "timestamp " + std::to_string(ns) +
                                      " ns does not increase (previous " +
                                      std::to_string(entries.back().ns) + ")");
    }
    entries.push_back({ns, f[1], line.number});
  }
  return entries;
}

std::optional<EurocCameraSensor> ReadSensorIfPresent(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  return ReadEurocCameraSensor(path);
}

// Pairs cam1 with cam0 by equal timestamps; see the header for the rules.
std::vector<CamEntry> PairRight(const std::string& left_csv, const std::vector<CamEntry>& left,
                                const std::string& right_csv, const std::vector<CamEntry>& right) {
  std::vector<CamEntry> inside;
  for (const CamEntry& e : right) {
    if (!left.empty() && e.ns >= left.front().ns && e.ns <= left.back().ns) inside.push_back(e);
  }
  if (inside.size() != right.size()) {
    LOG(INFO) << right_csv << ": " << right.size() - inside.size()
              << " entries outside cam0's time span ignored";
  }
  for (size_t i = 0; i < std::min(left.size(), inside.size()); ++i) {
    if (left[i].ns != inside[i].ns) {
      const bool left_first = left[i].ns < inside[i].ns;
      const CamEntry& lone = left_first ? left[i] : inside[i];
      throw DatasetError(
          DescribeProblem(left_first ? left_csv : right_csv, "line " + std::to_string(lone.line),
                          "timestamp " + std::to_string(lone.ns) + " ns has no partner in " +
                              (left_first ? right_csv : left_csv) + " (left/right mismatch)"));
    }
  }
  if (left.size() != inside.size()) {
    throw DatasetError(DescribeProblem(left_csv, "",
                                       "left/right count mismatch: " + std::to_string(left.size()) +
                                           " cam0 frames, " + std::to_string(inside.size()) +
                                           " cam1 frames in " + right_csv));
  }
  return inside;
}

}  // namespace

EurocCameraSensor ReadEurocCameraSensor(const std::string& path) {
  const FlatYaml yaml = ParseFlatYaml(path);
  EurocCameraSensor sensor;
  sensor.body_from_sensor = BodyFromSensor(path, yaml);
  sensor.camera_model = RequireKey(path, yaml, "camera_model").text;
  if (sensor.camera_model != "pinhole") {
    throw DatasetError(DescribeProblem(
        path, "camera_model", "only 'pinhole' is supported, got '" + sensor.camera_model + "'"));
  }
  sensor.distortion_model = RequireKey(path, yaml, "distortion_model").text;
  if (sensor.distortion_model != "radial-tangential") {
    throw DatasetError(DescribeProblem(
        path, "distortion_model",
        "only 'radial-tangential' is supported, got '" + sensor.distortion_model + "'"));
  }
  const std::vector<double> k = NumberList(path, yaml, "intrinsics", 4, 4);
  const std::vector<double> d = NumberList(path, yaml, "distortion_coefficients", 4, 5);
  const std::vector<double> size = NumberList(path, yaml, "resolution", 2, 2);
  Camera& cam = sensor.camera;
  cam.fx = k[0];
  cam.fy = k[1];
  cam.cx = k[2];
  cam.cy = k[3];
  for (size_t i = 0; i < d.size(); ++i) cam.distortion[i] = d[i];
  cam.width = static_cast<int>(size[0]);
  cam.height = static_cast<int>(size[1]);
  std::string why;
  if (size[0] != cam.width || size[1] != cam.height || !cam.Check(&why)) {
    throw DatasetError(DescribeProblem(path, "intrinsics/resolution",
                                       why.empty() ? "resolution must be integers" : why));
  }
  sensor.rate_hz = Number(path, yaml, "rate_hz");
  if (!(sensor.rate_hz > 0.0))
    throw DatasetError(DescribeProblem(path, "rate_hz", "expected a number > 0"));
  return sensor;
}

Rigid3d ReadEurocBodyFromSensor(const std::string& path) {
  return BodyFromSensor(path, ParseFlatYaml(path));
}

EurocReader::EurocReader(const std::string& root, bool stereo) : stereo_(stereo) {
  std::error_code ec;
  if (fs::is_directory(JoinPath(root, "mav0"), ec)) {
    mav0_ = JoinPath(root, "mav0");
  } else if (fs::is_directory(JoinPath(root, "cam0"), ec)) {
    mav0_ = root;
  } else {
    RequireDirectory(root, "EuRoC sequence folder");
    throw FileError(DescribeProblem(root, "", "EuRoC sequence folder has neither mav0/ nor cam0/"));
  }
  const std::string left_csv = JoinPath(mav0_, "cam0/data.csv");
  const std::vector<CamEntry> left = ReadCamCsv(left_csv);
  cam0_ = ReadSensorIfPresent(JoinPath(mav0_, "cam0/sensor.yaml"));
  std::vector<CamEntry> right;
  if (stereo_) {
    const std::string right_csv = JoinPath(mav0_, "cam1/data.csv");
    right = PairRight(left_csv, left, right_csv, ReadCamCsv(right_csv));
    cam1_ = ReadSensorIfPresent(JoinPath(mav0_, "cam1/sensor.yaml"));
  }
  for (size_t i = 0; i < left.size(); ++i) {
    timestamps_ns_.push_back(left[i].ns);
    left_files_.push_back(left[i].file);
    if (stereo_) right_files_.push_back(right[i].file);
  }
}

double EurocReader::timestamp(size_t i) const { return NanosecondsToSeconds(timestamp_ns(i)); }

int64_t EurocReader::timestamp_ns(size_t i) const {
  CheckIndex(i, mav0_);
  return timestamps_ns_[i];
}

std::string EurocReader::groundtruth_path() const {
  return JoinPath(mav0_, "state_groundtruth_estimate0/data.csv");
}

DatasetFrame EurocReader::Read(size_t i) const {
  CheckIndex(i, mav0_);
  DatasetFrame frame;
  frame.index = i;
  frame.timestamp = NanosecondsToSeconds(timestamps_ns_[i]);
  frame.image_path = JoinPath(mav0_, "cam0/data/" + left_files_[i]);
  frame.image = ReadDatasetImage(frame.image_path, "EuRoC cam0 image");
  if (stereo_) {
    frame.second_path = JoinPath(mav0_, "cam1/data/" + right_files_[i]);
    frame.second = ReadDatasetImage(frame.second_path, "EuRoC cam1 image");
  }
  return frame;
}

}  // namespace dfslam
