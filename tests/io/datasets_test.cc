#include "dfslam/io/datasets.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// A tiny image whose pixel (0, 0) encodes `tag`, so tests can tell which file was read.
void WriteImage(const std::string& path, int tag, int type = CV_8UC1) {
  MakeDirectories(fs::path(path).parent_path().string());
  cv::Mat image(6, 8, type, cv::Scalar::all(0));
  if (type == CV_16UC1) {
    image.at<uint16_t>(0, 0) = static_cast<uint16_t>(1000 + tag);
  } else if (type == CV_8UC3) {
    image.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<uint8_t>(tag), 0, 0);
  } else {
    image.at<uint8_t>(0, 0) = static_cast<uint8_t>(tag);
  }
  ASSERT_TRUE(cv::imwrite(path, image));
}

class TumTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string rgb =
        "# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n";
    std::string depth = "# depth maps\n# timestamp filename\n";
    for (int i = 0; i < 4; ++i) {
      const std::string t_rgb = "1305031102." + std::to_string(175304 + 33333 * i);
      const std::string t_depth = "1305031102." + std::to_string(160407 + 33333 * i);
      rgb += t_rgb + " rgb/" + t_rgb + ".png\n";
      depth += t_depth + " depth/" + t_depth + ".png\n";
      WriteImage(dir_.File("rgb/" + t_rgb + ".png"), i, CV_8UC3);
      WriteImage(dir_.File("depth/" + t_depth + ".png"), i, CV_16UC1);
      association_ += t_rgb + " rgb/" + t_rgb + ".png " + t_depth + " depth/" + t_depth + ".png\n";
    }
    testing::WriteTextFile(dir_.File("rgb.txt"), rgb);
    testing::WriteTextFile(dir_.File("depth.txt"), depth);
    testing::WriteTextFile(dir_.File("associations.txt"), association_);
  }
  testing::TempDir dir_;
  std::string association_;
};

TEST_F(TumTest, Monocular) {
  TumReader reader = TumReader::Monocular(dir_.path());
  EXPECT_EQ(reader.sensor(), SensorType::kMonocular);
  ASSERT_EQ(reader.size(), 4u);
  EXPECT_DOUBLE_EQ(reader.timestamp(1), 1305031102.208637);
  DatasetFrame frame;
  int count = 0;
  while (reader.Next(&frame)) {
    EXPECT_EQ(frame.index, static_cast<size_t>(count));
    EXPECT_EQ(frame.image.type(), CV_8UC3);
    EXPECT_EQ(frame.image.at<cv::Vec3b>(0, 0)[0], count);
    EXPECT_TRUE(frame.second.empty());
    EXPECT_THAT(frame.image_path, HasSubstr("rgb/1305031102."));
    ++count;
  }
  EXPECT_EQ(count, 4);
  EXPECT_THROW(reader.Read(4), InvalidArgument);
  EXPECT_EQ(reader.groundtruth_path(), JoinPath(dir_.path(), "groundtruth.txt"));
}

TEST_F(TumTest, RgbdFromAssociationFileAndFromLists) {
  for (const std::string& association : {dir_.File("associations.txt"), std::string()}) {
    SCOPED_TRACE(association);
    const TumReader reader = TumReader::Rgbd(dir_.path(), association);
    EXPECT_EQ(reader.sensor(), SensorType::kRgbd);
    ASSERT_EQ(reader.size(), 4u);
    const DatasetFrame frame = reader.Read(2);
    EXPECT_EQ(frame.second.type(), CV_16UC1);
    EXPECT_EQ(frame.second.at<uint16_t>(0, 0), 1002);  // raw depth, not scaled
    EXPECT_EQ(frame.image.at<cv::Vec3b>(0, 0)[0], 2);
    EXPECT_DOUBLE_EQ(reader.depth_timestamp(2), 1305031102.227073);
  }
}

TEST(TumAssociateTest, GreedyNearestWithinTolerance) {
  const std::vector<TimedPath> rgb = {{1.00, "a"}, {1.03, "b"}, {1.06, "c"}, {2.0, "d"}};
  const std::vector<TimedPath> depth = {{0.995, "A"}, {1.035, "B"}, {1.041, "B2"}, {1.065, "C"}};
  const std::vector<TumAssociation> pairs = AssociateTum(rgb, depth, 0.02);
  ASSERT_EQ(pairs.size(), 3u);  // "d" has no depth within 0.02 s
  EXPECT_EQ(pairs[0].depth.path, "A");
  EXPECT_EQ(pairs[1].depth.path, "B");
  EXPECT_EQ(pairs[2].depth.path, "C");
}

