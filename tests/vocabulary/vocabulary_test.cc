#include "dfslam/vocabulary/vocabulary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/timer.h"
#include "testing/test_support.h"
#include "tests/vocabulary/synthetic_descriptors.h"
#include "vocabulary/vocabulary_file.h"

namespace dfslam {
namespace {

using testing::SyntheticPlaces;
using testing::SyntheticPlacesOptions;
using testing::TempDir;

constexpr int kPlaces = 30;
constexpr int kImagesPerPlace = 4;

struct TrainedSet {
  std::unique_ptr<SyntheticPlaces> places;
  std::vector<Descriptors> images;
  std::unique_ptr<Vocabulary> vocabulary;
};

VocabularyTrainingOptions SmallTreeOptions() {
  VocabularyTrainingOptions options;
  options.branching = 10;
  options.depth = 3;
  options.seed = 5;
  options.num_threads = 2;
  return options;
}

TrainedSet MakeTrainedSet(DescriptorType type, int features_per_image = 200) {
  TrainedSet set;
  SyntheticPlacesOptions o;
  o.type = type;
  o.num_places = kPlaces;
  o.features_per_image = features_per_image;
  set.places = std::make_unique<SyntheticPlaces>(o);
  for (int i = 0; i < kPlaces * kImagesPerPlace; ++i) {
    set.images.push_back(set.places->Image(i % kPlaces));
  }
  set.vocabulary = Vocabulary::Train(type, set.images, SmallTreeOptions());
  return set;
}

class VocabularyTest : public ::testing::TestWithParam<DescriptorType> {
 protected:
  static void SetUpTestSuite() {
    orb_ = new TrainedSet(MakeTrainedSet(DescriptorType::kOrb));
    tfeat_ = new TrainedSet(MakeTrainedSet(DescriptorType::kTFeat));
  }
  static void TearDownTestSuite() {
    delete orb_;
    delete tfeat_;
  }
  TrainedSet& set() { return GetParam() == DescriptorType::kOrb ? *orb_ : *tfeat_; }
  const Vocabulary& vocabulary() { return *set().vocabulary; }

