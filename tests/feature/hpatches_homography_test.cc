// The strict reader of HPatches' H_1_k files (tools/hpatches_homography.h), shared by
// dfslam_descbench and dfslam_make_patches.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "dfslam/util/error.h"
#include "testing/test_support.h"
#include "tools/hpatches_homography.h"

namespace dfslam {
namespace {

using ::testing::HasSubstr;

// The message of the DatasetError that reading `contents` as H_1_2 gives, or "(accepted)".
std::string RefusalOf(const std::string& contents) {
  testing::TempDir dir;
  const std::string path = dir.File("H_1_2");
  testing::WriteTextFile(path, contents);
  try {
    ReadHPatchesHomography(path);
  } catch (const DatasetError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
    return e.what();
  }
  return "(accepted)";
}

TEST(HPatchesHomographyTest, ReadsNineNumbersRowMajor) {
  testing::TempDir dir;
  const std::string path = dir.File("H_1_2");
  // HPatches' own layout: three lines, extra spaces; CRLF line ends and a '+' sign also occur.
  testing::WriteTextFile(path, "  0.79208 0.010314  27.48\r\n-0.023778 0.92337 +49.24\r\n"
                               "-7.5e-05 -6.4467e-06 1\r\n");
  const cv::Matx33d h = ReadHPatchesHomography(path);
  EXPECT_DOUBLE_EQ(h(0, 0), 0.79208);
  EXPECT_DOUBLE_EQ(h(0, 2), 27.48);
  EXPECT_DOUBLE_EQ(h(1, 0), -0.023778);
  EXPECT_DOUBLE_EQ(h(1, 2), 49.24);
  EXPECT_DOUBLE_EQ(h(2, 0), -7.5e-05);
  EXPECT_DOUBLE_EQ(h(2, 1), -6.4467e-06);
  EXPECT_DOUBLE_EQ(h(2, 2), 1.0);
  testing::WriteTextFile(path, "1 0 0 0 1 0 0 0 1");  // one line, no final line break
  EXPECT_EQ(ReadHPatchesHomography(path), cv::Matx33d::eye());
}

TEST(HPatchesHomographyTest, RefusesOtherCountsAndMalformedValues) {
  EXPECT_THAT(RefusalOf("1 0 0\n0 1 0\n0 0\n"), HasSubstr("found 8"));
  EXPECT_THAT(RefusalOf("1 0 0\n0 1 0\n0 0 1 0\n"), HasSubstr("unexpected '0'"));
  EXPECT_THAT(RefusalOf(""), HasSubstr("found 0"));
  // Trailing garbage on the ninth value (the old `in >> double` reader took it as 1).
  const std::string garbage = RefusalOf("1 0 0\n0 1 0\n0 0 1abc\n");
  EXPECT_THAT(garbage, HasSubstr("value 9"));
  EXPECT_THAT(garbage, HasSubstr("'1abc'"));
  EXPECT_THAT(RefusalOf("1 0 0\n0 1 0\n0 0 1 #\n"), HasSubstr("unexpected '#'"));
  EXPECT_THAT(RefusalOf("1,0 0 0 1 0 0 0 1 0"), HasSubstr("value 1"));
  EXPECT_THAT(RefusalOf("1 0 0 0 nan 0 0 0 1"), HasSubstr("value 5"));
  EXPECT_THAT(RefusalOf("1 0 0 0 1 0 0 0 inf"), HasSubstr("value 9"));
  EXPECT_THAT(RefusalOf("1 0 0 0 1 0 0 0 1e999"), HasSubstr("value 9"));
  EXPECT_THAT(RefusalOf("1 0 0x10 0 1 0 0 0 1"), HasSubstr("value 3"));
}

TEST(HPatchesHomographyTest, MissingFileIsAFileError) {
  testing::TempDir dir;
  try {
    ReadHPatchesHomography(dir.File("H_1_9"));
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr(dir.File("H_1_9")));
  }
}

}  // namespace
}  // namespace dfslam
