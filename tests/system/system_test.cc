// System: construction errors, input validation, overrides, shutdown and saving; none of these
// needs tracking to succeed.
#include "dfslam/system/system.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "dfslam/feature/tfeat.h"
#include "dfslam/util/error.h"
#include "system/system_setup.h"
#include "system_test_support.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using dfslam::testing::TempDir;
using system_testing::OrbVocabularyPath;
using system_testing::WriteTumSettings;

// Runs `f`, expects it to throw E, and returns the message.
template <typename E, typename F>
std::string ThrownMessage(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

class SystemTest : public ::testing::Test {
 protected:
  void SetUp() override { WriteTumSettings(settings_path()); }
  std::string settings_path() const { return dir_.File("settings.yaml"); }
  SystemOptions RgbdOptions() const {
    SystemOptions options;
    options.settings_path = settings_path();
    options.vocabulary_path = OrbVocabularyPath();
    options.sensor = SensorType::kRgbd;
    options.deterministic = true;
    return options;
  }
  static std::string TFeatVocabularyPath() {
    return dfslam::testing::SourceDir() + "/Vocabulary/tfeat.dfvoc";
  }
  // RgbdOptions with TFeat, the shipped model and its vocabulary.
  SystemOptions TFeatRgbdOptions() const {
    SystemOptions options = RgbdOptions();
    options.vocabulary_path = TFeatVocabularyPath();
    options.descriptor = DescriptorType::kTFeat;
    options.descriptor_model = dfslam::testing::SourceDir() + "/models/tfeat.onnx";
    return options;
  }
  static cv::Mat Black() { return cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0)); }
  static cv::Mat NoDepth() { return cv::Mat(480, 640, CV_16UC1, cv::Scalar::all(0)); }

  TempDir dir_;
};

TEST_F(SystemTest, MissingSettingsFileIsFileErrorNamingIt) {
  SystemOptions options = RgbdOptions();
  options.settings_path = dir_.File("does_not_exist.yaml");
  const std::string message = ThrownMessage<FileError>([&] { System slam(options); });
  EXPECT_NE(message.find(options.settings_path), std::string::npos) << message;
}

TEST_F(SystemTest, EmptySettingsPathIsSettingsError) {
  SystemOptions options = RgbdOptions();
  options.settings_path.clear();
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("settings_path"), std::string::npos) << why;
  const std::string message = ThrownMessage<SettingsError>([&] { System slam(options); });
  EXPECT_NE(message.find("settings_path"), std::string::npos) << message;
}

TEST_F(SystemTest, VocabularyOfTheOtherDescriptorIsModelError) {
  SystemOptions options = RgbdOptions();
  options.descriptor = DescriptorType::kTFeat;  // orb.dfvoc holds ORB words
  const std::string message = ThrownMessage<ModelError>([&] { System slam(options); });
  EXPECT_NE(message.find("orb.dfvoc"), std::string::npos) << message;
}

TEST_F(SystemTest, ShippedTFeatVocabularyMatchesTheTFeatDescriptor) {
  if (!std::filesystem::exists(TFeatVocabularyPath())) GTEST_SKIP() << "no shipped tfeat.dfvoc";
  SystemOptions options = TFeatRgbdOptions();
  System slam(options);
  EXPECT_EQ(slam.descriptor_type(), DescriptorType::kTFeat);
  options.descriptor = DescriptorType::kOrb;  // and the other way round
  EXPECT_THROW(System other(options), ModelError);
}

// Descriptor.precision reaches the extractor, and the System reports what runs.
TEST_F(SystemTest, DescriptorDescriptionNamesThePrecisionUsed) {
  if (!std::filesystem::exists(TFeatVocabularyPath())) GTEST_SKIP() << "no shipped tfeat.dfvoc";
  const SystemOptions options = TFeatRgbdOptions();
  {
    System slam(options);  // the default: fp32
    EXPECT_NE(slam.descriptor_description().find("tfeat, native"), std::string::npos);
    EXPECT_NE(slam.descriptor_description().find(" fp32, "), std::string::npos)
        << slam.descriptor_description();
  }
  WriteTumSettings(settings_path(), "Descriptor.precision: auto\n");
  System slam(options);
  const bool int8 = TFeatPrecisionSupported(TFeatPrecision::kInt8);
  const bool bf16 = TFeatPrecisionSupported(TFeatPrecision::kBf16);
  const std::string want = int8 ? " int8, " : bf16 ? " bf16, " : " fp32, ";
  EXPECT_NE(slam.descriptor_description().find(want), std::string::npos)
      << slam.descriptor_description();
}

