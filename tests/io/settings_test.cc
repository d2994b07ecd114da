#include "dfslam/io/settings.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "dfslam/io/stereo_rectifier.h"
#include "dfslam/util/error.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A minimal ORB-SLAM2 monocular file (no width/height, as ORB-SLAM2's own files).
const char kMinimal[] = R"(%YAML:1.0
Camera.fx: 517.306408
Camera.fy: 516.469215
Camera.cx: 318.643040
Camera.cy: 255.313989
Camera.k1: 0.262383
Camera.k2: -0.953104
Camera.p1: -0.005358
Camera.p2: 0.002628
Camera.k3: 1.163314
Camera.fps: 30.0
Camera.RGB: 1
ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Viewer.KeyFrameSize: 0.05
Viewer.PointSize:2
)";

// kMinimal with the line of `key` replaced by `replacement` (removed if empty).
std::string With(const std::string& key, const std::string& replacement) {
  std::string text = kMinimal;
  const size_t at = text.find(key + ":");
  if (at == std::string::npos) return text + replacement + "\n";
  const size_t end = text.find('\n', at);
  text.replace(at, end - at + 1, replacement.empty() ? "" : replacement + "\n");
  return text;
}

class SettingsTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& contents, const std::string& name = "settings.yaml") {
    const std::string path = dir_.File(name);
    testing::WriteTextFile(path, contents);
    return path;
  }
  // The SettingsError message of loading `contents` ("" if it loads).
  std::string ErrorOf(const std::string& contents) {
    const std::string path = Write(contents);
    try {
      LoadSettings(path);
    } catch (const SettingsError& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir dir_;
};

TEST_F(SettingsTest, ReadsOrbSlam2FileUnchanged) {
  const Settings s = LoadSettings(Write(kMinimal));
  EXPECT_DOUBLE_EQ(s.camera.fx, 517.306408);
  EXPECT_DOUBLE_EQ(s.camera.cy, 255.313989);
  EXPECT_DOUBLE_EQ(s.camera.distortion[1], -0.953104);
  EXPECT_DOUBLE_EQ(s.camera.distortion[4], 1.163314);
  EXPECT_EQ(s.camera.width, 0);  // absent: taken from the first image
  EXPECT_EQ(s.camera.height, 0);
  EXPECT_DOUBLE_EQ(s.fps, 30.0);
  EXPECT_TRUE(s.rgb);
  EXPECT_EQ(s.extractor.num_features, 1000);
  EXPECT_DOUBLE_EQ(s.extractor.scale_factor, 1.2);
  EXPECT_EQ(s.extractor.num_levels, 8);
  EXPECT_EQ(s.extractor.initial_fast_threshold, 20);
  EXPECT_EQ(s.extractor.min_fast_threshold, 7);
  // Our keys take their documented defaults.
  EXPECT_EQ(s.descriptor, DescriptorType::kOrb);
  EXPECT_EQ(s.descriptor_model, "models/tfeat.onnx");
  EXPECT_EQ(s.descriptor_executor, DescriptorExecutor::kNative);
  EXPECT_EQ(s.vocabulary_path, "");
  EXPECT_DOUBLE_EQ(s.matcher_orb.strict, 50);
  EXPECT_DOUBLE_EQ(s.matcher_orb.loose, 100);
  EXPECT_DOUBLE_EQ(s.matcher_orb.ratio, 0.75);
  EXPECT_DOUBLE_EQ(s.matcher_tfeat.strict, 0.6);  // measured (docs/features.md)
  EXPECT_DOUBLE_EQ(s.matcher_tfeat.loose, 1.2);
  EXPECT_DOUBLE_EQ(s.matcher_tfeat.ratio, 0.8);
  EXPECT_FALSE(s.deterministic);
  EXPECT_EQ(s.busy_mapper_wait_ms, 0.0);  // ORB-SLAM2: the tracker never waits
  EXPECT_EQ(s.rotation_only_seconds, 1.0);
  EXPECT_TRUE(s.clear_bad_point_links);
  EXPECT_FALSE(s.rectification.has_value());
  EXPECT_DOUBLE_EQ(s.camera.bf, 0.0);
  EXPECT_DOUBLE_EQ(s.camera.depth_map_factor, 1.0);
  EXPECT_TRUE(s.unknown_keys.empty());  // Viewer.* is accepted
  EXPECT_EQ(&s.Matcher(), &s.matcher_orb);
}

TEST_F(SettingsTest, FileWithoutYamlDirectiveStillLoads) {
  std::string text = kMinimal;
  text.erase(0, text.find('\n') + 1);
  EXPECT_DOUBLE_EQ(LoadSettings(Write(text)).camera.fx, 517.306408);
}

TEST_F(SettingsTest, OurKeysAndRelativePaths) {
  fs::create_directories(dir_.File("cfg"));
  std::string text = kMinimal;
  text +=
      "Descriptor.type: \"tfeat\"\nDescriptor.model: \"../models/net.onnx\"\n"
      "Descriptor.executor: opencv\nVocabulary.path: \"voc/tfeat.voc\"\n"
      "Matcher.tfeat.strict: 0.5\nMatcher.tfeat.loose: 0.9\nMatcher.tfeat.ratio: 0.7\n"
      "System.deterministic: 1\nCamera.bf: 40\nThDepth: 40\nDepthMapFactor: 5000\n";
  const Settings s = LoadSettings(Write(text, "cfg/s.yaml"));
  EXPECT_EQ(s.descriptor, DescriptorType::kTFeat);
  EXPECT_EQ(s.descriptor_model,
            fs::absolute(dir_.File("models/net.onnx")).lexically_normal().string());
  EXPECT_EQ(s.vocabulary_path,
            fs::absolute(dir_.File("cfg/voc/tfeat.voc")).lexically_normal().string());
  EXPECT_EQ(s.descriptor_executor, DescriptorExecutor::kOpenCv);
  EXPECT_EQ(s.descriptor_precision, DescriptorPrecision::kFp32);  // the default
  for (const char* name : {"fp32", "BF16", "int8", "Auto"}) {
    const Settings p = LoadSettings(
        Write(kMinimal + std::string("Descriptor.precision: ") + name + "\n", "cfg/p.yaml"));
    EXPECT_STRCASEEQ(DescriptorPrecisionName(p.descriptor_precision), name);
  }
  EXPECT_DOUBLE_EQ(s.Matcher().strict, 0.5);
  EXPECT_DOUBLE_EQ(s.Matcher().loose, 0.9);
  EXPECT_DOUBLE_EQ(s.Matcher().ratio, 0.7);
  EXPECT_TRUE(s.deterministic);
  EXPECT_DOUBLE_EQ(s.camera.depth_map_factor, 5000.0);
  // Close points: ThDepth * bf / fx metres.
  EXPECT_NEAR(s.ClosePointDepth(), 40.0 * 40.0 / 517.306408, 1e-12);
  const std::string absolute = "/opt/voc.bin";
  EXPECT_EQ(LoadSettings(Write(kMinimal + ("Vocabulary.path: " + absolute + "\n"))).vocabulary_path,
            absolute);
}

TEST_F(SettingsTest, UnknownKeysAreWarningsNotErrors) {
  const Settings s = LoadSettings(Write(std::string(kMinimal) + "Camera.fxx: 3\nFoo: bar\n"));
  EXPECT_THAT(s.unknown_keys, ::testing::ElementsAre("Camera.fxx", "Foo"));
}

TEST_F(SettingsTest, MissingRequiredKeyNamesFileAndKey) {
  const std::string path = dir_.File("settings.yaml");
  for (const char* key :
       {"Camera.fx", "Camera.fy", "Camera.cx", "Camera.cy", "Camera.k1", "Camera.p2", "Camera.fps",
        "ORBextractor.nFeatures", "ORBextractor.scaleFactor", "ORBextractor.nLevels",
        "ORBextractor.iniThFAST", "ORBextractor.minThFAST"}) {
    SCOPED_TRACE(key);
    EXPECT_THAT(ErrorOf(With(key, "")),
                AllOf(HasSubstr(path), HasSubstr(key), HasSubstr("missing")));
  }
}

// Fuzz finding (fuzz/regressions/settings/, minimised): on this text cv::FileStorage throws
// std::length_error, not cv::Exception, and LoadSettings let it out (std::terminate in a tool).
// It is a FileError naming the file now.
TEST_F(SettingsTest, ParserExceptionsOtherThanCvExceptionAreFileErrors) {
  const std::string path = Write("%0\n# s\n   ls: 3\n   :\n");
  try {
    LoadSettings(path);
    ADD_FAILURE() << "loaded";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(path), HasSubstr("not a valid YAML")));
  }
}

