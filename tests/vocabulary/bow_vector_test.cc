#include "dfslam/vocabulary/bow_vector.h"

#include <gtest/gtest.h>

namespace dfslam {
namespace {

TEST(BowVectorTest, FromWeightsMergesSortsAndNormalises) {
  const BowVector v = BowVector::FromWeights({{7, 1.0}, {2, 2.0}, {7, 1.0}, {5, 0.0}, {3, 4.0}});
  ASSERT_EQ(v.size(), 3u);  // word 5 has zero weight and is dropped
  EXPECT_EQ(v.entries()[0].word, 2u);
  EXPECT_EQ(v.entries()[1].word, 3u);
  EXPECT_EQ(v.entries()[2].word, 7u);
  EXPECT_DOUBLE_EQ(v.WeightOf(2), 0.25);
  EXPECT_DOUBLE_EQ(v.WeightOf(3), 0.5);
  EXPECT_DOUBLE_EQ(v.WeightOf(7), 0.25);
  EXPECT_DOUBLE_EQ(v.WeightOf(5), 0.0);
  EXPECT_NEAR(v.L1Norm(), 1.0, 1e-12);
}

TEST(BowVectorTest, AllZeroWeightsGiveEmptyVector) {
  const BowVector v = BowVector::FromWeights({{1, 0.0}, {4, 0.0}});
  EXPECT_TRUE(v.empty());
  EXPECT_DOUBLE_EQ(L1Score(v, v), 0.0);
}

TEST(BowVectorTest, ScoreProperties) {
  const BowVector a = BowVector::FromWeights({{1, 1.0}, {2, 1.0}, {3, 2.0}});
  const BowVector b = BowVector::FromWeights({{2, 1.0}, {3, 1.0}, {9, 2.0}});
  const BowVector disjoint = BowVector::FromWeights({{10, 1.0}, {11, 3.0}});
  EXPECT_NEAR(L1Score(a, a), 1.0, 1e-12);
  EXPECT_NEAR(L1Score(a, disjoint), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(L1Score(a, b), L1Score(b, a));
  // a = {1: .25, 2: .25, 3: .5}, b = {2: .25, 3: .25, 9: .5}; |a - b|_1 = .25 + 0 + .25 + .5 = 1.
  EXPECT_NEAR(L1Score(a, b), 1.0 - 0.5 * 1.0, 1e-12);
  EXPECT_EQ(CommonWords(a, b), 2);
  EXPECT_EQ(CommonWords(a, disjoint), 0);
}

TEST(BowVectorTest, ScoreEqualsDbow2DefinitionOnRandomVectors) {
  uint32_t state = 12345;
  auto next = [&state]() { return state = state * 1664525u + 1013904223u; };
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<BowEntry> wa, wb;
    for (int i = 0; i < 30; ++i) wa.push_back({next() % 60, (next() % 1000) / 100.0});
    for (int i = 0; i < 30; ++i) wb.push_back({next() % 60, (next() % 1000) / 100.0});
    const BowVector a = BowVector::FromWeights(wa);
    const BowVector b = BowVector::FromWeights(wb);
    double l1 = 0.0;
    for (WordId w = 0; w < 60; ++w) l1 += std::abs(a.WeightOf(w) - b.WeightOf(w));
    EXPECT_NEAR(L1Score(a, b), 1.0 - 0.5 * l1, 1e-12);
  }
}

TEST(FeatureVectorTest, GroupsFeaturesByNodeInOrder) {
  const FeatureVector f = FeatureVector::FromAssignments({{5, 3}, {2, 0}, {5, 1}, {9, 2}, {2, 4}});
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f.NumFeatures(), 5u);
  EXPECT_EQ(f.nodes()[0].node, 2u);
  EXPECT_EQ(f.nodes()[0].features, (std::vector<int>{0, 4}));
  EXPECT_EQ(f.nodes()[1].node, 5u);
  EXPECT_EQ(f.nodes()[1].features, (std::vector<int>{1, 3}));
  ASSERT_NE(f.Find(9), nullptr);
  EXPECT_EQ(*f.Find(9), (std::vector<int>{2}));
  EXPECT_EQ(f.Find(4), nullptr);
}

}  // namespace
}  // namespace dfslam