TEST_F(SystemTest, MissingVocabularyPathIsSettingsErrorNamingFileAndKey) {
  SystemOptions options = RgbdOptions();
  options.vocabulary_path.clear();
  const std::string message = ThrownMessage<SettingsError>([&] { System slam(options); });
  EXPECT_NE(message.find(settings_path()), std::string::npos) << message;
  EXPECT_NE(message.find("Vocabulary.path"), std::string::npos) << message;
}

TEST_F(SystemTest, MissingVocabularyFileIsFileError) {
  SystemOptions options = RgbdOptions();
  options.vocabulary_path = dir_.File("none.dfvoc");
  const std::string message = ThrownMessage<FileError>([&] { System slam(options); });
  EXPECT_NE(message.find("none.dfvoc"), std::string::npos) << message;
}

TEST_F(SystemTest, VocabularyPathAndDeterminismFromTheSettingsFile) {
  WriteTumSettings(settings_path(),
                   "Vocabulary.path: \"" + OrbVocabularyPath() + "\"\nSystem.deterministic: 1\n");
  SystemOptions options = RgbdOptions();
  options.vocabulary_path.clear();
  options.deterministic.reset();
  System slam(options);
  EXPECT_TRUE(slam.settings().deterministic);
  EXPECT_EQ(slam.descriptor_type(), DescriptorType::kOrb);
  EXPECT_EQ(slam.state(), TrackingState::kNoImagesYet);
}

TEST_F(SystemTest, OverridesApplyToTheSettings) {
  WriteTumSettings(settings_path(), "System.deterministic: 1\n");
  SystemOptions options = RgbdOptions();
  options.deterministic = false;
  options.descriptor = DescriptorType::kOrb;
  options.descriptor_model = "some/other.onnx";
  const Settings settings = system_internal::LoadEffectiveSettings(options);
  EXPECT_FALSE(settings.deterministic);
  EXPECT_EQ(settings.descriptor_model, "some/other.onnx");
  options.descriptor = DescriptorType::kTFeat;
  const Settings tfeat = system_internal::LoadEffectiveSettings(options);
  EXPECT_EQ(tfeat.descriptor, DescriptorType::kTFeat);
  // Thresholds follow the overridden descriptor.
  const SearchThresholds th = system_internal::SearchThresholdsFromSettings(tfeat);
  EXPECT_EQ(th.type, DescriptorType::kTFeat);
  EXPECT_DOUBLE_EQ(th.strict, tfeat.matcher_tfeat.strict);
  EXPECT_DOUBLE_EQ(th.loose, tfeat.matcher_tfeat.loose);
}

TEST_F(SystemTest, ComponentOptionsFromSettings) {
  const Settings s = system_internal::LoadEffectiveSettings(RgbdOptions());
  const FeatureExtractorOptions fe = system_internal::ExtractorOptionsFromSettings(s);
  EXPECT_EQ(fe.detector.num_features, s.extractor.num_features);
  EXPECT_EQ(fe.detector.pyramid.num_levels, s.extractor.num_levels);
  EXPECT_DOUBLE_EQ(fe.detector.pyramid.scale_factor, s.extractor.scale_factor);
  const TrackerOptions tracker = system_internal::TrackerOptionsFromSettings(s, SensorType::kRgbd);
  EXPECT_DOUBLE_EQ(tracker.fps, 30.0);
  // ThDepth 40 * bf 40 / fx 525: close points are nearer than 3.05 m.
  EXPECT_NEAR(tracker.close_point_depth, 40.0 * 40.0 / 525.0, 1e-12);
  EXPECT_DOUBLE_EQ(tracker.thresholds.strict, s.matcher_orb.strict);
  const LocalMappingOptions mapping =
      system_internal::LocalMappingOptionsFromSettings(s, SensorType::kRgbd);
  EXPECT_EQ(mapping.sensor, SensorType::kRgbd);
  EXPECT_NEAR(mapping.close_point_depth, tracker.close_point_depth, 1e-12);
  std::string why;
  EXPECT_TRUE(tracker.Check(&why)) << why;
  EXPECT_TRUE(mapping.Check(&why)) << why;
}