// Fuzz finding (the settings target, this session): OpenCV's YAML parser never returns on some
// malformed files, an indented first key followed by a key-less line such as "ORB-0" (rgbd_tum ran
// until killed). Such lines are refused before OpenCV parses the file, naming file and line;
// multi-line flow sequences, block-sequence items, comments and markers still pass.
TEST_F(SettingsTest, KeyLessLinesAreRefusedBeforeOpenCvCanHang) {
  // {file, the line named}; the third has no %YAML directive (LoadSettings adds one): the line
  // named is still the file's own. The last is a second finding: lines of dashes are no document
  // markers.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"%YAML:1.0\n a: [0.9, 0.0]\nORB--0\n#--- x", "line 3"},
      {"%YAML:1.0\n a: 1\nORB-0\n", "line 3"},
      {"\n a: 1\nXY--0\n", "line 3"},
      {"3%YAML:1.0b\"\n--------\rb\"\n----&-----b\"\n------ metre\n", "line 2"}};
  for (const auto& [text, line] : cases) {
    const std::string path = Write(text);
    try {
      LoadSettings(path);
      ADD_FAILURE() << "loaded: " << text;
    } catch (const FileError& e) {
      EXPECT_THAT(e.what(),
                  AllOf(HasSubstr(path), HasSubstr("expected 'key: value'"), HasSubstr(line)))
          << text;
    }
  }
  try {
    LoadSettings(Write(std::string(kMinimal) + "just words\n"));
    ADD_FAILURE() << "loaded";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("expected 'key: value', found 'just words'"));
  }
  // Valid shapes around it still load: a flow sequence over several lines (its continuation line
  // has no ':' and is not checked), a block sequence, comments with colons or dashes, a document marker.
  const std::string valid = std::string("%YAML:1.0\n---\n# a comment: with -- dashes\n") +
                            std::string(kMinimal).substr(std::string(kMinimal).find('\n') + 1) +
                            "Extra.list: [1, 2,\n  3, 4]\nExtra.items:\n  - 1\n  - 2\n";
  const Settings loaded = LoadSettings(Write(valid));
  EXPECT_EQ(loaded.unknown_keys.size(), 2u);
}

