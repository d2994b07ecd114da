// Frame and KeyFrame BoW on demand, with a tiny vocabulary trained on random descriptors.
#include <gtest/gtest.h>

#include "dfslam/map/map.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

TEST(Bow, ComputedOnDemandAndCopiedIntoTheKeyFrame) {
  std::vector<Descriptors> images;
  for (int i = 0; i < 4; ++i)
    images.push_back(map_testing::RandomFeatures(200, 100 + i).descriptors);
  VocabularyTrainingOptions options;
  options.branching = 4;
  options.depth = 3;
  options.num_threads = 1;
  const auto vocabulary = Vocabulary::Train(DescriptorType::kOrb, images, options);

  Map map;
  Frame frame = Frame::Monocular(0, 0.0, map_testing::RandomFeatures(150, 7),
                                 map_testing::TestCamera(), map_testing::TestScales());
  frame.SetPose(Rigid3d());
  auto plain = map.NewKeyFrame(frame);  // made before the frame had BoW
  EXPECT_FALSE(frame.HasBow());
  EXPECT_FALSE(plain->HasBow());
  frame.ComputeBow(*vocabulary, 2);
  ASSERT_TRUE(frame.HasBow());
  BowVector bow;
  FeatureVector features;
  vocabulary->Transform(frame.features().descriptors(), &bow, &features, 2);
  EXPECT_EQ(frame.bow(), bow);
  EXPECT_EQ(frame.feature_vector(), features);
  EXPECT_FALSE(bow.empty());
  EXPECT_EQ(features.NumFeatures(), 150u);

  auto kf = map.NewKeyFrame(frame);
  EXPECT_TRUE(kf->HasBow());
  EXPECT_EQ(kf->bow(), bow);
  plain->ComputeBow(*vocabulary, 2);
  EXPECT_EQ(plain->bow(), bow);
  EXPECT_EQ(plain->feature_vector(), features);
}

}  // namespace
}  // namespace dfslam