TEST_F(SystemTest, InvalidImagesAreInvalidArgument) {
  System slam(RgbdOptions());
  std::string m =
      ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(cv::Mat(), NoDepth(), 1.0); });
  EXPECT_NE(m.find("image"), std::string::npos) << m;
  EXPECT_NE(m.find("empty"), std::string::npos) << m;

  m = ThrownMessage<InvalidArgument>(
      [&] { slam.TrackRGBD(Black(), cv::Mat(480, 640, CV_8UC1, cv::Scalar::all(0)), 1.0); });
  EXPECT_NE(m.find("depth"), std::string::npos) << m;
  EXPECT_NE(m.find("CV_16UC1"), std::string::npos) << m;

  m = ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), cv::Mat(), 1.0); });
  EXPECT_NE(m.find("depth"), std::string::npos) << m;

  m = ThrownMessage<InvalidArgument>(
      [&] { slam.TrackRGBD(Black(), cv::Mat(240, 320, CV_16UC1, cv::Scalar::all(0)), 1.0); });
  EXPECT_NE(m.find("320x240"), std::string::npos) << m;

  m = ThrownMessage<InvalidArgument>(
      [&] { slam.TrackRGBD(cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(0)), NoDepth(), 1.0); });
  EXPECT_NE(m.find("640x480"), std::string::npos) << m;
  EXPECT_NE(m.find("Camera.width x Camera.height of the settings"), std::string::npos) << m;

  m = ThrownMessage<InvalidArgument>(
      [&] { slam.TrackRGBD(cv::Mat(480, 640, CV_32FC1, cv::Scalar::all(0)), NoDepth(), 1.0); });
  EXPECT_NE(m.find("CV_8UC1"), std::string::npos) << m;

  // None of the rejected calls counted as a frame.
  EXPECT_EQ(slam.stats().frames, 0);
}

TEST_F(SystemTest, BlackImageIsNotAnErrorAndNotTracked) {
  System slam(RgbdOptions());
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(slam.TrackRGBD(Black(), NoDepth(), 1.0 + i / 30.0).has_value());
    EXPECT_NE(slam.state(), TrackingState::kOk);
  }
  const SystemStats stats = slam.stats();
  EXPECT_EQ(stats.frames, 3);
  EXPECT_EQ(stats.frames_tracked, 0);
  EXPECT_EQ(stats.num_keyframes, 0);
  EXPECT_EQ(stats.tracking_ms.count, 3u);
  EXPECT_EQ(stats.extraction_ms.count, 3u);
  EXPECT_LE(stats.extraction_ms.max, stats.tracking_ms.max);
  EXPECT_TRUE(slam.FrameTrajectory().empty());
}

TEST_F(SystemTest, TimestampsMustIncrease) {
  System slam(RgbdOptions());
  slam.TrackRGBD(Black(), NoDepth(), 10.5);
  std::string m =
      ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), NoDepth(), 10.25); });
  EXPECT_NE(m.find("10.5"), std::string::npos) << m;
  EXPECT_NE(m.find("10.25"), std::string::npos) << m;
  m = ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), NoDepth(), 10.5); });
  EXPECT_NE(m.find("timestamp"), std::string::npos) << m;
  m = ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), NoDepth(), std::nan("")); });
  EXPECT_NE(m.find("finite"), std::string::npos) << m;
  EXPECT_EQ(slam.stats().frames, 1);
  // Reset restarts the sequence: earlier timestamps are accepted again.
  slam.Reset();
  EXPECT_NO_THROW(slam.TrackRGBD(Black(), NoDepth(), 1.0));
  EXPECT_EQ(slam.stats().num_resets, 1);
}