// Fuzz finding: cv::FileStorage allocates an !!opencv-matrix's rows x cols before reading its
// data, so "rows: 100000" made LoadSettings allocate gigabytes. Sizes are checked first now.
TEST_F(SettingsTest, HugeMatrixSizesAreRefusedBeforeOpenCvAllocates) {
  const std::string huge =
      "LEFT.K: !!opencv-matrix\n   rows: 100000\n   cols: 100000\n   dt: d\n   data: [1]\n";
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "LEFT.height: 480\nLEFT.width: 640\n" + huge),
              AllOf(HasSubstr("LEFT.K"), HasSubstr("3x3, got rows: 1e+05, cols: 1e+05")));
}

TEST_F(SettingsTest, StringWhereNumberExpected) {
  const std::string path = dir_.File("settings.yaml");
  EXPECT_THAT(ErrorOf(With("Camera.fx", "Camera.fx: abc")),
              AllOf(HasSubstr(path), HasSubstr("Camera.fx"), HasSubstr("expected a number > 0"),
                    HasSubstr("'abc'")));
  EXPECT_THAT(ErrorOf(With("ORBextractor.nLevels", "ORBextractor.nLevels: \"8\"")),
              AllOf(HasSubstr("ORBextractor.nLevels"), HasSubstr("integer")));
  EXPECT_THAT(ErrorOf(With("Camera.k1", "Camera.k1: [1, 2]")),
              AllOf(HasSubstr("Camera.k1"), HasSubstr("a sequence")));
}

TEST_F(SettingsTest, OutOfRangeValues) {
  struct Case {
    const char* key;
    const char* line;
    const char* expected;
  };
  const Case cases[] = {
      {"Camera.fx", "Camera.fx: -517", "> 0"},
      {"Camera.fy", "Camera.fy: 0", "> 0"},
      {"Camera.fps", "Camera.fps: -30", "(0, 1000]"},
      {"Camera.bf", "Camera.bf: -40", ">= 0"},
      {"Camera.RGB", "Camera.RGB: 2", "[0, 1]"},
      {"ThDepth", "ThDepth: -1", ">= 0"},
      {"DepthMapFactor", "DepthMapFactor: 0", "> 0"},
      {"ORBextractor.nFeatures", "ORBextractor.nFeatures: 0", "[1, 1000000]"},
      {"ORBextractor.nFeatures", "ORBextractor.nFeatures: 1000.5", "integer"},
      {"ORBextractor.scaleFactor", "ORBextractor.scaleFactor: 1.0", "(1, 4]"},
      {"ORBextractor.nLevels", "ORBextractor.nLevels: 0", "[1, 32]"},
      {"ORBextractor.minThFAST", "ORBextractor.minThFAST: 0", "[1, 20]"},
      {"ORBextractor.minThFAST", "ORBextractor.minThFAST: 25", "[1, 20]"},
      {"Camera.height", "Camera.width: 640", "together"},
      {"Descriptor.type", "Descriptor.type: sift", "\"orb\", \"tfeat\" or \"onnx\""},
      {"Descriptor.model", "Descriptor.type: onnx", "required with Descriptor.type \"onnx\""},
      {"Descriptor.patchSize", "Descriptor.patchSize: 4", "[8, 128]"},
      {"Descriptor.patchSupport", "Descriptor.patchSupport: 0", "(0, 256]"},
      {"Descriptor.rotate", "Descriptor.rotate: 2", "[0, 1]"},
      {"Descriptor.normalization", "Descriptor.normalization: l2", "\"patch\""},
      {"Descriptor.inputScale", "Descriptor.inputScale: 0.5", "only applies with"},
      {"Descriptor.inputScale", "Descriptor.normalization: fixed\nDescriptor.inputScale: 0",
       "must not be 0"},
      {"Descriptor.outputDims", "Descriptor.outputDims: 256", "[1, 128]"},
      {"Descriptor.l2Normalize", "Descriptor.l2Normalize: 2", "[0, 1]"},
      {"Matcher.onnx.strict", "Matcher.onnx.strict: 3", "[0, 2]"},
      {"Descriptor.executor", "Descriptor.executor: gpu", "\"native\" or \"opencv\""},
      {"Descriptor.precision", "Descriptor.precision: fp16",
       "\"fp32\", \"bf16\", \"int8\" or \"auto\""},
      {"Descriptor.precision", "Descriptor.executor: opencv\nDescriptor.precision: int8",
       "must be \"fp32\" with Descriptor.executor \"opencv\""},
      {"Matcher.orb.strict", "Matcher.orb.strict: 300", "[0, 256]"},
      {"Matcher.orb.loose", "Matcher.orb.loose: 40", ">= Matcher.orb.strict"},
      {"Matcher.tfeat.loose", "Matcher.tfeat.loose: 2.5", "[0, 2]"},
      {"Matcher.orb.ratio", "Matcher.orb.ratio: 0", "(0, 1]"},
      {"System.deterministic", "System.deterministic: 3", "[0, 1]"},
      {"Tracking.busyMapperWaitMs", "Tracking.busyMapperWaitMs: -1", "[0, 60000]"},
      {"Tracking.lostSecondsBeforeNewMap", "Tracking.lostSecondsBeforeNewMap: -1", "[0, 3600]"},
      {"Tracking.rotationOnlySeconds", "Tracking.rotationOnlySeconds: 11", "[0, 10]"},
      {"LocalMapping.clearBadPointLinks", "LocalMapping.clearBadPointLinks: 2", "[0, 1]"},
      {"Camera.type", "Camera.type: \"KannalaBrandt8\"", "PinHole"},
  };
  const std::string path = dir_.File("settings.yaml");
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line);
    EXPECT_THAT(ErrorOf(With(c.key, c.line)),
                AllOf(HasSubstr(path), HasSubstr(std::string(c.key) + ":"), HasSubstr(c.expected)));
  }
  // Principal point outside the image once the size is known.
  EXPECT_THAT(ErrorOf(With("Camera.cx", "Camera.cx: 700\nCamera.width: 640\nCamera.height: 480")),
              AllOf(HasSubstr("Camera.cx"), HasSubstr("[0, 640]")));
}

