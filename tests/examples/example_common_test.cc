// Bad-input behaviour of the shared driver of the example binaries (Examples/example_common.h):
// outputs refused before the run (inputs, folders, duplicates, unwritable folders), errors on a
// frame naming its image file, an empty frame list naming the file that lists the frames.
#include "example_common.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/types.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dfslam/io/map_id_io.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/error.h"
#include "system/system_test_support.h"
#include "testing/test_support.h"

namespace dfslam::examples {
namespace {

using ::testing::HasSubstr;

const ExampleInfo kMonoInfo = {
    "mono_test", SensorType::kMonocular, "VOCAB SETTINGS SEQUENCE", "", "", {3},
    TrajectoryFormat::kTum, "CameraTrajectory.txt"};

// A monocular reader of `count` frames whose images have the given size.
class FakeReader final : public DatasetReader {
 public:
  FakeReader(size_t count, cv::Size size) : count_(count), size_(size) {}
  SensorType sensor() const override { return SensorType::kMonocular; }
  size_t size() const override { return count_; }
  double timestamp(size_t i) const override { return 0.1 * static_cast<double>(i + 1); }
  DatasetFrame Read(size_t i) const override {
    DatasetFrame frame;
    frame.index = i;
    frame.timestamp = timestamp(i);
    frame.image = cv::Mat(size_, CV_8UC1, cv::Scalar(0));
    frame.image_path = "/fake/rgb/" + std::to_string(i) + ".png";
    return frame;
  }

 private:
  size_t count_;
  cv::Size size_;
};

std::string Settings() {
  // Committed, 640x480 (data/benchmark/ holds generated sequences that a clean clone lacks).
  return testing::SourceDir() + "/Examples/Monocular/TUM1.yaml";
}
std::string Vocabulary() { return testing::SourceDir() + "/Vocabulary/orb.dfvoc"; }

ExampleArgs Parse(const std::vector<std::string>& words, const ExampleInfo& info = kMonoInfo) {
  std::vector<std::string> storage = {info.program};
  storage.insert(storage.end(), words.begin(), words.end());
  std::vector<char*> argv;
  for (std::string& w : storage) argv.push_back(w.data());
  return ParseExampleArgs(info, static_cast<int>(argv.size()), argv.data()).value();
}

// The message of the FileError that RunExample throws before it runs anything.
std::string RefusalOf(const ExampleArgs& args) {
  const FakeReader reader(3, cv::Size(640, 480));
  try {
    RunExample(kMonoInfo, args, reader);
  } catch (const FileError& e) {
    return e.what();
  }
  return "(not refused)";
}

TEST(ExampleOutputsTest, OutputNamingAnInputIsRefusedAndTheInputKept) {
  testing::TempDir dir;
  const std::string settings = dir.File("settings.yaml");
  const std::string contents = "%YAML:1.0\nCamera.fx: 1\n";
  testing::WriteTextFile(settings, contents);
  const std::string message =
      RefusalOf(Parse({Vocabulary(), settings, dir.path(), "--output", settings}));
  EXPECT_THAT(message, HasSubstr(settings));
  EXPECT_THAT(message, HasSubstr("--output"));
  EXPECT_THAT(message, HasSubstr("SETTINGS input"));
  // The same file through another spelling, and the vocabulary through --keyframes.
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), settings, dir.path(), "--output",
                               dir.path() + "/./settings.yaml"})),
              HasSubstr("SETTINGS input"));
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), settings, dir.path(), "--output", dir.File("o.txt"),
                               "--keyframes", Vocabulary()})),
              HasSubstr("VOCAB input"));
  struct stat st {};
  ASSERT_EQ(::stat(settings.c_str(), &st), 0);
  EXPECT_EQ(static_cast<size_t>(st.st_size), contents.size());  // untouched
}

TEST(ExampleOutputsTest, TwoOutputsNamingOneFileAreRefused) {
  testing::TempDir dir;
  const std::string message =
      RefusalOf(Parse({Vocabulary(), Settings(), dir.path(), "--output", dir.File("o.txt"),
                       "--keyframes", dir.path() + "/./o.txt"}));
  EXPECT_THAT(message, HasSubstr("is also named by --keyframes"));
}