TEST_F(SystemTest, SaveRefusesAnExistingFileWithoutOverwrite) {
  System slam(RgbdOptions());
  const std::string path = dir_.File("trajectory.txt");
  slam.SaveTrajectory(path, TrajectoryFormat::kTum);  // empty trajectory, new file
  const std::string message = ThrownMessage<FileError>(
      [&] { slam.SaveTrajectory(path, TrajectoryFormat::kTum, /*overwrite=*/false); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NO_THROW(slam.SaveTrajectory(path, TrajectoryFormat::kTum, /*overwrite=*/true));
  EXPECT_THROW(slam.SaveKeyFrameTrajectory(path, TrajectoryFormat::kTum, false), FileError);
  EXPECT_THROW(slam.SaveTrajectory(dir_.File("no/such/dir/t.txt"), TrajectoryFormat::kTum),
               FileError);
}

TEST_F(SystemTest, ThreadedShutdownIsIdempotentAndEndsTracking) {
  SystemOptions options = RgbdOptions();
  options.deterministic = false;
  System slam(options);
  EXPECT_FALSE(slam.settings().deterministic);
  slam.TrackRGBD(Black(), NoDepth(), 1.0);
  slam.Shutdown();
  slam.Shutdown();
  const std::string m =
      ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), NoDepth(), 2.0); });
  EXPECT_NE(m.find("Shutdown"), std::string::npos) << m;
  EXPECT_EQ(slam.stats().frames, 1);
}

TEST_F(SystemTest, DestructorShutsDownARunningThread) {
  SystemOptions options = RgbdOptions();
  options.deterministic = false;
  auto slam = std::make_unique<System>(options);
  slam->TrackRGBD(Black(), NoDepth(), 1.0);
  slam.reset();  // must join the local-mapping thread without hanging
  SUCCEED();
}

TEST_F(SystemTest, FirstImageFixesTheSizeWhenTheSettingsLackIt) {
  std::string text = synth::MakeOrbSlamSettings(system_testing::HandheldSpec(1));
  for (const std::string key : {"Camera.width: 640\n", "Camera.height: 480\n"}) {
    ASSERT_NE(text.find(key), std::string::npos) << key;
    text.erase(text.find(key), key.size());
  }
  dfslam::testing::WriteTextFile(settings_path(), text);
  System slam(RgbdOptions());
  EXPECT_EQ(slam.settings().camera.width, 0);
  const cv::Mat small(240, 320, CV_8UC3, cv::Scalar::all(0));
  EXPECT_NO_THROW(slam.TrackRGBD(small, cv::Mat(240, 320, CV_16UC1, cv::Scalar::all(0)), 1.0));
  const std::string m =
      ThrownMessage<InvalidArgument>([&] { slam.TrackRGBD(Black(), NoDepth(), 2.0); });
  EXPECT_NE(m.find("320x240"), std::string::npos) << m;
  EXPECT_NE(m.find("the size of the first image"), std::string::npos) << m;
}

TEST_F(SystemTest, MonocularAndStereoValidateTheirImages) {
  SystemOptions options = RgbdOptions();
  options.sensor = SensorType::kMonocular;
  {
    System mono(options);
    EXPECT_THROW(mono.TrackMonocular(cv::Mat(), 1.0), InvalidArgument);
    EXPECT_FALSE(mono.TrackMonocular(cv::Mat(480, 640, CV_8UC1, cv::Scalar::all(0)), 1.0));
  }
  options.sensor = SensorType::kStereo;
  System stereo(options);
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar::all(0));
  const std::string m = ThrownMessage<InvalidArgument>(
      [&] { stereo.TrackStereo(grey, cv::Mat(480, 320, CV_8UC1, cv::Scalar::all(0)), 1.0); });
  EXPECT_NE(m.find("right"), std::string::npos) << m;
  EXPECT_NE(m.find("the size of the left image"), std::string::npos) << m;
  EXPECT_THROW(stereo.TrackStereo(grey, cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0)), 1.0),
               InvalidArgument);
  EXPECT_FALSE(stereo.TrackStereo(grey, grey, 1.0));
  EXPECT_EQ(stereo.stats().frames, 1);
}

}  // namespace
}  // namespace dfslam