TEST_F(SettingsTest, CorruptOrMissingFileIsFileError) {
  const std::string corrupt = Write("%YAML:1.0\nCamera.fx: [1, 2\nCamera.fy: {\n", "corrupt.yaml");
  try {
    LoadSettings(corrupt);
    FAIL() << "corrupt YAML loaded";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(corrupt), HasSubstr("line 3: not valid YAML")));
  }
  // A key without a value: the parser stops at the next line. Without the directive line the
  // line numbers still refer to the file as written.
  const std::string no_value = Write("Camera.fx: 5\nCamera.fy:\nCamera.cx: 3\n", "no_value.yaml");
  EXPECT_THAT([&] { LoadSettings(no_value); },
              ::testing::ThrowsMessage<FileError>(AllOf(HasSubstr(no_value), HasSubstr("line 3"))));
  const std::string missing = dir_.File("does_not_exist.yaml");
  try {
    LoadSettings(missing);
    FAIL() << "missing file loaded";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(missing), HasSubstr("does not exist")));
  }
  const std::string not_a_map = Write("%YAML:1.0\n- 1\n- 2\n", "list.yaml");
  EXPECT_THROW(LoadSettings(not_a_map), FileError);
}

TEST_F(SettingsTest, SensorRequirements) {
  const std::string path = Write(kMinimal);
  EXPECT_NO_THROW(LoadSettings(path, SensorType::kMonocular));
  try {
    LoadSettings(path, SensorType::kStereo);
    FAIL();
  } catch (const SettingsError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(path), HasSubstr("Camera.bf"), HasSubstr("missing")));
  }
  const std::string rgbd =
      Write(std::string(kMinimal) + "Camera.bf: 40\nThDepth: 40\n", "rgbd.yaml");
  EXPECT_NO_THROW(LoadSettings(rgbd, SensorType::kStereo));
  EXPECT_THAT([&] { LoadSettings(rgbd, SensorType::kRgbd); },
              ::testing::ThrowsMessage<SettingsError>(HasSubstr("DepthMapFactor")));
  Settings zero = LoadSettings(rgbd);
  zero.th_depth = 0.0;
  EXPECT_THAT(
      [&] { RequireSensorSettings(zero, SensorType::kStereo); },
      ::testing::ThrowsMessage<SettingsError>(AllOf(HasSubstr("ThDepth"), HasSubstr("stereo"))));
}

