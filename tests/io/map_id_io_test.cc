// The map-id side file of a multi-map trajectory: round trip, and errors naming file and line.
#include "dfslam/io/map_id_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "dfslam/util/error.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {
using ::testing::HasSubstr;

// Four poses at 1403715273.1 s + 0.05 s steps (EuRoC-sized times, where 1e-6 s is ~4000 ulps).
Trajectory FourPoses() {
  Trajectory trajectory;
  for (int i = 0; i < 4; ++i) trajectory.push_back({1403715273.1 + 0.05 * i, Rigid3d()});
  return trajectory;
}

// The DatasetError message of reading `text` as the side file of FourPoses() (empty if none).
std::string ErrorOf(const testing::TempDir& dir, const std::string& text,
                    TrajectoryFormat format = TrajectoryFormat::kTum) {
  const std::string path = dir.File("map_ids.txt");
  testing::WriteTextFile(path, text);
  try {
    ReadMapIds(path, FourPoses(), format);
  } catch (const DatasetError& e) {
    return e.what();
  }
  return "";
}

TEST(MapIdIoTest, RoundTripsAndSkipsCommentsAndBlankLines) {
  testing::TempDir dir;
  const Trajectory trajectory = FourPoses();
  const std::vector<int> ids = {0, 0, 3, 1};
  const std::string path = dir.File("ids.txt");
  WriteMapIds(path, trajectory, ids);
  EXPECT_EQ(ReadMapIds(path, trajectory, TrajectoryFormat::kTum), ids);
  EXPECT_EQ(FormatMapIds(trajectory, ids).substr(0, 19), "# timestamp map_id\n");

  testing::WriteTextFile(path,
                         "# timestamp map_id\n\n1403715273.1 2\n  1403715273.1500005 2\n"
                         "# lost\n1403715273.2 7\n1403715273.25 0\n\n");
  EXPECT_EQ(ReadMapIds(path, trajectory, TrajectoryFormat::kEuroc), (std::vector<int>{2, 2, 7, 0}));
}

TEST(MapIdIoTest, KittiTimestampsAreNotChecked) {
  testing::TempDir dir;
  const std::string path = dir.File("ids.txt");
  // KITTI pose files carry no timestamps (the reader numbers the poses): times.txt values pass.
  testing::WriteTextFile(path, "0.000000 0\n0.103634 0\n0.207300 1\n0.311000 1\n");
  EXPECT_EQ(ReadMapIds(path, FourPoses(), TrajectoryFormat::kKitti),
            (std::vector<int>{0, 0, 1, 1}));
  EXPECT_THAT(ErrorOf(dir, "0.0 0\n0.1 -1\n0.2 1\n0.3 1\n", TrajectoryFormat::kKitti),
              HasSubstr("line 2: column 2: expected a non-negative integer map id, got '-1'"));
}

TEST(MapIdIoTest, CountMismatchNamesFileAndLine) {
  testing::TempDir dir;
  const std::string path = dir.File("map_ids.txt");
  EXPECT_THAT(ErrorOf(dir, "1403715273.1 0\n1403715273.15 0\n# c\n1403715273.2 0\n"),
              HasSubstr(path + ": line 4: last entry: the file has 3 entries but the "
                               "trajectory 4 poses"));
  EXPECT_THAT(ErrorOf(dir,
                      "1403715273.1 0\n1403715273.15 0\n1403715273.2 0\n1403715273.25 0\n\n"
                      "1403715273.3 0\n"),
              HasSubstr(path + ": line 6: more entries than the trajectory's 4 poses"));
  EXPECT_THAT(ErrorOf(dir, "# nothing\n"), HasSubstr(path + ": no data lines: the file has 0"));
}

TEST(MapIdIoTest, TimestampMismatchNamesFileAndLine) {
  testing::TempDir dir;
  const std::string path = dir.File("map_ids.txt");
  // 1.5e-6 s off on line 3 (the tolerance is 1e-6 s).
  EXPECT_THAT(ErrorOf(dir,
                      "1403715273.1 0\n1403715273.15 0\n1403715273.2000015 0\n"
                      "1403715273.25 0\n"),
              HasSubstr(path + ": line 3: timestamp 1403715273.2000015 differs from the "
                               "trajectory's pose at this line"));
  // Swapped lines are caught by the timestamp, not silently mis-assigned.
  EXPECT_THAT(ErrorOf(dir, "1403715273.15 0\n1403715273.1 0\n1403715273.2 0\n1403715273.25 0\n"),
              HasSubstr(path + ": line 1: timestamp"));
}

TEST(MapIdIoTest, BadLinesAndNegativeIdsNameFileAndLine) {
  testing::TempDir dir;
  const std::string path = dir.File("map_ids.txt");
  const std::string good = "1403715273.1 0\n";
  EXPECT_THAT(ErrorOf(dir, good + "1403715273.15 -2\n"),
              HasSubstr(path + ": line 2: column 2: expected a non-negative integer map id, "
                               "got '-2'"));
  EXPECT_THAT(ErrorOf(dir, good + "1403715273.15 1.5\n"),
              HasSubstr(path + ": line 2: column 2: expected a non-negative integer map id"));
  EXPECT_THAT(ErrorOf(dir, good + "1403715273.15 1x\n"), HasSubstr(path + ": line 2: column 2"));
  EXPECT_THAT(ErrorOf(dir, good + "1403715273.15\n"),
              HasSubstr(path + ": line 2: expected 2 columns (timestamp map_id), got 1"));
  EXPECT_THAT(ErrorOf(dir, good + "1403715273.15 0 4\n"),
              HasSubstr(path + ": line 2: expected 2 columns (timestamp map_id), got 3"));
  EXPECT_THAT(ErrorOf(dir, good + "t0 0\n"),
              HasSubstr(path + ": line 2: column 1: expected a number, got 't0'"));
  EXPECT_THROW(ReadMapIds(dir.File("missing.txt"), FourPoses(), TrajectoryFormat::kTum), FileError);
}

}  // namespace
}  // namespace dfslam