TEST(ExampleOutputsTest, FolderOrUnwritableOutputIsRefusedBeforeTheRun) {
  testing::TempDir dir;
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), Settings(), dir.path(), "--output", dir.path()})),
              HasSubstr("is a folder"));
  const std::string fifo = dir.File("fifo");  // a FIFO or device would become a plain file
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), Settings(), dir.path(), "--output",
                               dir.File("o.txt"), "--keyframes", fifo})),
              HasSubstr("--keyframes: is not a regular file"));
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  std::filesystem::remove(fifo);
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), Settings(), dir.path(), "--output",
                               dir.File("o.txt"), "--summary", "/proc/dfslam_summary.json"})),
              HasSubstr("--summary: cannot create a file in its folder '/proc'"));
  EXPECT_THAT(RefusalOf(Parse({Vocabulary(), Settings(), dir.path(), "--output",
                               dir.File("missing/o.txt")})),
              HasSubstr("does not exist"));
  // A successful probe leaves nothing behind.
  EXPECT_THROW(RunExample(kMonoInfo,
                          Parse({Vocabulary(), Settings(), dir.path(), "--output",
                                 dir.File("o.txt")}),
                          FakeReader(0, cv::Size(640, 480))),
               DatasetError);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(ExampleRunTest, EmptyFrameListNamesTheListingArgument) {
  testing::TempDir dir;
  const ExampleArgs args =
      Parse({Vocabulary(), Settings(), dir.File("associations.txt"), "--output", dir.File("o")});
  const FakeReader reader(0, cv::Size(640, 480));
  try {
    RunExample(kMonoInfo, args, reader);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr(dir.File("associations.txt")));
    EXPECT_THAT(e.what(), HasSubstr("no frames"));
  }
}

TEST(ExampleRunTest, WrongSizeImageErrorNamesTheImageFileAndFrame) {
  testing::TempDir dir;
  const ExampleArgs args = Parse(
      {Vocabulary(), Settings(), dir.path(), "--output", dir.File("o.txt"), "--progress", "0"});
  const FakeReader reader(2, cv::Size(320, 240));
  try {
    RunExample(kMonoInfo, args, reader);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/fake/rgb/0.png"));
    EXPECT_THAT(e.what(), HasSubstr("frame 0"));
    EXPECT_THAT(e.what(), HasSubstr("320x240"));
  }
  struct stat st {};
  EXPECT_NE(::stat(dir.File("o.txt").c_str(), &st), 0);  // nothing written
}

TEST(TimesFileReaderTest, BadTimesFilesAndMissingImagesAreRefusedAtOpen) {
  testing::TempDir dir;
  const std::string times = dir.File("times.txt");
  for (const char* name : {"100.png", "200.png"}) testing::WriteTextFile(dir.File(name), "x");
  auto message_of = [&](const std::string& contents) -> std::string {
    testing::WriteTextFile(times, contents);
    try {
      TimesFileReader reader(dir.path(), "", times);
      return "(opened, " + std::to_string(reader.size()) + " frames)";
    } catch (const DatasetError& e) {
      return e.what();
    }
  };
  EXPECT_EQ(message_of("# ok\n100\n200\n"), "(opened, 2 frames)");
  const std::string missing = message_of("100\n200\n300\n");
  EXPECT_THAT(missing, HasSubstr(dir.File("300.png")));
  EXPECT_THAT(missing, HasSubstr("frame 2"));
  EXPECT_THAT(message_of("100\n1.5\n"), HasSubstr("line 2"));
  EXPECT_THAT(message_of("200\n100\n"), HasSubstr("strictly increase"));
  EXPECT_THAT(message_of("100\n100\n"), HasSubstr("strictly increase"));
  EXPECT_THAT(message_of("# nothing\n"), HasSubstr("no timestamps"));
}