// A rectification block made with cv::stereoRectify for a synthetic rig.
std::string RectificationBlock(double* fx_rect, double* cx_rect, double* cy_rect, double* bf) {
  const cv::Mat k1 = (cv::Mat_<double>(3, 3) << 460, 0, 370, 0, 458, 245, 0, 0, 1);
  const cv::Mat k2 = (cv::Mat_<double>(3, 3) << 455, 0, 375, 0, 454, 250, 0, 0, 1);
  const cv::Mat d1 = (cv::Mat_<double>(1, 5) << -0.28, 0.07, 0.0002, 0.00002, 0.0);
  const cv::Mat d2 = (cv::Mat_<double>(1, 4) << -0.27, 0.075, -0.0001, -0.00003);
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.01, -0.005, 0.002), r;
  cv::Rodrigues(rvec, r);
  const cv::Mat t = (cv::Mat_<double>(3, 1) << -0.11, 0.001, 0.0005);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(k1, d1, k2, d2, cv::Size(752, 480), r, t, r1, r2, p1, p2, q,
                    cv::CALIB_ZERO_DISPARITY, 0.0);
  *fx_rect = p1.at<double>(0, 0);
  *cx_rect = p1.at<double>(0, 2);
  *cy_rect = p1.at<double>(1, 2);
  *bf = -p2.at<double>(0, 3);
  auto matrix = [](const std::string& key, const cv::Mat& m) {
    std::string text = key + ": !!opencv-matrix\n   rows: " + std::to_string(m.rows) +
                       "\n   cols: " + std::to_string(m.cols) + "\n   dt: d\n   data:[";
    char number[32];
    for (int i = 0; i < m.rows * m.cols; ++i) {
      std::snprintf(number, sizeof(number), "%s%.17g", i ? ", " : "",
                    m.at<double>(i / m.cols, i % m.cols));
      text += number;
    }
    return text + "]\n";  // "data:[" without a space, as in ORB-SLAM2's EuRoC.yaml
  };
  return "LEFT.height: 480\nLEFT.width: 752\n" + matrix("LEFT.K", k1) + matrix("LEFT.D", d1) +
         matrix("LEFT.R", r1) + matrix("LEFT.P", p1) + "RIGHT.height: 480\nRIGHT.width: 752\n" +
         matrix("RIGHT.K", k2) + matrix("RIGHT.D", d2) + matrix("RIGHT.R", r2) +
         matrix("RIGHT.P", p2);
}

std::string StereoFile(double fx_offset = 0.0) {
  double fx = 0, cx = 0, cy = 0, bf = 0;
  const std::string block = RectificationBlock(&fx, &cx, &cy, &bf);
  char camera[512];
  std::snprintf(
      camera, sizeof(camera),
      "%%YAML:1.0\nCamera.fx: %.17g\nCamera.fy: %.17g\nCamera.cx: %.17g\nCamera.cy: %.17g\n"
      "Camera.k1: 0\nCamera.k2: 0\nCamera.p1: 0\nCamera.p2: 0\nCamera.fps: 20\n"
      "Camera.bf: %.17g\nThDepth: 35\n",
      fx + fx_offset, fx, cx, cy, bf);
  return std::string(camera) + block +
         "ORBextractor.nFeatures: 1200\nORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 8\n"
         "ORBextractor.iniThFAST: 20\nORBextractor.minThFAST: 7\n";
}

TEST_F(SettingsTest, RectificationBlockAndRectifier) {
  const Settings s = LoadSettings(Write(StereoFile()), SensorType::kStereo);
  ASSERT_TRUE(s.rectification.has_value());
  EXPECT_EQ(s.rectification->left.size, cv::Size(752, 480));
  EXPECT_EQ(s.rectification->right.D.cols, 4);  // 1x4 kept as written
  EXPECT_EQ(s.rectification->left.D.cols, 5);
  EXPECT_EQ(s.camera.width, 752);  // taken from LEFT.width when Camera.width is absent
  EXPECT_NEAR(s.rectification->left.K.at<double>(1, 1), 458.0, 0);
  // The rectified images must be undistorted and row-aligned: a 3D point projects to the same row
  // in both rectified images, at columns differing by bf / z.
  const StereoRectifier rectifier(s);
  const cv::Mat k1 = s.rectification->left.K, k2 = s.rectification->right.K;
  // Raw pixels of a point seen by both cameras (rig from RectificationBlock), drawn as Gaussian
  // blobs centred on the exact sub-pixel positions.
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.01, -0.005, 0.002);
  const cv::Mat t = (cv::Mat_<double>(3, 1) << -0.11, 0.001, 0.0005);
  const std::vector<cv::Point3d> point{{0.3, -0.2, 3.0}};
  std::vector<cv::Point2d> raw_left, raw_right;
  cv::projectPoints(point, cv::Mat::zeros(3, 1, CV_64F), cv::Mat::zeros(3, 1, CV_64F), k1,
                    s.rectification->left.D, raw_left);
  cv::projectPoints(point, rvec, t, k2, s.rectification->right.D, raw_right);
  auto blob = [](const cv::Point2d& c) {
    cv::Mat image(480, 752, CV_32FC1, cv::Scalar(0));
    for (int v = 0; v < image.rows; ++v) {
      for (int u = 0; u < image.cols; ++u) {
        const double d2 = (u - c.x) * (u - c.x) + (v - c.y) * (v - c.y);
        if (d2 < 100) image.at<float>(v, u) = static_cast<float>(std::exp(-d2 / (2 * 1.5 * 1.5)));
      }
    }
    return image;
  };
  const cv::Mat left = blob(raw_left[0]), right = blob(raw_right[0]);
  cv::Mat left_rect, right_rect;
  rectifier.Rectify(left, right, &left_rect, &right_rect);
  ASSERT_EQ(left_rect.size(), cv::Size(752, 480));
  const cv::Moments ml = cv::moments(left_rect, false), mr = cv::moments(right_rect, false);
  const cv::Point2d cl(ml.m10 / ml.m00, ml.m01 / ml.m00), cr(mr.m10 / mr.m00, mr.m01 / mr.m00);
  // Expected rectified position of the point: K_rect * R1 * X.
  const cv::Mat x_rect = s.rectification->left.R * (cv::Mat_<double>(3, 1) << 0.3, -0.2, 3.0);
  const double z = x_rect.at<double>(2);
  EXPECT_NEAR(cl.x, s.camera.fx * x_rect.at<double>(0) / z + s.camera.cx, 0.1);
  EXPECT_NEAR(cl.y, s.camera.fy * x_rect.at<double>(1) / z + s.camera.cy, 0.1);
  EXPECT_NEAR(cl.y, cr.y, 0.1);                    // row-aligned
  EXPECT_NEAR(cl.x - cr.x, s.camera.bf / z, 0.1);  // disparity bf / z

  EXPECT_THROW(rectifier.Rectify(left(cv::Rect(0, 0, 100, 100)), right, &left_rect, &right_rect),
               InvalidArgument);
  EXPECT_THAT(
      [&] { StereoRectifier bad(LoadSettings(Write(kMinimal, "mono.yaml"))); },
      ::testing::ThrowsMessage<SettingsError>(AllOf(HasSubstr("mono.yaml"), HasSubstr("LEFT.K"))));
}

