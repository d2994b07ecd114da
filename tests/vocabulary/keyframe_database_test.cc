#include "dfslam/vocabulary/keyframe_database.h"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <thread>

#include "dfslam/util/error.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "tests/vocabulary/synthetic_descriptors.h"

namespace dfslam {
namespace {

// Covisibility from explicit lists (symmetric by construction in the tests).
class FakeCovisibility : public CovisibilityProvider {
 public:
  void Connect(KeyFrameId a, KeyFrameId b) {
    graph_[a].push_back(b);
    graph_[b].push_back(a);
  }
  std::vector<KeyFrameId> BestCovisibles(KeyFrameId id, int n) const override {
    const auto it = graph_.find(id);
    if (it == graph_.end()) return {};
    std::vector<KeyFrameId> out = it->second;
    if (static_cast<int>(out.size()) > n) out.resize(n);
    return out;
  }
  bool IsConnected(KeyFrameId a, KeyFrameId b) const override {
    const auto it = graph_.find(a);
    return it != graph_.end() &&
           std::find(it->second.begin(), it->second.end(), b) != it->second.end();
  }

 private:
  std::map<KeyFrameId, std::vector<KeyFrameId>> graph_;
};

// Equal weights over the given words.
BowVector Words(std::initializer_list<WordId> words) {
  std::vector<BowEntry> entries;
  for (WordId w : words) entries.push_back({w, 1.0});
  return BowVector::FromWeights(entries);
}

BowVector Range(WordId begin, WordId end) {
  std::vector<BowEntry> entries;
  for (WordId w = begin; w < end; ++w) entries.push_back({w, 1.0});
  return BowVector::FromWeights(entries);
}

std::vector<KeyFrameId> Ids(const std::vector<PlaceCandidate>& candidates) {
  std::vector<KeyFrameId> ids;
  for (const PlaceCandidate& c : candidates) ids.push_back(c.id);
  return ids;
}

// Query: words 0..9. A (1): 0..9 (10 common, score 1). B (2): 0..8 (9, score .9).
// C (3): 0..7 (8, score .8). D (4): 0..4 + 20..24 (5 common).
class HandMadeDatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_.Add(1, Range(0, 10));
    db_.Add(2, Range(0, 9));
    db_.Add(3, Range(0, 8));
    db_.Add(4, Words({0, 1, 2, 3, 4, 20, 21, 22, 23, 24}));
    covisibility_.Connect(1, 2);
  }
  KeyFrameDatabase db_{100};
  FakeCovisibility covisibility_;
  const BowVector query_ = Range(0, 10);
};

TEST_F(HandMadeDatabaseTest, RelocalizationKeepsBestOfGroupsWithEnoughCommonWords) {
  // 80% of 10 common words: only A and B (> 8) are scored; both groups {A, B} sum to 1.9 and
  // their best member is A.
  const auto candidates = db_.DetectRelocalizationCandidates(query_, covisibility_);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].id, 1u);
  EXPECT_NEAR(candidates[0].score, 1.0, 1e-12);
  EXPECT_NEAR(candidates[0].group_score, 1.9, 1e-12);
  EXPECT_EQ(candidates[0].common_words, 10);
}

TEST_F(HandMadeDatabaseTest, LoopQueryExcludesItselfAndConnectedKeyFrames) {
  covisibility_.Connect(99, 1);  // the query keyframe 99 is connected to A
  // Without A the best count is 9 (B), so C (8 > 7.2) is scored as well.
  auto candidates = db_.DetectLoopCandidates(99, query_, /*min_score=*/0.85, covisibility_);
  EXPECT_EQ(Ids(candidates), (std::vector<KeyFrameId>{2}));
  EXPECT_NEAR(candidates[0].group_score, 0.9, 1e-12);  // A is excluded from B's group too
  candidates = db_.DetectLoopCandidates(99, query_, /*min_score=*/0.5, covisibility_);
  EXPECT_EQ(Ids(candidates), (std::vector<KeyFrameId>{2, 3}));
  // A group below 75% of the best one is dropped.
  db_.Add(5, Words({0, 1, 2, 3, 4, 5, 6, 7, 30, 31}));  // 8 common words, score 0.8
  covisibility_.Connect(2, 5);                          // B's group: 0.9 + 0.8 = 1.7
  candidates = db_.DetectLoopCandidates(99, query_, 0.5, covisibility_);
  // Groups: B 1.7 (best B), C 0.8 (< 0.75 * 1.7), E (5) 0.8 + 0.9 = 1.7 (best B): only B.
  EXPECT_EQ(Ids(candidates), (std::vector<KeyFrameId>{2}));
  EXPECT_NEAR(candidates[0].group_score, 1.7, 1e-12);
  // The query itself is never a candidate, even if it was added already.
  db_.Add(99, query_);
  EXPECT_EQ(Ids(db_.DetectLoopCandidates(99, query_, 0.5, covisibility_)),
            (std::vector<KeyFrameId>{2}));
}

