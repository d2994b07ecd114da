#include <filesystem>

#include <gtest/gtest.h>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/timer.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

TEST(SummarizeTest, MedianOfOddAndEven) {
  EXPECT_DOUBLE_EQ(Summarize({3, 1, 2}).median, 2.0);
  EXPECT_DOUBLE_EQ(Summarize({4, 1, 2, 3}).median, 2.5);
  const SampleStats s = Summarize({1, 2, 3, 10});
  EXPECT_DOUBLE_EQ(s.mean, 4.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
  EXPECT_EQ(Summarize({}).count, 0u);
}

TEST(SummarizeTest, P90IsTheNearestRank) {
  EXPECT_DOUBLE_EQ(Summarize({5}).p90, 5.0);
  EXPECT_DOUBLE_EQ(Summarize({10, 9, 8, 7, 6, 5, 4, 3, 2, 1}).p90, 9.0);       // 9 of 10 are <= 9
  EXPECT_DOUBLE_EQ(Summarize({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}).p90, 10.0);  // ceil(9.9) = 10
  EXPECT_DOUBLE_EQ(Summarize({}).p90, 0.0);
}

TEST(FileTest, MissingFileNamesPath) {
  try {
    RequireFile("/nonexistent/dfslam/settings.yaml", "settings file");
    FAIL() << "expected FileError";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dfslam/settings.yaml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("settings file"), std::string::npos);
  }
}

TEST(FileTest, AtomicWriteReplacesContentsAndLeavesNoTemporary) {
  testing::TempDir dir;
  const std::string path = dir.File("out.txt");
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadFileToString(path), "second");
  int entries = 0;
  for (auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(ErrorTest, DescribeProblemJoinsParts) {
  EXPECT_EQ(DescribeProblem("a.yaml", "Camera.fx", "must be positive"), "a.yaml: Camera.fx: must be positive");
  EXPECT_EQ(DescribeProblem("", "", "x"), "x");
}

}  // namespace
}  // namespace dfslam