TEST_F(SettingsTest, RectificationErrors) {
  // Camera.fx must be the rectified fx of LEFT.P.
  EXPECT_THAT(ErrorOf(StereoFile(2.0)), AllOf(HasSubstr("Camera.fx"), HasSubstr("LEFT.P[0][0]")));
  // A missing part of the block, a wrong shape, a non-rotation.
  std::string text = StereoFile();
  const size_t at = text.find("RIGHT.R:");
  EXPECT_THAT(ErrorOf(text.substr(0, at) + "RIGHT.R: 3\n" + text.substr(text.find("RIGHT.P:"))),
              AllOf(HasSubstr("RIGHT.R"), HasSubstr("opencv-matrix")));
  EXPECT_THAT(ErrorOf(text.substr(0, at) + text.substr(text.find("RIGHT.P:"))),
              AllOf(HasSubstr("RIGHT.R"), HasSubstr("missing")));
  EXPECT_THAT(ErrorOf(text.substr(0, at) +
                      "RIGHT.R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                      "   data: [1, 0, 0, 0, 2, 0, 0, 0, 1]\n" +
                      text.substr(text.find("RIGHT.P:"))),
              AllOf(HasSubstr("RIGHT.R"), HasSubstr("rotation")));
  EXPECT_THAT(
      ErrorOf(
          text.substr(0, at) +
          "RIGHT.R: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [1, 0, 0, 1]\n" +
          text.substr(text.find("RIGHT.P:"))),
      AllOf(HasSubstr("RIGHT.R"), HasSubstr("3x3"), HasSubstr("got 2x2")));
}

void ExpectSameSettings(const Settings& a, const Settings& b) {
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.fy, b.camera.fy);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.distortion, b.camera.distortion);
  EXPECT_EQ(a.camera.bf, b.camera.bf);
  EXPECT_EQ(a.camera.depth_map_factor, b.camera.depth_map_factor);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.th_depth, b.th_depth);
  EXPECT_EQ(a.extractor.num_features, b.extractor.num_features);
  EXPECT_EQ(a.extractor.scale_factor, b.extractor.scale_factor);
  EXPECT_EQ(a.extractor.num_levels, b.extractor.num_levels);
  EXPECT_EQ(a.extractor.initial_fast_threshold, b.extractor.initial_fast_threshold);
  EXPECT_EQ(a.extractor.min_fast_threshold, b.extractor.min_fast_threshold);
  EXPECT_EQ(a.descriptor, b.descriptor);
  EXPECT_EQ(a.descriptor_model, b.descriptor_model);
  EXPECT_EQ(a.descriptor_executor, b.descriptor_executor);
  EXPECT_EQ(a.descriptor_precision, b.descriptor_precision);
  EXPECT_EQ(a.onnx.patch_size, b.onnx.patch_size);
  EXPECT_EQ(a.onnx.patch_support, b.onnx.patch_support);
  EXPECT_EQ(a.onnx.rotate, b.onnx.rotate);
  EXPECT_EQ(a.onnx.normalization, b.onnx.normalization);
  EXPECT_EQ(a.onnx.input_scale, b.onnx.input_scale);
  EXPECT_EQ(a.onnx.input_offset, b.onnx.input_offset);
  EXPECT_EQ(a.onnx.output_dims, b.onnx.output_dims);
  EXPECT_EQ(a.onnx.l2_normalize, b.onnx.l2_normalize);
  EXPECT_EQ(a.vocabulary_path, b.vocabulary_path);
  for (const auto& [ma, mb] : {std::pair{a.matcher_orb, b.matcher_orb},
                               {a.matcher_tfeat, b.matcher_tfeat},
                               {a.matcher_onnx, b.matcher_onnx}}) {
    EXPECT_EQ(ma.strict, mb.strict);
    EXPECT_EQ(ma.loose, mb.loose);
    EXPECT_EQ(ma.ratio, mb.ratio);
  }
  EXPECT_EQ(a.deterministic, b.deterministic);
  EXPECT_EQ(a.busy_mapper_wait_ms, b.busy_mapper_wait_ms);
  EXPECT_EQ(a.rotation_only_seconds, b.rotation_only_seconds);
  EXPECT_EQ(a.clear_bad_point_links, b.clear_bad_point_links);
  ASSERT_EQ(a.rectification.has_value(), b.rectification.has_value());
  if (a.rectification) {
    for (const auto& [sa, sb] : {std::pair{a.rectification->left, b.rectification->left},
                                 {a.rectification->right, b.rectification->right}}) {
      EXPECT_EQ(sa.size, sb.size);
      for (const auto& [ma, mb] :
           {std::pair{sa.K, sb.K}, {sa.D, sb.D}, {sa.R, sb.R}, {sa.P, sb.P}}) {
        ASSERT_EQ(ma.size(), mb.size());
        EXPECT_EQ(cv::norm(ma, mb, cv::NORM_INF), 0.0);
      }
    }
  }
}

