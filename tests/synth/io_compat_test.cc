// The rendered layouts are read by the same readers as the real datasets (dfslam::io): TUM RGB-D,
// EuRoC stereo, their ground-truth trajectory files and the ORB-SLAM2 settings written beside them.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "dfslam/io/datasets.h"
#include "dfslam/io/settings.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/synth/writer.h"
#include "testing/test_support.h"

namespace dfslam::synth {
namespace {

SequenceSpec Small(const std::string& name, int frames) {
  SequenceSpec spec = GetSuiteSequence(name);
  spec.num_frames = frames;
  spec.scene.room_size = Eigen::Vector3d(4.5, 4.0, 2.6);
  return spec;
}

TEST(IoCompatibility, TumReaderReadsTheRenderedRgbdSequence) {
  dfslam::testing::TempDir dir;
  const SequenceSpec spec = Small("tum_rotation", 4);
  RenderSequenceToFolder(spec, dir.path(), WriteOptions());
  const TumReader reader = TumReader::Rgbd(dir.path(), dir.File("associations.txt"));
  ASSERT_EQ(reader.size(), 4u);
  const SyntheticSequence seq(spec);
  for (size_t i = 0; i < reader.size(); ++i) {
    EXPECT_NEAR(reader.timestamp(i), 1e-9 * spec.TimestampNs(static_cast<int>(i)), 1e-6);
    const DatasetFrame frame = reader.Read(i);
    EXPECT_EQ(frame.image.type(), CV_8UC3);
    EXPECT_EQ(frame.second.type(), CV_16UC1);
  }
  const SyntheticFrame last = seq.RenderFrame(3);
  EXPECT_EQ(cv::norm(reader.Read(3).second, last.depth_tum, cv::NORM_INF), 0.0);
  const Trajectory gt = ReadTrajectory(reader.groundtruth_path(), TrajectoryFormat::kTum);
  ASSERT_EQ(gt.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((gt[i].world_from_cam.translation - seq.WorldFromCam(i).translation).norm(), 1e-8);
    EXPECT_LT(
        RotationAngle(gt[i].world_from_cam.rotation.conjugate() * seq.WorldFromCam(i).rotation),
        1e-7);
  }
  const Settings settings = LoadSettings(dir.File("settings.yaml"), SensorType::kRgbd);
  EXPECT_DOUBLE_EQ(settings.camera.fx, 525.0);
  EXPECT_DOUBLE_EQ(settings.camera.depth_map_factor, 5000.0);
  EXPECT_DOUBLE_EQ(settings.fps, 30.0);
  EXPECT_FALSE(settings.camera.HasDistortion());
}

TEST(IoCompatibility, EurocReaderReadsTheRenderedStereoSequence) {
  dfslam::testing::TempDir dir;
  const SequenceSpec spec = Small("euroc_loop", 3);
  RenderSequenceToFolder(spec, dir.path(), WriteOptions());
  const EurocReader reader(dir.path(), /*stereo=*/true);
  ASSERT_EQ(reader.size(), 3u);
  for (size_t i = 0; i < reader.size(); ++i) {
    EXPECT_EQ(reader.timestamp_ns(i), spec.TimestampNs(static_cast<int>(i)));
    const DatasetFrame frame = reader.Read(i);
    EXPECT_EQ(frame.image.type(), CV_8UC1);
    EXPECT_EQ(frame.second.type(), CV_8UC1);
  }
  ASSERT_TRUE(reader.cam0().has_value());
  ASSERT_TRUE(reader.cam1().has_value());
  EXPECT_DOUBLE_EQ(reader.cam0()->camera.fx, 458.0);
  EXPECT_NEAR(reader.cam1()->body_from_sensor.translation.x(), 0.11, 1e-12);
  EXPECT_DOUBLE_EQ(reader.cam0()->rate_hz, 20.0);
  const Trajectory gt = ReadTrajectory(dir.File("mav0/state_groundtruth_estimate0/data.csv"),
                                       TrajectoryFormat::kEuroc);
  ASSERT_EQ(gt.size(), 3u);
  const SyntheticSequence seq(spec);
  EXPECT_LT((gt[2].world_from_cam.translation - seq.WorldFromCam(2).translation).norm(), 1e-8);
  const Settings settings = LoadSettings(dir.File("settings.yaml"), SensorType::kStereo);
  EXPECT_NEAR(settings.camera.bf, 458.0 * 0.11, 1e-9);
  EXPECT_TRUE(settings.rectification.has_value());
}

}  // namespace
}  // namespace dfslam::synth
