#include "dfslam/io/trajectory_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {
using ::testing::AllOf;
using ::testing::HasSubstr;

// Random poses; timestamps either EuRoC-like (1.4e9 s from ns) or small synthetic ones.
Trajectory RandomTrajectory(int n, bool large_times, uint64_t seed) {
  Random random(seed);
  Trajectory trajectory;
  int64_t ns = large_times ? 1403715273262142976LL : 0;
  for (int i = 0; i < n; ++i) {
    ns += 50000000 + random.UniformInt(-999, 999);
    TimedPose pose;
    pose.timestamp = NanosecondsToSeconds(ns);
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another trajectory).
    const double q3 = random.Gaussian(), q2 = random.Gaussian(), q1 = random.Gaussian(),
                 q0 = random.Gaussian();
    const double z = random.Uniform(-5, 5), y = random.Uniform(-50, 50),
                 x = random.Uniform(-50, 50);
    pose.world_from_cam = Rigid3d(Eigen::Quaterniond(q0, q1, q2, q3), Eigen::Vector3d(x, y, z));
    trajectory.push_back(pose);
  }
  return trajectory;
}

// Rotation difference as the matrix norm (sign-invariant for quaternions).
double PoseDifference(const Rigid3d& a, const Rigid3d& b) {
  return std::max(
      (a.translation - b.translation).cwiseAbs().maxCoeff(),
      (a.rotation.toRotationMatrix() - b.rotation.toRotationMatrix()).cwiseAbs().maxCoeff());
}

class TrajectoryIoTest : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

TEST_F(TrajectoryIoTest, RoundTripsInAllFormats) {
  for (bool large_times : {true, false}) {
    const Trajectory original = RandomTrajectory(200, large_times, 7);
    for (TrajectoryFormat format :
         {TrajectoryFormat::kTum, TrajectoryFormat::kEuroc, TrajectoryFormat::kKitti}) {
      SCOPED_TRACE(TrajectoryFormatName(format));
      const std::string path = dir_.File(std::string("t_") + TrajectoryFormatName(format) + ".txt");
      WriteTrajectory(path, original, format);
      EXPECT_EQ(DetectTrajectoryFormat(path), format);
      const Trajectory read = ReadTrajectory(path, format);
      ASSERT_EQ(read.size(), original.size());
      double worst = 0.0;
      for (size_t i = 0; i < read.size(); ++i) {
        worst = std::max(worst, PoseDifference(read[i].world_from_cam, original[i].world_from_cam));
        if (format == TrajectoryFormat::kKitti) {
          ASSERT_EQ(read[i].timestamp, static_cast<double>(i));  // line index
        } else {
          ASSERT_EQ(read[i].timestamp, original[i].timestamp) << "frame " << i;  // exact
        }
      }
      EXPECT_LT(worst, 1e-9);
    }
  }
}

TEST_F(TrajectoryIoTest, TumTimestampsExactForArbitraryDoubles) {
  Trajectory t(3);
  t[0].timestamp = 0.1 + 0.2;  // 0.30000000000000004
  t[1].timestamp = 1.0 / 3.0;
  t[2].timestamp = 1305031102.175304;
  const std::string path = dir_.File("tum.txt");
  WriteTrajectory(path, t, TrajectoryFormat::kTum);
  const Trajectory read = ReadTrajectory(path, TrajectoryFormat::kTum);
  for (size_t i = 0; i < t.size(); ++i) EXPECT_EQ(read[i].timestamp, t[i].timestamp);
  // Fixed notation with at least microseconds, as TUM's scripts and evo expect.
  EXPECT_THAT(ReadFileToString(path), HasSubstr("\n1305031102.175304 "));
}

TEST_F(TrajectoryIoTest, EurocTimestampsAndColumns) {
  const std::string in = dir_.File("gt.csv");
  // Ground-truth layout: extra columns (velocity, biases) are ignored.
  testing::WriteTextFile(
      in,
      "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
      "q_RS_z [],v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x\n"
      "1403715273262142976,0.878612,2.142470,0.947262,0.060514,-0.828459,-0.058956,"
      "-0.553641,0.009474,-0.014009,-0.002145,-0.002229\n"
      "1403715273267142912,0.878597,2.142451,0.947241,0.060457,-0.828481,-0.058894,"
      "-0.553622,0.008,-0.01,-0.002,-0.002\n");
  const Trajectory t = ReadTrajectory(in, TrajectoryFormat::kEuroc);
  ASSERT_EQ(t.size(), 2u);
  // A double resolves 238 ns at 1.4e9 s: the nanoseconds come back to within half of that.
  EXPECT_NEAR(static_cast<double>(SecondsToNanoseconds(t[0].timestamp) - 1403715273262142976LL),
              0.0, 120.0);
  EXPECT_NEAR(static_cast<double>(SecondsToNanoseconds(t[1].timestamp) - 1403715273267142912LL),
              0.0, 120.0);
  EXPECT_NEAR(t[0].world_from_cam.translation.y(), 2.142470, 1e-12);
  // q w x y z order.
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(0.060514, -0.828459, -0.058956, -0.553641).normalized();
  EXPECT_NEAR(t[0].world_from_cam.rotation.angularDistance(q), 0.0, 1e-12);
  EXPECT_EQ(DetectTrajectoryFormat(in), TrajectoryFormat::kEuroc);
  const std::string out = dir_.File("out.csv");
  WriteTrajectory(out, t, TrajectoryFormat::kEuroc);
  const std::string text = ReadFileToString(out);
  EXPECT_THAT(text, HasSubstr("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],"
                              "q_RS_x [],q_RS_y [],q_RS_z []\n140371527326214"));
  // Integer nanoseconds, and reading the written file gives the identical doubles.
  const Trajectory again = ReadTrajectory(out, TrajectoryFormat::kEuroc);
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].timestamp, t[0].timestamp);
  EXPECT_EQ(again[1].timestamp, t[1].timestamp);
  EXPECT_EQ(FormatTrajectory(again, TrajectoryFormat::kEuroc), text);
}