TEST_F(SettingsTest, WriteThenLoadRoundTrips) {
  // Awkward values: many digits, non-default keys, a rectification block.
  Settings s = LoadSettings(
      Write(StereoFile() + "Descriptor.model: m.onnx\nVocabulary.path: v.bin\n", "stereo.yaml"));
  s.camera.distortion = {0.1 + 0.2, -1e-7, 1.0 / 3.0, 0.0, 2.5e-5};
  s.camera.depth_map_factor = 5208.0;
  s.fps = 29.97;
  s.rgb = false;
  s.th_depth = 37.123456789012345;
  s.extractor = {1500, 1.15, 6, 25, 5};
  s.descriptor = DescriptorType::kTFeat;
  s.descriptor_executor = DescriptorExecutor::kOpenCv;
  s.matcher_orb = {45.0, 90.5, 0.65};
  s.matcher_tfeat = {0.3333333333333333, 1.7, 0.9};
  s.deterministic = true;
  s.busy_mapper_wait_ms = 37.5;
  s.rotation_only_seconds = 0.25;
  s.clear_bad_point_links = false;
  const std::string out = dir_.File("written.yaml");
  WriteSettings(out, s);
  ExpectSameSettings(LoadSettings(out, SensorType::kStereo), s);

  // A monocular file without size and rectification round-trips too.
  const Settings mono = LoadSettings(Write(
      kMinimal + std::string("Descriptor.model: \"a b/c.onnx\"\nDescriptor.precision: int8\n")));
  WriteSettings(out, mono);
  const Settings again = LoadSettings(out);
  ExpectSameSettings(again, mono);
  EXPECT_EQ(again.camera.width, 0);

  // The generic onnx descriptor's keys (issue 20).
  const Settings onnx = LoadSettings(
      Write(kMinimal + std::string("Descriptor.type: onnx\nDescriptor.model: n.onnx\n"
                                   "Descriptor.patchSize: 40\nDescriptor.patchSupport: 36.5\n"
                                   "Descriptor.rotate: 0\nDescriptor.normalization: fixed\n"
                                   "Descriptor.inputScale: 0.00392156862745098\n"
                                   "Descriptor.inputOffset: -0.5\nDescriptor.outputDims: 64\n"
                                   "Descriptor.l2Normalize: 0\nMatcher.onnx.strict: 0.41\n"
                                   "Matcher.onnx.loose: 0.93\nMatcher.onnx.ratio: 0.85\n")));
  EXPECT_EQ(onnx.descriptor, DescriptorType::kOnnx);
  EXPECT_EQ(onnx.onnx.patch_size, 40);
  EXPECT_EQ(onnx.onnx.normalization, DescriptorNormalization::kFixed);
  EXPECT_EQ(onnx.onnx.output_dims, 64);
  EXPECT_FALSE(onnx.onnx.rotate);
  EXPECT_DOUBLE_EQ(onnx.Matcher().strict, 0.41);
  WriteSettings(out, onnx);
  ExpectSameSettings(LoadSettings(out), onnx);
}

