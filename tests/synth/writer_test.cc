#include "dfslam/synth/writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "dfslam/util/error.h"
#include "testing/test_support.h"

namespace dfslam::synth {
namespace {

namespace fs = std::filesystem;

// Non-comment lines of a text file, split on `separator` (whitespace when 0).
std::vector<std::vector<std::string>> ReadRows(const std::string& path, char separator = 0) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    if (separator == 0) {
      while (ss >> f) fields.push_back(f);
    } else {
      while (std::getline(ss, f, separator)) fields.push_back(f);
    }
    rows.push_back(fields);
  }
  return rows;
}

SequenceSpec Small(const std::string& name, int frames) {
  SequenceSpec spec = GetSuiteSequence(name);
  spec.num_frames = frames;
  spec.scene.room_size = Eigen::Vector3d(4.5, 4.0, 2.6);
  spec.scene.corridor_size = Eigen::Vector3d(8.0, 2.8, 2.7);
  return spec;
}

TEST(Writer, TumLayoutIsComplete) {
  dfslam::testing::TempDir dir;
  const SequenceSpec spec = Small("tum_handheld", 6);
  int last_progress = 0;
  RenderSequenceToFolder(spec, dir.path(), WriteOptions(), [&](int done, int total) {
    EXPECT_EQ(done, last_progress + 1);
    EXPECT_EQ(total, 6);
    last_progress = done;
  });
  EXPECT_EQ(last_progress, 6);
  const auto rgb = ReadRows(dir.File("rgb.txt")), depth = ReadRows(dir.File("depth.txt"));
  const auto assoc = ReadRows(dir.File("associations.txt")),
             gt = ReadRows(dir.File("groundtruth.txt"));
  ASSERT_EQ(rgb.size(), 6u);
  ASSERT_EQ(depth.size(), 6u);
  ASSERT_EQ(assoc.size(), 6u);
  ASSERT_EQ(gt.size(), 6u);
  const SyntheticSequence seq(spec);
  double previous = 0.0;
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(rgb[i].size(), 2u);
    ASSERT_EQ(assoc[i].size(), 4u);
    ASSERT_EQ(gt[i].size(), 8u);
    EXPECT_EQ(assoc[i][0], rgb[i][0]);
    EXPECT_EQ(assoc[i][1], rgb[i][1]);
    EXPECT_EQ(assoc[i][3], depth[i][1]);
    EXPECT_EQ(rgb[i][1], "rgb/" + rgb[i][0] + ".png");
    const double t = std::stod(rgb[i][0]);
    EXPECT_GT(t, previous);
    if (i > 0) {
      EXPECT_NEAR(t - previous, 1.0 / 30.0, 2e-6);
    }
    previous = t;
    EXPECT_EQ(gt[i][0], rgb[i][0]);
    const Rigid3d pose = seq.WorldFromCam(i);
    EXPECT_NEAR(std::stod(gt[i][1]), pose.translation.x(), 1e-8);
    EXPECT_NEAR(std::stod(gt[i][3]), pose.translation.z(), 1e-8);
    const Eigen::Quaterniond q(std::stod(gt[i][7]), std::stod(gt[i][4]), std::stod(gt[i][5]),
                               std::stod(gt[i][6]));
    EXPECT_LT(RotationAngle(q.conjugate() * pose.rotation), 1e-7);
    const cv::Mat image = cv::imread(dir.File(rgb[i][1]), cv::IMREAD_UNCHANGED);
    const cv::Mat d = cv::imread(dir.File(depth[i][1]), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(image.type(), CV_8UC3);
    ASSERT_EQ(image.size(), cv::Size(640, 480));
    ASSERT_EQ(d.type(), CV_16UC1);
    if (i == 5) {
      const SyntheticFrame f = seq.RenderFrame(i);
      EXPECT_EQ(cv::norm(image, f.image, cv::NORM_INF), 0.0);
      EXPECT_EQ(cv::norm(d, f.depth_tum, cv::NORM_INF), 0.0);
    }
  }
  // ORB-SLAM2 settings, readable by cv::FileStorage.
  cv::FileStorage settings(dir.File("settings.yaml"), cv::FileStorage::READ);
  ASSERT_TRUE(settings.isOpened());
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["Camera.fx"]), 525.0);
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["Camera.cx"]), 319.5);
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["Camera.k1"]), 0.0);
  EXPECT_EQ(static_cast<int>(settings["Camera.width"]), 640);
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["Camera.fps"]), 30.0);
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["Camera.bf"]), 40.0);
  EXPECT_DOUBLE_EQ(static_cast<double>(settings["DepthMapFactor"]), 5000.0);
  EXPECT_EQ(static_cast<int>(settings["ORBextractor.nFeatures"]), 1000);
  EXPECT_EQ(static_cast<int>(settings["ORBextractor.iniThFAST"]), 20);
  EXPECT_EQ(static_cast<int>(settings["ORBextractor.minThFAST"]), 7);
}