TEST_F(TumTest, Errors) {
  // Missing folder and index file.
  EXPECT_THAT([&] { TumReader::Monocular(dir_.File("nope")); },
              ThrowsMessage<FileError>(AllOf(HasSubstr("nope"), HasSubstr("does not exist"))));
  fs::remove(dir_.File("rgb.txt"));
  EXPECT_THAT([&] { TumReader::Monocular(dir_.path()); },
              ThrowsMessage<FileError>(AllOf(HasSubstr("rgb.txt"), HasSubstr("does not exist"))));
  // Malformed line, timestamps going backwards or repeating.
  testing::WriteTextFile(dir_.File("rgb.txt"), "# h\n1.0 rgb/a.png\n2.0\n");
  EXPECT_THAT([&] { TumReader::Monocular(dir_.path()); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr("rgb.txt"), HasSubstr("line 3"))));
  testing::WriteTextFile(dir_.File("rgb.txt"), "2.0 rgb/a.png\n1.0 rgb/b.png\n");
  EXPECT_THAT(
      [&] { TumReader::Monocular(dir_.path()); },
      ThrowsMessage<DatasetError>(AllOf(HasSubstr("line 2"), HasSubstr("does not increase"))));
  testing::WriteTextFile(dir_.File("rgb.txt"), "2.0 rgb/a.png\n2.0 rgb/b.png\n");
  EXPECT_THAT(
      [&] { TumReader::Monocular(dir_.path()); },
      ThrowsMessage<DatasetError>(AllOf(HasSubstr("line 2"), HasSubstr("does not increase"))));
  testing::WriteTextFile(dir_.File("rgb.txt"), "abc rgb/a.png\n");
  EXPECT_THAT(
      [&] { TumReader::Monocular(dir_.path()); },
      ThrowsMessage<DatasetError>(AllOf(HasSubstr("line 1"), HasSubstr("expected a number"))));
  testing::WriteTextFile(dir_.File("assoc_bad.txt"), "1.0 rgb/a.png 1.0\n");
  EXPECT_THAT([&] { TumReader::Rgbd(dir_.path(), dir_.File("assoc_bad.txt")); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr("assoc_bad.txt"), HasSubstr("line 1"))));
  // Missing and unreadable images are reported when read, naming the image.
  testing::WriteTextFile(dir_.File("rgb.txt"), "1.0 rgb/missing.png\n2.0 rgb/garbage.png\n");
  testing::WriteTextFile(dir_.File("rgb/garbage.png"), "not a png");
  const TumReader reader = TumReader::Monocular(dir_.path());
  ASSERT_EQ(reader.size(), 2u);
  EXPECT_THAT([&] { reader.Read(0); },
              ThrowsMessage<DatasetError>(
                  AllOf(HasSubstr("rgb/missing.png"), HasSubstr("does not exist"))));
  EXPECT_THAT(
      [&] { reader.Read(1); },
      ThrowsMessage<DatasetError>(AllOf(HasSubstr("rgb/garbage.png"), HasSubstr("cannot read"))));
  // A depth image that is not 16-bit.
  const std::string first = association_.substr(0, association_.find('\n'));
  const std::string t_depth = first.substr(first.rfind("depth/") + 6, 17);
  WriteImage(dir_.File("depth/" + t_depth + ".png"), 0, CV_8UC1);
  EXPECT_THAT([&] { TumReader::Rgbd(dir_.path(), dir_.File("associations.txt")).Read(0); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr(t_depth), HasSubstr("CV_16UC1"))));
}

// A EuRoC layout: mav0/cam0, cam1 with data.csv, sensor.yaml and images.
class EurocTest : public ::testing::Test {
 protected:
  static constexpr int64_t kStart = 1403715273262142976LL;
  static constexpr int64_t kStep = 50000000LL;

  void SetUp() override {
    mav0_ = dir_.File("V1_01/mav0");
    for (const char* cam : {"cam0", "cam1"}) {
      std::string csv = "#timestamp [ns],filename\n";
      const int n = std::string(cam) == "cam1" ? 7 : 5;  // cam1 runs past cam0's end
      for (int i = 0; i < n; ++i) {
        const std::string name = std::to_string(kStart + i * kStep) + ".png";
        csv +=
            std::to_string(kStart + i * kStep) + "," + name + "\r\n";  // CRLF as some copies have
        if (i < 5) WriteImage(mav0_ + "/" + cam + "/data/" + name, i + (cam[3] == '1' ? 100 : 0));
      }
      testing::WriteTextFile(mav0_ + "/" + cam + "/data.csv", csv);
      testing::WriteTextFile(mav0_ + "/" + cam + "/sensor.yaml", SensorYaml(cam[3] == '1'));
    }
  }