  static TrainedSet* orb_;
  static TrainedSet* tfeat_;
};
TrainedSet* VocabularyTest::orb_ = nullptr;
TrainedSet* VocabularyTest::tfeat_ = nullptr;

INSTANTIATE_TEST_SUITE_P(BothTypes, VocabularyTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

TEST_P(VocabularyTest, TreeShape) {
  const Vocabulary& v = vocabulary();
  EXPECT_EQ(v.descriptor_type(), GetParam());
  EXPECT_EQ(v.branching(), 10);
  EXPECT_EQ(v.depth(), 3);
  // 30 places x 40 prototypes + background: the tree should fill most of its 1000 leaves.
  EXPECT_GT(v.size(), 600u);
  EXPECT_LE(v.size(), 1000u);
  EXPECT_GT(v.num_nodes(), v.size());
  EXPECT_LE(v.num_nodes(), 1111u);
  const VocabularyUsage usage = v.MeasureUsage(set().images);
  EXPECT_EQ(usage.words, v.size());
  EXPECT_EQ(usage.words_used, v.size());  // every leaf holds training descriptors
  EXPECT_EQ(usage.descriptors, 200u * kPlaces * kImagesPerPlace);
  EXPECT_EQ(usage.max_leaf_depth, 3);
  EXPECT_GT(usage.balance, 0.8);
}

TEST_P(VocabularyTest, IdfIsLogOfImagesOverDocumentFrequency) {
  const Vocabulary& v = vocabulary();
  std::vector<int> documents(v.size(), 0);
  for (const Descriptors& image : set().images) {
    std::vector<WordId> words = v.Quantize(image);
    std::set<WordId> distinct(words.begin(), words.end());
    for (WordId w : distinct) ++documents[w];
  }
  const double n = static_cast<double>(set().images.size());
  for (WordId w = 0; w < v.size(); ++w) {
    ASSERT_GT(documents[w], 0);
    EXPECT_NEAR(v.WordWeight(w), std::log(n / documents[w]), 1e-5) << "word " << w;
  }
}

TEST_P(VocabularyTest, TransformGivesNormalisedBowAndGroupsEveryFeatureOnce) {
  const Vocabulary& v = vocabulary();
  const Descriptors image = set().places->Image(3);
  for (int levels_up : {0, 1, 2, 3, 7}) {
    BowVector bow;
    FeatureVector features;
    v.Transform(image, &bow, &features, levels_up);
    EXPECT_NEAR(bow.L1Norm(), 1.0, 1e-9);
    std::vector<int> seen(image.size(), 0);
    for (const FeatureVector::Node& node : features) {
      ASSERT_FALSE(node.features.empty());
      EXPECT_TRUE(std::is_sorted(node.features.begin(), node.features.end()));
      for (int f : node.features) ++seen[f];
    }
    for (int count : seen) EXPECT_EQ(count, 1);
    // Features with the same word share their node at every level.
    const std::vector<WordId> words = v.Quantize(image);
    std::map<WordId, NodeId> node_of_word;
    for (const FeatureVector::Node& node : features) {
      for (int f : node.features) {
        const auto [it, inserted] = node_of_word.emplace(words[f], node.node);
        EXPECT_EQ(it->second, node.node);
      }
    }
    if (levels_up >= 3) {
      ASSERT_EQ(features.size(), 1u);
      EXPECT_EQ(features.nodes()[0].node, 0u);  // the root
    }
    if (levels_up == 0) {
      EXPECT_EQ(features.size(), node_of_word.size());
    }
  }
}

TEST_P(VocabularyTest, SamePlaceScoresHighest) {
  const Vocabulary& v = vocabulary();
  std::vector<BowVector> references(kPlaces);
  for (int p = 0; p < kPlaces; ++p) v.Transform(set().images[p], &references[p], nullptr, 0);
  int correct = 0;
  double same = 0.0, other = 0.0;
  for (int p = 0; p < kPlaces; ++p) {
    BowVector query;
    v.Transform(set().places->Image(p), &query, nullptr, 0);
    int best = -1;
    double best_score = -1.0;
    for (int r = 0; r < kPlaces; ++r) {
      const double s = v.Score(query, references[r]);
      if (s > best_score) {
        best_score = s;
        best = r;
      }
      (r == p ? same : other) += s;
    }
    correct += (best == p);
  }
  EXPECT_EQ(correct, kPlaces);
  EXPECT_GT(same / kPlaces, 3.0 * other / (kPlaces * (kPlaces - 1)));
}

TEST_P(VocabularyTest, SaveLoadRoundTripIsExact) {
  TempDir dir;
  const std::string path = dir.File("v.dfvoc");
  vocabulary().Save(path, /*overwrite=*/false);
  const auto loaded = Vocabulary::Load(path, GetParam());
  EXPECT_EQ(loaded->Serialize(), vocabulary().Serialize());
  EXPECT_EQ(loaded->size(), vocabulary().size());
  EXPECT_EQ(loaded->num_nodes(), vocabulary().num_nodes());
  for (int p = 0; p < 5; ++p) {
    const Descriptors image = set().places->Image(p);
    BowVector a, b;
    FeatureVector fa, fb;
    vocabulary().Transform(image, &a, &fa, 2);
    loaded->Transform(image, &b, &fb, 2);
    EXPECT_EQ(a, b);
    EXPECT_EQ(fa, fb);
  }
  EXPECT_EQ(Vocabulary::LoadAnyType(path)->descriptor_type(), GetParam());
}

TEST_P(VocabularyTest, SaveRefusesToOverwriteUnlessAsked) {
  TempDir dir;
  const std::string path = dir.File("v.dfvoc");
  testing::WriteTextFile(path, "precious");
  EXPECT_THROW(vocabulary().Save(path, false), FileError);
  EXPECT_EQ(ReadFileToString(path), "precious");
  vocabulary().Save(path, true);
  EXPECT_EQ(ReadFileToString(path), vocabulary().Serialize());
}

TEST_P(VocabularyTest, RejectsDescriptorsOfAnotherTypeOrShape) {
  const Vocabulary& v = vocabulary();
  Descriptors wrong;
  wrong.type = GetParam() == DescriptorType::kOrb ? DescriptorType::kTFeat : DescriptorType::kOrb;
  wrong.data = cv::Mat(3, DescriptorCols(wrong.type), DescriptorMatType(wrong.type), cv::Scalar(0));
  BowVector bow;
  EXPECT_THROW(v.Transform(wrong, &bow, nullptr, 0), InvalidArgument);
  Descriptors bad_shape;
  bad_shape.type = GetParam();
  bad_shape.data = cv::Mat(3, 16, DescriptorMatType(GetParam()), cv::Scalar(0));
  EXPECT_THROW(v.Transform(bad_shape, &bow, nullptr, 0), InvalidArgument);
  EXPECT_THROW(v.Transform(set().images[0], &bow, nullptr, -1), InvalidArgument);
  Descriptors empty;
  empty.type = GetParam();
  FeatureVector features;
  v.Transform(empty, &bow, &features, 1);
  EXPECT_TRUE(bow.empty());
  EXPECT_TRUE(features.empty());
}

TEST_P(VocabularyTest, TrainingIsDeterministicAndThreadCountIndependent) {
  // A smaller set keeps this quick; two threads exercise both parallel paths (over points at
  // the root, over nodes below).
  SyntheticPlacesOptions o;
  o.type = GetParam();
  o.num_places = 12;
  o.features_per_image = 400;
  SyntheticPlaces places(o);
  std::vector<Descriptors> images;
  for (int i = 0; i < 24; ++i) images.push_back(places.Image(i % 12));
  VocabularyTrainingOptions options = SmallTreeOptions();
  options.num_threads = 1;
  const std::string one = Vocabulary::Train(GetParam(), images, options)->Serialize();
  options.num_threads = 2;
  const std::string two = Vocabulary::Train(GetParam(), images, options)->Serialize();
  EXPECT_TRUE(one == two) << "1 and 2 threads gave different trees";
  options.seed = 6;
  const std::string other_seed = Vocabulary::Train(GetParam(), images, options)->Serialize();
  EXPECT_FALSE(one == other_seed);
  // A sample of the descriptors is clustered; the IDF still counts all images.
  options.max_cluster_descriptors = 3000;
  const auto sampled = Vocabulary::Train(GetParam(), images, options);
  vocabulary_internal::FileHeader header;
  std::memcpy(&header, sampled->Serialize().data(), sizeof(header));
  EXPECT_EQ(header.training_descriptors, 3000u);
  EXPECT_EQ(header.training_images, 24u);
}

TEST(VocabularyTrainingTest, DegenerateDataGivesAUsableTree) {
  Descriptors same;
  same.type = DescriptorType::kOrb;
  same.data = cv::Mat(300, 32, CV_8UC1, cv::Scalar(0xA5));
  const auto v = Vocabulary::Train(DescriptorType::kOrb, {same, same}, SmallTreeOptions());
  EXPECT_EQ(v->size(), 1u);
  EXPECT_EQ(v->num_nodes(), 2u);
  BowVector bow;
  FeatureVector features;
  v->Transform(same, &bow, &features, 1);
  EXPECT_TRUE(bow.empty());  // the word occurs in every image: IDF 0
  EXPECT_EQ(features.NumFeatures(), 300u);

  Descriptors few;  // fewer descriptors than k
  few.type = DescriptorType::kTFeat;
  SyntheticPlacesOptions o;
  o.type = DescriptorType::kTFeat;
  SyntheticPlaces places(o);
  few.data = places.RandomDescriptors(4);
  const auto w = Vocabulary::Train(DescriptorType::kTFeat, {few}, SmallTreeOptions());
  EXPECT_EQ(w->size(), 4u);
  EXPECT_EQ(w->Quantize(few), (std::vector<WordId>{0, 1, 2, 3}));
}

TEST(VocabularyTrainingTest, RejectsBadOptionsAndInputs) {
  Descriptors d;
  d.type = DescriptorType::kOrb;
  d.data = cv::Mat(20, 32, CV_8UC1, cv::Scalar(1));
  VocabularyTrainingOptions options;
  options.branching = 1;
  EXPECT_THROW(Vocabulary::Train(DescriptorType::kOrb, {d}, options), SettingsError);
  options = VocabularyTrainingOptions();
  options.depth = 0;
  EXPECT_THROW(Vocabulary::Train(DescriptorType::kOrb, {d}, options), SettingsError);
  EXPECT_THROW(Vocabulary::Train(DescriptorType::kTFeat, {d}, {}), InvalidArgument);
  Descriptors none;
  EXPECT_THROW(Vocabulary::Train(DescriptorType::kOrb, {none}, {}), InvalidArgument);
}

TEST(VocabularyTrainingTest, ProgressIsMonotoneAndCompletes) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  std::vector<Descriptors> images;
  for (int i = 0; i < 10; ++i) images.push_back(places.Image(i));
  std::vector<double> reports;
  Vocabulary::Train(DescriptorType::kOrb, images, SmallTreeOptions(),
                    [&](double f, const std::string&) { reports.push_back(f); });
  ASSERT_GE(reports.size(), 3u);
  EXPECT_TRUE(std::is_sorted(reports.begin(), reports.end()));
  EXPECT_DOUBLE_EQ(reports.back(), 1.0);
}

}  // namespace
}  // namespace dfslam