TEST_F(HandMadeDatabaseTest, EraseAndClearUpdateTheInvertedFile) {
  EXPECT_EQ(db_.size(), 4u);
  EXPECT_EQ(db_.KeyFramesWithWord(9).size(), 1u);
  db_.Erase(1);
  db_.Erase(12345);  // absent: no-op
  EXPECT_FALSE(db_.Contains(1));
  EXPECT_TRUE(db_.KeyFramesWithWord(9).empty());
  EXPECT_EQ(db_.KeyFramesWithWord(0).size(), 3u);
  const auto candidates = db_.DetectRelocalizationCandidates(query_, covisibility_);
  ASSERT_FALSE(candidates.empty());
  EXPECT_EQ(candidates[0].id, 2u);
  db_.Add(2, Words({50}));  // re-adding replaces the old entry
  EXPECT_EQ(db_.KeyFramesWithWord(0).size(), 2u);
  EXPECT_EQ(db_.KeyFramesWithWord(50), (std::vector<KeyFrameId>{2}));
  db_.Clear();
  EXPECT_EQ(db_.size(), 0u);
  EXPECT_TRUE(db_.DetectRelocalizationCandidates(query_, covisibility_).empty());
}

TEST_F(HandMadeDatabaseTest, RejectsInvalidInput) {
  EXPECT_THROW(db_.Add(kInvalidKeyFrameId, query_), InvalidArgument);
  EXPECT_THROW(db_.Add(7, Words({100})), InvalidArgument);
  KeyFrameDatabaseOptions options;
  options.min_common_words_ratio = 1.5;
  EXPECT_THROW(KeyFrameDatabase(10, options), SettingsError);
}

// Places made of clustered random descriptors: keyframes of a place see each other; a new view
// of a place must rank a keyframe of that place first.
TEST(KeyFrameDatabaseTest, RightPlaceRanksFirstOnSyntheticPlaces) {
  for (DescriptorType type : {DescriptorType::kOrb, DescriptorType::kTFeat}) {
    testing::SyntheticPlacesOptions o;
    o.type = type;
    o.num_places = 25;
    testing::SyntheticPlaces places(o);
    std::vector<Descriptors> training;
    for (int i = 0; i < 75; ++i) training.push_back(places.Image(i % 25));
    VocabularyTrainingOptions vo;
    vo.depth = 3;
    vo.num_threads = 2;
    const auto vocabulary = Vocabulary::Train(type, training, vo);

    constexpr int kKeyFramesPerPlace = 3;
    KeyFrameDatabase db(vocabulary->size());
    FakeCovisibility covisibility;
    for (int p = 0; p < 25; ++p) {
      for (int j = 0; j < kKeyFramesPerPlace; ++j) {
        BowVector bow;
        vocabulary->Transform(places.Image(p), &bow, nullptr, 0);
        const KeyFrameId id = 10 * p + j;
        db.Add(id, bow);
        for (int i = 0; i < j; ++i) covisibility.Connect(10 * p + i, id);
      }
    }
    int reloc_correct = 0, loop_correct = 0;
    for (int p = 0; p < 25; ++p) {
      BowVector bow;
      vocabulary->Transform(places.Image(p), &bow, nullptr, 0);
      const auto reloc = db.DetectRelocalizationCandidates(bow, covisibility);
      reloc_correct += !reloc.empty() && reloc[0].id / 10 == static_cast<KeyFrameId>(p);
      // A loop query at place p connected to the place's first keyframe: the other two remain.
      const KeyFrameId query = 1000 + p;
      covisibility.Connect(query, 10 * p);
      const auto loop = db.DetectLoopCandidates(query, bow, /*min_score=*/0.01, covisibility);
      loop_correct += !loop.empty() && loop[0].id / 10 == static_cast<KeyFrameId>(p) &&
                      loop[0].id != static_cast<KeyFrameId>(10 * p);
      for (const PlaceCandidate& c : loop) EXPECT_NE(c.id, static_cast<KeyFrameId>(10 * p));
    }
    EXPECT_EQ(reloc_correct, 25) << DescriptorTypeName(type);
    EXPECT_EQ(loop_correct, 25) << DescriptorTypeName(type);
  }
}

// One writer adds and erases while readers query; checks consistency, not speed. Every thread
// does a fixed amount of work (no busy loop waiting for the others: glibc's shared mutex prefers
// readers, and on a loaded machine a writer can wait long behind continuous readers).
TEST(KeyFrameDatabaseTest, ConcurrentReadersAndWriterSmoke) {
  KeyFrameDatabase db(64);
  FakeCovisibility covisibility;
  for (KeyFrameId id = 0; id < 50; ++id) db.Add(id, Range(id % 32, id % 32 + 8));
  std::atomic<bool> bad{false};
  std::vector<std::thread> threads;
  for (int r = 0; r < 3; ++r) {
    threads.emplace_back([&, r]() {
      for (int i = 0; i < 200; ++i) {
        const BowVector q = Range((r * 5 + i) % 56, (r * 5 + i) % 56 + 8);
        for (const PlaceCandidate& c : db.DetectRelocalizationCandidates(q, covisibility)) {
          if (c.id >= 1000 || c.score < 0.0 || c.score > 1.0) bad = true;
        }
        db.DetectLoopCandidates(7, q, 0.1, covisibility);
        std::this_thread::yield();
      }
    });
  }
  threads.emplace_back([&]() {
    for (int round = 0; round < 1000; ++round) {
      const KeyFrameId id = 50 + round % 500;
      db.Add(id, Range(round % 56, round % 56 + 8));
      if (round % 3 == 0) db.Erase(50 + (round / 3) % 500);
    }
  });
  for (std::thread& t : threads) t.join();
  EXPECT_FALSE(bad.load());
  // Every remaining keyframe is indexed under exactly its words.
  size_t postings = 0;
  for (WordId w = 0; w < 64; ++w) postings += db.KeyFramesWithWord(w).size();
  EXPECT_EQ(postings, db.size() * 8);
}

}  // namespace
}  // namespace dfslam