  static std::string SensorYaml(bool cam1) {
    return std::string(
               "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
               "comment: VI-Sensor cam0 (MT9M034)\n\n# Sensor extrinsics wrt. the body-frame.\n"
               "T_BS:\n  cols: 4\n  rows: 4\n") +
           (cam1
                ? "  data: [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,\n"
                  "         0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,\n"
                  "        -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,\n"
                  "         0.0, 0.0, 0.0, 1.0]\n"
                : "  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n"
                  "         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n"
                  "        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n"
                  "         0.0, 0.0, 0.0, 1.0]\n") +
           "\n# Camera specific definitions.\nrate_hz: 20\nresolution: [752, 480]\n"
           "camera_model: pinhole\nintrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, "
           "cv\n"
           "distortion_model: radial-tangential\n"
           "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n";
  }

  testing::TempDir dir_;
  std::string mav0_;
};

TEST_F(EurocTest, MonocularAndStereo) {
  const EurocReader mono(dir_.File("V1_01"), false);
  EXPECT_EQ(mono.sensor(), SensorType::kMonocular);
  ASSERT_EQ(mono.size(), 5u);
  EXPECT_EQ(mono.timestamp_ns(3), kStart + 3 * kStep);
  EXPECT_DOUBLE_EQ(mono.timestamp(3), NanosecondsToSeconds(kStart + 3 * kStep));
  EXPECT_EQ(mono.Read(3).image.at<uint8_t>(0, 0), 3);
  EXPECT_TRUE(mono.Read(3).second.empty());

  EurocReader stereo(mav0_, true);  // mav0 itself is accepted too
  EXPECT_EQ(stereo.sensor(), SensorType::kStereo);
  ASSERT_EQ(stereo.size(), 5u);  // cam1's two extra entries after cam0's end are dropped
  DatasetFrame frame;
  for (int i = 0; stereo.Next(&frame); ++i) {
    EXPECT_EQ(frame.image.at<uint8_t>(0, 0), i);
    EXPECT_EQ(frame.second.at<uint8_t>(0, 0), 100 + i);
    EXPECT_THAT(frame.second_path, HasSubstr("cam1/data/" + std::to_string(kStart + i * kStep)));
  }
  ASSERT_TRUE(stereo.cam0().has_value());
  ASSERT_TRUE(stereo.cam1().has_value());
  EXPECT_DOUBLE_EQ(stereo.cam0()->camera.fx, 458.654);
  EXPECT_DOUBLE_EQ(stereo.cam0()->camera.distortion[3], 1.76187114e-05);
  EXPECT_EQ(stereo.cam0()->camera.width, 752);
  EXPECT_DOUBLE_EQ(stereo.cam0()->rate_hz, 20.0);
  EXPECT_NEAR(stereo.cam1()->body_from_sensor.translation.y(), 0.0453689425024, 1e-15);
  EXPECT_EQ(stereo.groundtruth_path(), mav0_ + "/state_groundtruth_estimate0/data.csv");
}

TEST_F(EurocTest, SensorYamlParsesTbsMatrix) {
  const EurocCameraSensor s = ReadEurocCameraSensor(mav0_ + "/cam0/sensor.yaml");
  const Eigen::Matrix4d m = s.body_from_sensor.ToMatrix();
  EXPECT_NEAR(m(0, 1), -0.999880929698, 1e-9);
  EXPECT_NEAR(m(1, 3), -0.064676986768, 1e-15);
  EXPECT_NEAR(m(2, 2), 0.999660727178, 1e-9);
  EXPECT_EQ(s.camera_model, "pinhole");
  EXPECT_EQ(s.distortion_model, "radial-tangential");
  EXPECT_DOUBLE_EQ(s.camera.cy, 248.375);
  EXPECT_DOUBLE_EQ(s.camera.distortion[4], 0.0);
}