TEST_F(TrajectoryIoTest, KittiWithTimes) {
  const std::string poses = dir_.File("00.txt"), times = dir_.File("times.txt");
  testing::WriteTextFile(poses,
                         "1 0 0 0 0 1 0 0 0 0 1 0\n"
                         "1.000000e+00 0 0 1.5 0 1 0 -0.25 0 0 1 2.0\n");
  testing::WriteTextFile(times, "0.000000e+00\n1.037359e-01\n");
  const Trajectory t = ReadKittiTrajectory(poses, times);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[1].timestamp, 0.1037359);
  EXPECT_EQ(t[1].world_from_cam.translation, Eigen::Vector3d(1.5, -0.25, 2.0));
  EXPECT_EQ(DetectTrajectoryFormat(poses), TrajectoryFormat::kKitti);
  testing::WriteTextFile(times, "0\n");
  EXPECT_THAT([&] { ReadKittiTrajectory(poses, times); },
              ::testing::ThrowsMessage<DatasetError>(
                  AllOf(HasSubstr("2 poses"), HasSubstr("1 timestamps"))));
}

TEST_F(TrajectoryIoTest, ParseFormatNames) {
  EXPECT_EQ(ParseTrajectoryFormat("tum"), TrajectoryFormat::kTum);
  EXPECT_EQ(ParseTrajectoryFormat("EuRoC"), TrajectoryFormat::kEuroc);
  EXPECT_EQ(ParseTrajectoryFormat("kitti"), TrajectoryFormat::kKitti);
  EXPECT_EQ(ParseTrajectoryFormat("csv"), std::nullopt);
}

TEST_F(TrajectoryIoTest, MalformedFilesNameFileAndLine) {
  const std::string path = dir_.File("bad.txt");
  struct Case {
    TrajectoryFormat format;
    const char* contents;
    const char* expected;
  };
  const Case cases[] = {
      {TrajectoryFormat::kTum, "# c\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n",
       "line 3: expected 8 columns"},
      {TrajectoryFormat::kTum, "1.0 0 0 0 0 0 0 1\n2.0 0 x 0 0 0 0 1\n",
       "line 2: column 3: expected a number"},
      {TrajectoryFormat::kTum, "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n",
       "line 2: timestamp 1 does not increase"},
      {TrajectoryFormat::kTum, "2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n",
       "line 2: timestamp 1 does not increase"},
      {TrajectoryFormat::kTum, "1.0 0 0 0 0 0 0 0\n", "line 1: quaternion has zero norm"},
      {TrajectoryFormat::kEuroc, "#h\n1.5,0,0,0,1,0,0,0\n",
       "line 2: expected a timestamp in integer nanoseconds"},
      {TrajectoryFormat::kEuroc, "10,0,0,0,1,0,0,0\n5,0,0,0,1,0,0,0\n",
       "line 2: timestamp 5 ns does not increase"},
      {TrajectoryFormat::kEuroc, "10,0,0,0,1,0,0\n", "line 1: expected at least 8 columns"},
      {TrajectoryFormat::kKitti, "1 0 0 0 0 1 0 0 0 0 1\n", "line 1: expected 12 columns"},
      {TrajectoryFormat::kKitti, "2 0 0 0 0 1 0 0 0 0 1 0\n",
       "line 1: the left 3x3 block is not a rotation"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.contents);
    testing::WriteTextFile(path, c.contents);
    EXPECT_THAT(
        [&] { ReadTrajectory(path, c.format); },
        ::testing::ThrowsMessage<DatasetError>(AllOf(HasSubstr(path), HasSubstr(c.expected))));
  }
  EXPECT_THAT([&] { ReadTrajectory(dir_.File("missing.txt"), TrajectoryFormat::kTum); },
              ::testing::ThrowsMessage<FileError>(HasSubstr("missing.txt")));
  testing::WriteTextFile(path, "# only a comment\n");
  EXPECT_THROW(DetectTrajectoryFormat(path), DatasetError);
  testing::WriteTextFile(path, "1 2 3\n");
  EXPECT_THAT([&] { DetectTrajectoryFormat(path); },
              ::testing::ThrowsMessage<DatasetError>(
                  AllOf(HasSubstr("line 1"), HasSubstr("cannot detect"))));
}

TEST(NanosecondsTest, ConversionsAreExactWhereTheDoubleCanBe) {
  // Exact up to about 2^53 ns of resolution (about 104 days since the epoch of the sequence).
  for (int64_t ns : {int64_t{0}, int64_t{1}, int64_t{999999999}, int64_t{123456789012345}}) {
    EXPECT_EQ(SecondsToNanoseconds(NanosecondsToSeconds(ns)), ns) << ns;
  }
  // Unix-epoch timestamps: seconds -> ns -> seconds is the identity on doubles.
  for (int64_t ns :
       {int64_t{1403715273262142976}, int64_t{1403715278162142976}, int64_t{1305031102175304000}}) {
    const double t = NanosecondsToSeconds(ns);
    EXPECT_EQ(NanosecondsToSeconds(SecondsToNanoseconds(t)), t) << ns;
    EXPECT_LE(std::abs(SecondsToNanoseconds(t) - ns), 120) << ns;
  }
  EXPECT_EQ(NanosecondsToSeconds(1500000000), 1.5);
  EXPECT_EQ(SecondsToNanoseconds(0.05), 50000000);
}

}  // namespace
}  // namespace dfslam