TEST(Writer, EurocLayoutIsComplete) {
  dfslam::testing::TempDir dir;
  SequenceSpec spec = Small("euroc_corridor", 5);
  spec.write_depth = true;
  RenderSequenceToFolder(spec, dir.path(), WriteOptions());
  const auto cam0 = ReadRows(dir.File("mav0/cam0/data.csv"), ',');
  const auto cam1 = ReadRows(dir.File("mav0/cam1/data.csv"), ',');
  const auto depth0 = ReadRows(dir.File("mav0/depth0/data.csv"), ',');
  const auto gt = ReadRows(dir.File("mav0/state_groundtruth_estimate0/data.csv"), ',');
  const auto times = ReadRows(dir.File("timestamps.txt"));
  ASSERT_EQ(cam0.size(), 5u);
  ASSERT_EQ(cam1.size(), 5u);
  ASSERT_EQ(depth0.size(), 5u);
  ASSERT_EQ(gt.size(), 5u);
  ASSERT_EQ(times.size(), 5u);
  std::ifstream header(dir.File("mav0/cam0/data.csv"));
  std::string first;
  std::getline(header, first);
  EXPECT_EQ(first, "#timestamp [ns],filename");
  const SyntheticSequence seq(spec);
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(cam0[i].size(), 2u);
    const int64_t ns = std::stoll(cam0[i][0]);
    EXPECT_EQ(ns, spec.TimestampNs(i));
    if (i > 0) {
      EXPECT_EQ(ns - std::stoll(cam0[i - 1][0]), 50000000);
    }
    EXPECT_EQ(cam0[i][1], cam0[i][0] + ".png");
    EXPECT_EQ(cam1[i], cam0[i]);
    EXPECT_EQ(times[i][0], cam0[i][0]);
    ASSERT_EQ(gt[i].size(), 17u);
    EXPECT_EQ(gt[i][0], cam0[i][0]);
    const Rigid3d pose = seq.WorldFromCam(i);  // body = cam0
    EXPECT_NEAR(std::stod(gt[i][1]), pose.translation.x(), 1e-8);
    const Eigen::Quaterniond q(std::stod(gt[i][4]), std::stod(gt[i][5]), std::stod(gt[i][6]),
                               std::stod(gt[i][7]));
    EXPECT_LT(RotationAngle(q.conjugate() * pose.rotation), 1e-7);
    const Eigen::Vector3d v(std::stod(gt[i][8]), std::stod(gt[i][9]), std::stod(gt[i][10]));
    EXPECT_LT((v - seq.motion().Velocity(spec.FrameTime(i))).norm(), 1e-6);
    for (const char* cam : {"cam0", "cam1"}) {
      const cv::Mat image = cv::imread(dir.File(std::string("mav0/") + cam + "/data/" + cam0[i][1]),
                                       cv::IMREAD_UNCHANGED);
      ASSERT_EQ(image.type(), CV_8UC1) << cam;
      ASSERT_EQ(image.size(), cv::Size(752, 480)) << cam;
    }
  }
  for (const char* cam : {"cam0", "cam1"}) {
    cv::FileStorage sensor(dir.File(std::string("mav0/") + cam + "/sensor.yaml"),
                           cv::FileStorage::READ);
    ASSERT_TRUE(sensor.isOpened()) << cam;
    std::vector<double> t_bs, intrinsics, distortion, resolution;
    sensor["T_BS"]["data"] >> t_bs;
    sensor["intrinsics"] >> intrinsics;
    sensor["distortion_coefficients"] >> distortion;
    sensor["resolution"] >> resolution;
    ASSERT_EQ(t_bs.size(), 16u);
    EXPECT_DOUBLE_EQ(t_bs[0], 1.0);
    EXPECT_DOUBLE_EQ(t_bs[3], std::string(cam) == "cam0" ? 0.0 : 0.11);
    EXPECT_EQ(intrinsics, (std::vector<double>{458.0, 458.0, 367.5, 248.5}));
    EXPECT_EQ(distortion, (std::vector<double>{0, 0, 0, 0}));
    EXPECT_EQ(resolution, (std::vector<double>{752, 480}));
    EXPECT_DOUBLE_EQ(static_cast<double>(sensor["rate_hz"]), 20.0);
  }
  cv::FileStorage settings(dir.File("settings.yaml"), cv::FileStorage::READ);
  ASSERT_TRUE(settings.isOpened());
  EXPECT_NEAR(static_cast<double>(settings["Camera.bf"]), 458.0 * 0.11, 1e-9);
  EXPECT_EQ(static_cast<int>(settings["ORBextractor.nFeatures"]), 1200);
  cv::Mat p;
  settings["RIGHT.P"] >> p;
  ASSERT_EQ(p.size(), cv::Size(4, 3));
  EXPECT_NEAR(p.at<double>(0, 3), -458.0 * 0.11, 1e-9);
}

TEST(Writer, RefusesANonEmptyFolderUnlessOverwrite) {
  dfslam::testing::TempDir dir;
  const std::string precious = dir.File("precious.txt");
  dfslam::testing::WriteTextFile(precious, "user data");
  const SequenceSpec spec = Small("tum_rotation", 2);
  EXPECT_THROW(RenderSequenceToFolder(spec, dir.path(), WriteOptions()), FileError);
  EXPECT_FALSE(fs::exists(dir.File("rgb.txt")));
  WriteOptions overwrite;
  overwrite.overwrite = true;
  RenderSequenceToFolder(spec, dir.path(), overwrite);
  EXPECT_TRUE(fs::exists(dir.File("rgb.txt")));
  std::ifstream in(precious);
  std::string content;
  std::getline(in, content);
  EXPECT_EQ(content, "user data");  // nothing is deleted
  // A file where the folder should be is an error too.
  EXPECT_THROW(RenderSequenceToFolder(spec, precious, overwrite), FileError);
}

TEST(Writer, FormatsTumTimestampsWithMicroseconds) {
  EXPECT_EQ(FormatTumTimestamp(1305031102175304000), "1305031102.175304");
  EXPECT_EQ(FormatTumTimestamp(1305031102999999600), "1305031103.000000");
  EXPECT_EQ(FormatTumTimestamp(5000), "0.000005");
}

}  // namespace
}  // namespace dfslam::synth