TEST_F(EurocTest, Errors) {
  EXPECT_THAT([&] { EurocReader(dir_.File("nope"), false); },
              ThrowsMessage<FileError>(AllOf(HasSubstr("nope"), HasSubstr("does not exist"))));
  EXPECT_THAT([&] { EurocReader(dir_.path(), false); },
              ThrowsMessage<FileError>(HasSubstr("neither mav0/ nor cam0/")));
  const std::string csv = mav0_ + "/cam0/data.csv";
  const std::string good = ReadFileToString(csv);
  const std::string t0 = std::to_string(kStart), t1 = std::to_string(kStart + kStep);
  struct Case {
    std::string contents;
    std::string expected;
  };
  const Case cases[] = {
      {"#h\n" + t0 + "," + t0 + ".png\n" + t1 + "\n", "line 3: expected 'timestamp [ns],filename'"},
      {"#h\n" + t0 + ".5," + t0 + ".png\n", "line 2: expected 'timestamp [ns],filename'"},
      {"#h\n" + t1 + ",a.png\n" + t0 + ",b.png\n",
       "line 3: timestamp " + t0 + " ns does not increase"},
      {"#h\n" + t0 + ",a.png\n" + t0 + ",b.png\n",
       "line 3: timestamp " + t0 + " ns does not increase"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.contents);
    testing::WriteTextFile(csv, c.contents);
    EXPECT_THAT([&] { EurocReader(mav0_, false); },
                ThrowsMessage<DatasetError>(AllOf(HasSubstr(csv), HasSubstr(c.expected))));
  }
  testing::WriteTextFile(csv, good);
  // Left/right mismatch: a cam1 entry missing inside cam0's span.
  const std::string csv1 = mav0_ + "/cam1/data.csv";
  std::string right = ReadFileToString(csv1);
  const std::string t2 = std::to_string(kStart + 2 * kStep);
  right.erase(right.find(t2), right.find('\n', right.find(t2)) - right.find(t2) + 1);
  testing::WriteTextFile(csv1, right);
  EXPECT_THAT([&] { EurocReader(mav0_, true); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr("cam0/data.csv"), HasSubstr("line 4"),
                                                HasSubstr(t2), HasSubstr("left/right mismatch"))));
  EXPECT_NO_THROW(EurocReader(mav0_, false));
  // cam1 index missing.
  fs::remove(csv1);
  EXPECT_THAT([&] { EurocReader(mav0_, true); },
              ThrowsMessage<FileError>(HasSubstr("cam1/data.csv")));
  // Missing image at read time.
  fs::remove(mav0_ + "/cam0/data/" + t1 + ".png");
  const EurocReader mono(mav0_, false);
  EXPECT_THAT([&] { mono.Read(1); },
              ThrowsMessage<DatasetError>(
                  AllOf(HasSubstr("cam0/data/" + t1 + ".png"), HasSubstr("does not exist"))));
  // A broken sensor.yaml names the file and key.
  testing::WriteTextFile(mav0_ + "/cam0/sensor.yaml", "%YAML:1.0\nT_BS:\n  data: [1, 0, 0]\n");
  EXPECT_THAT([&] { EurocReader(mav0_, false); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr("sensor.yaml"), HasSubstr("T_BS.data"),
                                                HasSubstr("expected 16 numbers, got 3"))));
}

class KittiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    seq_ = dir_.File("dataset/sequences/05");
    std::string times;
    for (int i = 0; i < 3; ++i) {
      char name[16];
      std::snprintf(name, sizeof(name), "%06d.png", i);
      WriteImage(seq_ + "/image_0/" + name, i);
      WriteImage(seq_ + "/image_1/" + name, 50 + i);
      char t[32];
      std::snprintf(t, sizeof(t), "%e\n", 0.103736 * i);
      times += t;
    }
    testing::WriteTextFile(seq_ + "/times.txt", times);
  }
  testing::TempDir dir_;
  std::string seq_;
};

TEST_F(KittiTest, MonocularAndStereo) {
  const KittiReader mono(seq_, false);
  ASSERT_EQ(mono.size(), 3u);
  EXPECT_DOUBLE_EQ(mono.timestamp(2), 2.074720e-01);
  EXPECT_EQ(mono.Read(2).image.at<uint8_t>(0, 0), 2);
  EXPECT_THAT(mono.Read(2).image_path, HasSubstr("image_0/000002.png"));
  KittiReader stereo(seq_, true);
  DatasetFrame frame;
  int count = 0;
  while (stereo.Next(&frame)) {
    EXPECT_EQ(frame.second.at<uint8_t>(0, 0), 50 + count);
    ++count;
  }
  EXPECT_EQ(count, 3);
  stereo.Rewind();
  ASSERT_TRUE(stereo.Next(&frame));
  EXPECT_EQ(frame.index, 0u);
  EXPECT_EQ(fs::path(mono.groundtruth_path()).lexically_normal(),
            fs::path(dir_.File("dataset/poses/05.txt")).lexically_normal());
}