// Every shipped settings file loads for its sensor, with the published numbers.
TEST(ShippedSettingsTest, AllExamplesLoad) {
  const std::string root = testing::SourceDir() + "/Examples/";
  struct Shipped {
    const char* file;
    SensorType sensor;
    double fx, cx, k1, bf, fps;
    int width, features;
  };
  const Shipped shipped[] = {
      {"Monocular/TUM1.yaml", SensorType::kMonocular, 517.306408, 318.643040, 0.262383, 0, 30, 640,
       1000},
      {"Monocular/TUM2.yaml", SensorType::kMonocular, 520.908620, 325.141442, 0.231222, 0, 30, 640,
       1000},
      {"Monocular/TUM3.yaml", SensorType::kMonocular, 535.4, 320.1, 0.0, 0, 30, 640, 1000},
      {"Monocular/EuRoC.yaml", SensorType::kMonocular, 458.654, 367.215, -0.28340811, 0, 20, 752,
       1000},
      {"Monocular/KITTI00-02.yaml", SensorType::kMonocular, 718.856, 607.1928, 0, 0, 10, 1241,
       2000},
      {"Monocular/KITTI03.yaml", SensorType::kMonocular, 721.5377, 609.5593, 0, 0, 10, 1242, 2000},
      {"Monocular/KITTI04-12.yaml", SensorType::kMonocular, 707.0912, 601.8873, 0, 0, 10, 1226,
       2000},
      {"RGB-D/TUM1.yaml", SensorType::kRgbd, 517.306408, 318.643040, 0.262383, 40, 30, 640, 1000},
      {"RGB-D/TUM2.yaml", SensorType::kRgbd, 520.908620, 325.141442, 0.231222, 40, 30, 640, 1000},
      {"RGB-D/TUM3.yaml", SensorType::kRgbd, 535.4, 320.1, 0.0, 40, 30, 640, 1000},
      {"Stereo/KITTI00-02.yaml", SensorType::kStereo, 718.856, 607.1928, 0, 386.1448, 10, 1241,
       2000},
      {"Stereo/KITTI03.yaml", SensorType::kStereo, 721.5377, 609.5593, 0, 387.5744, 10, 1242, 2000},
      {"Stereo/KITTI04-12.yaml", SensorType::kStereo, 707.0912, 601.8873, 0, 379.8145, 10, 1226,
       2000},
  };
  for (const Shipped& e : shipped) {
    SCOPED_TRACE(e.file);
    const Settings s = LoadSettings(root + e.file, e.sensor);
    EXPECT_DOUBLE_EQ(s.camera.fx, e.fx);
    EXPECT_DOUBLE_EQ(s.camera.cx, e.cx);
    EXPECT_DOUBLE_EQ(s.camera.distortion[0], e.k1);
    EXPECT_DOUBLE_EQ(s.camera.bf, e.bf);
    EXPECT_DOUBLE_EQ(s.fps, e.fps);
    EXPECT_EQ(s.camera.width, e.width);
    EXPECT_EQ(s.extractor.num_features, e.features);
    EXPECT_TRUE(s.unknown_keys.empty());
    EXPECT_EQ(s.descriptor, DescriptorType::kOrb);
    // The TFeat thresholds measured with the shipped model (the defaults, docs/settings.md): the
    // files carried 0.7 / 1.0 placeholders long after the measurement.
    const Settings defaults;
    EXPECT_DOUBLE_EQ(s.matcher_tfeat.strict, defaults.matcher_tfeat.strict);
    EXPECT_DOUBLE_EQ(s.matcher_tfeat.loose, defaults.matcher_tfeat.loose);
    EXPECT_DOUBLE_EQ(s.matcher_tfeat.ratio, defaults.matcher_tfeat.ratio);
    EXPECT_EQ(
        s.descriptor_model,
        fs::absolute(testing::SourceDir() + "/models/tfeat.onnx").lexically_normal().string());
    if (e.sensor == SensorType::kStereo) {
      EXPECT_DOUBLE_EQ(s.th_depth, 35.0);
    }
  }
  EXPECT_DOUBLE_EQ(LoadSettings(root + "RGB-D/TUM1.yaml").camera.depth_map_factor, 5000.0);
  EXPECT_DOUBLE_EQ(LoadSettings(root + "RGB-D/TUM2.yaml").camera.depth_map_factor, 5208.0);
  EXPECT_DOUBLE_EQ(LoadSettings(root + "RGB-D/TUM1.yaml").camera.distortion[4], 1.163314);
  EXPECT_NEAR(LoadSettings(root + "RGB-D/TUM1.yaml").ClosePointDepth(), 40.0 * 40.0 / 517.306408,
              1e-12);

  // EuRoC stereo: rectified intrinsics and bf from the rectification script.
  const Settings euroc = LoadSettings(root + "Stereo/EuRoC.yaml", SensorType::kStereo);
  ASSERT_TRUE(euroc.rectification.has_value());
  EXPECT_EQ(euroc.extractor.num_features, 1200);
  EXPECT_NEAR(euroc.camera.bf, 47.9, 0.2);
  EXPECT_NEAR(euroc.camera.Baseline(), 0.110078, 1e-5);  // |t| of cam1_from_cam0
  EXPECT_FALSE(euroc.camera.HasDistortion());
  EXPECT_DOUBLE_EQ(euroc.rectification->left.K.at<double>(0, 0), 458.654);
  EXPECT_DOUBLE_EQ(euroc.rectification->right.K.at<double>(0, 2), 379.999);
  EXPECT_DOUBLE_EQ(euroc.rectification->right.D.at<double>(0, 0), -0.28368365);
  EXPECT_DOUBLE_EQ(euroc.rectification->left.P.at<double>(0, 0), euroc.camera.fx);
  // R agrees with ORB-SLAM2's published EuRoC rectification.
  EXPECT_NEAR(euroc.rectification->left.R.at<double>(0, 2), 0.008079580483432283, 1e-9);
  EXPECT_NEAR(euroc.rectification->right.R.at<double>(1, 2), -0.007035845251224894, 1e-9);
}

}  // namespace
}  // namespace dfslam