TEST(ExampleArgsTest, MalformedCommandLinesAreRefused) {
  const std::vector<std::vector<std::string>> bad = {
      {"a", "b"},                            // too few positional arguments
      {"a", "b", "c", "d"},                  // too many
      {"a", "b", "c", "--bogus"},            // unknown option
      {"a", "b", "c", "--max-frames", "-1"}, // negative count
      {"a", "b", "c", "--max-frames"},       // missing value
      {"a", "b", "c", "--descriptor", "sift"},
      {"a", "b", "c", "--format", "csv"},
      {"a", "b", "c", "--deterministic=1"},  // a flag with a value
      {"", "b", "c"},                        // an empty positional argument
  };
  for (const auto& words : bad) {
    EXPECT_THROW(Parse(words), InvalidArgument) << words.back();
  }
}

TEST(ExampleArgsTest, ProgressMustFitAnInt) {
  EXPECT_EQ(Parse({"a", "b", "c", "--progress", "2147483647"}).progress_every, 2147483647);
  EXPECT_EQ(Parse({"a", "b", "c", "--progress=0"}).progress_every, 0);
  // 2^32 + 1 used to wrap to 1; 2^31 to a negative count.
  for (const char* bad : {"4294967297", "2147483648", "-1", "1.5", "10abc"}) {
    try {
      Parse({"a", "b", "c", "--progress", bad});
      ADD_FAILURE() << "--progress " << bad << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_THAT(e.what(), HasSubstr("--progress"));
      EXPECT_THAT(e.what(), HasSubstr(std::string("'") + bad + "'"));
    }
  }
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

const ExampleInfo kRgbdInfo = {
    "rgbd_test", SensorType::kRgbd, "VOCAB SETTINGS SEQUENCE ASSOCIATIONS", "", "", {4},
    TrajectoryFormat::kTum, "CameraTrajectory.txt"};

// Rendered RGB-D frames of tum_handheld (the System tests' cached sequence); the frames listed in
// `bad` fail to read as a corrupt image file does.
class RenderedRgbdReader final : public DatasetReader {
 public:
  RenderedRgbdReader(int count, std::vector<size_t> bad) : count_(count), bad_(std::move(bad)) {}
  SensorType sensor() const override { return SensorType::kRgbd; }
  size_t size() const override { return static_cast<size_t>(count_); }
  double timestamp(size_t i) const override { return Frames()[i].timestamp; }
  DatasetFrame Read(size_t i) const override {
    DatasetFrame frame;
    frame.index = i;
    frame.timestamp = timestamp(i);
    frame.image_path = "/fake/rgb/" + std::to_string(i) + ".png";
    frame.second_path = "/fake/depth/" + std::to_string(i) + ".png";
    if (std::find(bad_.begin(), bad_.end(), i) != bad_.end()) {
      throw DatasetError(DescribeProblem(frame.image_path, "", "cannot read or decode image"));
    }
    frame.image = Frames()[i].image;
    frame.second = Frames()[i].depth_tum;
    return frame;
  }

 private:
  const std::vector<synth::SyntheticFrame>& Frames() const {
    return system_testing::HandheldSequence(count_).frames;
  }
  int count_;
  std::vector<size_t> bad_;
};

ExampleArgs ParseRgbd(const std::vector<std::string>& words) { return Parse(words, kRgbdInfo); }

std::vector<std::string> RgbdWords(const testing::TempDir& dir) {
  system_testing::WriteTumSettings(dir.File("settings.yaml"));
  return {Vocabulary(), dir.File("settings.yaml"), dir.path(), dir.File("assoc.txt"),
          "--deterministic", "--no-loop-closing", "--progress", "0",
          "--output", dir.File("o.txt"), "--summary", dir.File("s.json"),
          "--map-ids", dir.File("ids.txt")};
}

TEST(ExampleBadFrameTest, CorruptFrameIsSkippedAndCounted) {
  testing::TempDir dir;
  const RenderedRgbdReader reader(12, {5});
  const RunSummary s = RunExample(kRgbdInfo, ParseRgbd(RgbdWords(dir)), reader);
  EXPECT_EQ(s.frames, 11);
  EXPECT_EQ(s.frames_skipped, 1);
  EXPECT_FALSE(s.partial);
  EXPECT_EQ(s.init_frame, 0);
  EXPECT_EQ(s.frames_tracked, 11);
  EXPECT_EQ(s.trajectory_poses, 11);
  EXPECT_EQ(s.maps, 1);
  ASSERT_EQ(s.frames_per_map.size(), 1u);
  EXPECT_EQ(s.frames_per_map[0], std::make_pair(0, 11));
  const Trajectory trajectory = ReadTrajectory(dir.File("o.txt"), TrajectoryFormat::kTum);
  ASSERT_EQ(trajectory.size(), 11u);
  const std::string json = ReadText(dir.File("s.json"));
  EXPECT_THAT(json, HasSubstr("\"frames_skipped\": 1"));
  EXPECT_THAT(json, HasSubstr("\"partial\": false"));
  EXPECT_THAT(json, HasSubstr("\"frames_per_map\": {\"0\": 11}"));
  // One map id per pose, read back against the trajectory (timestamps checked).
  const std::vector<int> ids = ReadMapIds(dir.File("ids.txt"), trajectory, TrajectoryFormat::kTum);
  EXPECT_EQ(ids, std::vector<int>(11, 0));
}

TEST(ExampleBadFrameTest, StopWritesThePartialOutputsAndSaysSo) {
  testing::TempDir dir;
  std::vector<std::string> words = RgbdWords(dir);
  words.insert(words.end(), {"--on-bad-frame", "stop"});
  const RenderedRgbdReader reader(12, {7});
  try {
    RunExample(kRgbdInfo, ParseRgbd(words), reader);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/fake/rgb/7.png"));
    EXPECT_THAT(e.what(), HasSubstr("partial run"));
    EXPECT_THAT(e.what(), HasSubstr("after 7 frames"));
  }
  EXPECT_EQ(ReadTrajectory(dir.File("o.txt"), TrajectoryFormat::kTum).size(), 7u);
  const std::string json = ReadText(dir.File("s.json"));
  EXPECT_THAT(json, HasSubstr("\"partial\": true"));
  EXPECT_THAT(json, HasSubstr("/fake/rgb/7.png"));
}

TEST(ExampleBadFrameTest, FailureOnTheFirstFrameWritesNothing) {
  testing::TempDir dir;
  const RenderedRgbdReader reader(3, {0});
  std::vector<std::string> words = RgbdWords(dir);
  words.insert(words.end(), {"--on-bad-frame", "stop"});
  EXPECT_THROW(RunExample(kRgbdInfo, ParseRgbd(words), reader), DatasetError);
  struct stat st {};
  EXPECT_NE(::stat(dir.File("o.txt").c_str(), &st), 0);
}

TEST(ExampleBadFrameTest, OnBadFrameValuesAreChecked) {
  EXPECT_FALSE(Parse({"a", "b", "c"}).stop_on_bad_frame);
  EXPECT_TRUE(Parse({"a", "b", "c", "--on-bad-frame=stop"}).stop_on_bad_frame);
  EXPECT_FALSE(Parse({"a", "b", "c", "--on-bad-frame", "skip"}).stop_on_bad_frame);
  EXPECT_THROW(Parse({"a", "b", "c", "--on-bad-frame", "ignore"}), InvalidArgument);
  EXPECT_THROW(Parse({"a", "b", "c", "--map-ids", ""}), InvalidArgument);
}

TEST(ExampleNoMapTest, ARunWithoutAMapSaysWhy) {
  testing::TempDir dir;
  const ExampleArgs args = Parse({Vocabulary(), Settings(), dir.path(), "--output",
                                  dir.File("o.txt"), "--progress", "0", "--deterministic"});
  const FakeReader reader(3, cv::Size(640, 480));  // black frames: no keypoints
  const RunSummary s = RunExample(kMonoInfo, args, reader);
  EXPECT_EQ(s.init_frame, -1);
  EXPECT_THAT(s.no_map_reason, HasSubstr("keypoints"));
  EXPECT_THAT(s.no_map_reason, HasSubstr("ORBextractor.nFeatures"));
}

TEST(ExampleRealtimeTest, RealtimeValuesAreChecked) {
  EXPECT_EQ(Parse({"a", "b", "c"}).realtime, RealtimeMode::kOff);
  EXPECT_EQ(Parse({"a", "b", "c", "--realtime"}).realtime, RealtimeMode::kWait);
  EXPECT_EQ(Parse({"a", "b", "c", "--realtime=wait"}).realtime, RealtimeMode::kWait);
  EXPECT_EQ(Parse({"a", "b", "c", "--realtime=drop"}).realtime, RealtimeMode::kDrop);
  EXPECT_THROW(Parse({"a", "b", "c", "--realtime=fast"}), InvalidArgument);
  EXPECT_THROW(Parse({"a", "b", "c", "--realtime="}), InvalidArgument);
}

// Black monocular frames `step` seconds apart whose reading takes `read_delay` (a slow camera
// pipeline), so that a paced run falls behind the clock when read_delay > step.
class PacedReader final : public DatasetReader {
 public:
  PacedReader(size_t count, double step, double read_delay)
      : count_(count), step_(step), read_delay_(read_delay) {}
  SensorType sensor() const override { return SensorType::kMonocular; }
  size_t size() const override { return count_; }
  double timestamp(size_t i) const override { return 10.0 + step_ * static_cast<double>(i); }
  DatasetFrame Read(size_t i) const override {
    std::this_thread::sleep_for(std::chrono::duration<double>(read_delay_));
    DatasetFrame frame;
    frame.index = i;
    frame.timestamp = timestamp(i);
    frame.image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(0));
    return frame;
  }

 private:
  size_t count_;
  double step_, read_delay_;
};