TEST_F(KittiTest, Errors) {
  EXPECT_THAT([&] { KittiReader(dir_.File("nope"), false); },
              ThrowsMessage<FileError>(AllOf(HasSubstr("nope"), HasSubstr("does not exist"))));
  fs::remove(seq_ + "/image_1/000001.png");
  EXPECT_THAT(
      [&] { KittiReader(seq_, true); },
      ThrowsMessage<DatasetError>(AllOf(HasSubstr(seq_), HasSubstr("left/right count mismatch"),
                                        HasSubstr("image_0 has 3 images, image_1 has 2"))));
  fs::remove(seq_ + "/image_0/000001.png");
  const KittiReader mono(seq_, false);
  EXPECT_THAT([&] { mono.Read(1); },
              ThrowsMessage<DatasetError>(
                  AllOf(HasSubstr("image_0/000001.png"), HasSubstr("does not exist"))));
  testing::WriteTextFile(seq_ + "/times.txt", "0.0\n0.1\n0.1\n");
  EXPECT_THAT([&] { KittiReader(seq_, false); },
              ThrowsMessage<DatasetError>(AllOf(HasSubstr("times.txt"), HasSubstr("line 3"),
                                                HasSubstr("does not increase"))));
  fs::remove(seq_ + "/times.txt");
  EXPECT_THAT([&] { KittiReader(seq_, false); }, ThrowsMessage<FileError>(HasSubstr("times.txt")));
}

// The real EuRoC slice beside the checkout, when present.
TEST(SharedEurocTest, ReadsMicroSequence) {
  const std::optional<std::string> shared = testing::SharedDataDir();
  if (!shared || !fs::is_directory(*shared + "/euroc_v1_01_micro/mav0")) {
    GTEST_SKIP() << "shared data euroc_v1_01_micro not found (set DFSLAM_SHARED_DATA)";
  }
  const std::string root = *shared + "/euroc_v1_01_micro";
  EurocReader reader(root, true);
  ASSERT_EQ(reader.size(), 95u);
  for (size_t i = 1; i < reader.size(); ++i) {
    ASSERT_GT(reader.timestamp_ns(i), reader.timestamp_ns(i - 1));
    EXPECT_NEAR(reader.timestamp(i) - reader.timestamp(i - 1), 0.05, 1e-3);  // 20 Hz
  }
  EXPECT_EQ(reader.timestamp_ns(0), 1403715273262142976LL);
  for (size_t i : {size_t{0}, size_t{94}}) {
    const DatasetFrame frame = reader.Read(i);
    EXPECT_EQ(frame.image.size(), cv::Size(752, 480));
    EXPECT_EQ(frame.image.type(), CV_8UC1);
    EXPECT_EQ(frame.second.size(), cv::Size(752, 480));
  }
  ASSERT_TRUE(reader.cam0().has_value());
  const Camera& cam0 = reader.cam0()->camera;
  EXPECT_DOUBLE_EQ(cam0.fx, 458.654);
  EXPECT_DOUBLE_EQ(cam0.fy, 457.296);
  EXPECT_DOUBLE_EQ(cam0.cx, 367.215);
  EXPECT_DOUBLE_EQ(cam0.cy, 248.375);
  EXPECT_DOUBLE_EQ(cam0.distortion[0], -0.28340811);
  EXPECT_EQ(cam0.width, 752);
  EXPECT_EQ(cam0.height, 480);
  EXPECT_NEAR(reader.cam0()->body_from_sensor.translation.x(), -0.0216401454975, 1e-15);
  EXPECT_DOUBLE_EQ(reader.cam1()->camera.fx, 457.587);
  // Baseline of the rig from the two T_BS: about 11 cm.
  const Rigid3d cam1_from_cam0 =
      reader.cam1()->body_from_sensor.Inverse() * reader.cam0()->body_from_sensor;
  EXPECT_NEAR(cam1_from_cam0.translation.norm(), 0.110078, 1e-5);
  // The ground truth of the slice (TUM format, body frame).
  const Trajectory gt = ReadTrajectory(root + "/groundtruth_body_tum.txt", TrajectoryFormat::kTum);
  EXPECT_EQ(DetectTrajectoryFormat(root + "/groundtruth_body_tum.txt"), TrajectoryFormat::kTum);
  ASSERT_GE(gt.size(), 95u);
  EXPECT_LE(gt.front().timestamp, reader.timestamp(0) + 1e-3);
  EXPECT_GE(gt.back().timestamp, reader.timestamp(94) - 1e-3);
}

}  // namespace
}  // namespace dfslam
