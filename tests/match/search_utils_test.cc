// The rotation-consistency histogram and the options checks.
#include "match/search_utils.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "dfslam/match/searches.h"

namespace dfslam {
namespace {

using match_internal::RotationHistogram;

TEST(RotationHistogramTest, BinsOfTwelveDegreesWrapAround) {
  EXPECT_EQ(RotationHistogram::BinOf(10.0, 10.0), 0);
  EXPECT_EQ(RotationHistogram::BinOf(1.0, 359.0), 0);   // +2 degrees
  EXPECT_EQ(RotationHistogram::BinOf(359.0, 1.0), 0);   // -2 degrees -> 358 -> bin 30 -> 0
  EXPECT_EQ(RotationHistogram::BinOf(100.0, 88.0), 1);  // 12 degrees
  EXPECT_EQ(RotationHistogram::BinOf(0.0, 90.0), 23);   // 270 / 12 = 22.5 -> 23
  EXPECT_EQ(RotationHistogram::BinOf(180.0, 0.0), 15);
  for (double a = 0.0; a < 360.0; a += 7.3) {
    for (double b = 0.0; b < 360.0; b += 11.1) {
      const int bin = RotationHistogram::BinOf(a, b);
      EXPECT_GE(bin, 0);
      EXPECT_LT(bin, kRotationHistogramBins);
    }
  }
}

TEST(RotationHistogramTest, KeepsTheThreeMostPopulatedBins) {
  RotationHistogram h;
  int id = 0;
  auto add = [&](double rotation, int n) {
    std::vector<int> ids;
    for (int k = 0; k < n; ++k) {
      h.Add(static_cast<float>(rotation), 0.0f, id);
      ids.push_back(id++);
    }
    return ids;
  };
  add(0.0, 20);
  add(12.0, 10);
  add(348.0, 5);
  const std::vector<int> fourth = add(180.0, 4);
  const std::vector<int> rejected = h.Rejected();
  EXPECT_EQ(std::set<int>(rejected.begin(), rejected.end()),
            std::set<int>(fourth.begin(), fourth.end()));
}

TEST(RotationHistogramTest, DropsBinsBelowTenPercentOfTheBest) {
  RotationHistogram h;
  for (int k = 0; k < 100; ++k) h.Add(0.0f, 0.0f, k);
  for (int k = 0; k < 9; ++k) h.Add(60.0f, 0.0f, 100 + k);  // 9 < 10% of 100
  for (int k = 0; k < 5; ++k) h.Add(120.0f, 0.0f, 200 + k);
  const std::vector<int> rejected = h.Rejected();
  EXPECT_EQ(rejected.size(), 14u);  // second below 10%: only the best bin stays

  RotationHistogram h2;
  for (int k = 0; k < 100; ++k) h2.Add(0.0f, 0.0f, k);
  for (int k = 0; k < 30; ++k) h2.Add(60.0f, 0.0f, 100 + k);
  for (int k = 0; k < 5; ++k) h2.Add(120.0f, 0.0f, 200 + k);  // third below 10%
  EXPECT_EQ(h2.Rejected().size(), 5u);
}

TEST(RotationHistogramTest, EmptyRejectsNothing) {
  EXPECT_TRUE(RotationHistogram().Rejected().empty());
}

TEST(SearchOptionsTest, ChecksRejectInvalidValues) {
  std::string why;
  EXPECT_TRUE(SearchThresholds{}.Check(&why));
  SearchThresholds t;
  t.loose = 10.0;  // < strict
  EXPECT_FALSE(t.Check(&why));
  EXPECT_NE(why.find("loose"), std::string::npos);
  LocalMapSearchOptions local;
  EXPECT_TRUE(local.Check(&why));
  local.ratio = 1.5;
  EXPECT_FALSE(local.Check(&why));
  BowSearchOptions bow;
  bow.ratio = 0.0;
  EXPECT_FALSE(bow.Check(&why));
  InitializationSearchOptions init;
  init.window = -1.0;
  EXPECT_FALSE(init.Check(&why));
  StereoMatchOptions stereo;
  EXPECT_TRUE(stereo.Check(&why));
  stereo.sad_half_window = 0;
  EXPECT_FALSE(stereo.Check(&why));
  TriangulationSearchOptions tri;
  EXPECT_TRUE(tri.Check(&why));
  tri.epipole_min_distance2 = -1.0;
  EXPECT_FALSE(tri.Check(&why));
  FuseOptions fuse;
  fuse.radius = 0.0;
  EXPECT_FALSE(fuse.Check(&why));
  FrameToFrameSearchOptions f2f;
  f2f.radius = 0.0;
  EXPECT_FALSE(f2f.Check(&why));
  KeyFrameProjectionSearchOptions kfp;
  kfp.max_distance = 0.0;
  EXPECT_FALSE(kfp.Check(&why));
}

}  // namespace
}  // namespace dfslam