RunSummary RunPaced(const PacedReader& reader, const std::string& realtime) {
  testing::TempDir dir;
  std::vector<std::string> words = {
      Vocabulary(), Settings(), dir.path(),        "--output",  dir.File("o.txt"),
      "--progress", "0",        "--deterministic", "--summary", dir.File("s.json")};
  if (!realtime.empty()) words.push_back(realtime);
  const RunSummary s = RunExample(kMonoInfo, Parse(words), reader);
  const std::string json = ReadText(dir.File("s.json"));
  EXPECT_THAT(json, HasSubstr("\"frames_late\": " + std::to_string(s.frames_late)));
  EXPECT_THAT(json, HasSubstr("\"frames_dropped\": " + std::to_string(s.frames_dropped)));
  return s;
}

TEST(ExampleRealtimeTest, FramesAreFedAtTheirTimestamps) {
  const PacedReader reader(6, 0.1, 0.0);  // 0.5 s from the first frame to the last
  const RunSummary paced = RunPaced(reader, "--realtime");
  EXPECT_GE(paced.total_seconds, 0.5);
  EXPECT_EQ(paced.frames, 6);
  EXPECT_EQ(paced.frames_in_sequence, 6);
  EXPECT_EQ(paced.frames_dropped, 0);
  const RunSummary free_running = RunPaced(reader, "");
  EXPECT_LT(free_running.total_seconds, 0.5);
  EXPECT_EQ(free_running.frames_late, 0);
}

TEST(ExampleRealtimeTest, LateFramesAreCountedAndDroppedWithDrop) {
  // Frames 5 ms apart, 40 ms to read one: the run cannot keep up.
  const PacedReader reader(10, 0.005, 0.04);
  const RunSummary wait = RunPaced(reader, "--realtime=wait");
  EXPECT_EQ(wait.frames, 10);  // every frame still runs, late
  EXPECT_GE(wait.frames_late, 8);
  EXPECT_EQ(wait.frames_dropped, 0);
  EXPECT_GT(wait.max_lag_ms, 100.0);
  const RunSummary drop = RunPaced(reader, "--realtime=drop");
  EXPECT_GE(drop.frames_dropped, 5);
  EXPECT_EQ(drop.frames_late, drop.frames_dropped);
  EXPECT_EQ(drop.frames + drop.frames_dropped, 10);  // a dropped frame is not passed on
}

}  // namespace
}  // namespace dfslam::examples
