// Keyframe database: an inverted file from word to the keyframes whose BoW vector contains it,
// with ORB-SLAM2's loop-closure and relocalization queries (docs/vocabulary.md, "Keyframe
// database").
//
// The database knows keyframes only by id and by a copy of their BoW vector; covisibility comes
// through CovisibilityProvider, so it does not depend on the map module and tests can fake it.
//
// Thread safety: one writer (Add / Erase / Clear) and any number of concurrent readers (queries,
// size, Contains); a std::shared_mutex is held for the whole call. Queries call the provider
// while holding the database's shared lock, so a provider must never call back into the
// database (lock order: database, then the map's own locks). glibc's shared mutex prefers
// readers: callers should query once per frame / keyframe, not in a tight loop, or a writer can
// wait behind a stream of readers.
#ifndef DFSLAM_VOCABULARY_KEYFRAME_DATABASE_H_
#define DFSLAM_VOCABULARY_KEYFRAME_DATABASE_H_

#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "dfslam/util/ids.h"
#include "dfslam/vocabulary/bow_vector.h"

namespace dfslam {

// What the database needs to know about the covisibility graph (implemented by the map).
class CovisibilityProvider {
 public:
  virtual ~CovisibilityProvider() = default;
  // Up to n keyframes sharing the most map points with `id`, most shared first (ORB-SLAM2's
  // GetBestCovisibilityKeyFrames). Unknown ids give an empty list.
  virtual std::vector<KeyFrameId> BestCovisibles(KeyFrameId id, int n) const = 0;
  // True if `a` and `b` share map points (an edge of any weight in the covisibility graph).
  virtual bool IsConnected(KeyFrameId a, KeyFrameId b) const = 0;
};

struct KeyFrameDatabaseOptions {
  double min_common_words_ratio = 0.8;  // keep keyframes sharing > ratio * best common-word count
  double min_group_score_ratio = 0.75;  // keep groups scoring > ratio * best accumulated score
  int covisibles_per_group = 10;        // a candidate's group: itself + this many best covisibles
  bool Check(std::string* why) const;
};

// One place a query may be: the best-scoring keyframe of a covisibility group.
struct PlaceCandidate {
  KeyFrameId id = kInvalidKeyFrameId;  // best keyframe of the group
  double score = 0.0;                  // its L1 score against the query
  double group_score = 0.0;            // accumulated score of the group it was found through
  int common_words = 0;                // words it shares with the query
};

class KeyFrameDatabase {
 public:
  // `num_words`: size of the vocabulary whose BoW vectors will be added.
  explicit KeyFrameDatabase(size_t num_words, const KeyFrameDatabaseOptions& options = {});

  // Indexes a keyframe (replacing an earlier entry with the same id). Throws InvalidArgument for
  // kInvalidKeyFrameId or a word outside the vocabulary.
  void Add(KeyFrameId id, const BowVector& bow);
  // Removes a keyframe; no-op if absent.
  void Erase(KeyFrameId id);
  void Clear();

  size_t size() const;
  bool Contains(KeyFrameId id) const;
  // Keyframes indexed under `word` (unordered; for tests and statistics).
  std::vector<KeyFrameId> KeyFramesWithWord(WordId word) const;

  // Loop candidates for keyframe `query` (ORB-SLAM2 DetectLoopCandidates): keyframes sharing
  // words with `bow`, except the query and keyframes connected to it; of those sharing more than
  // min_common_words_ratio of the best common-word count, the ones scoring >= min_score (the
  // lowest score of the query's covisible keyframes); grouped with their best covisibles (group
  // score = sum of the scores of its members that passed the word test), keeping the best member
  // of each group scoring > min_group_score_ratio of the best group. Sorted by group score, then
  // score, descending (ties: smaller id first).
  std::vector<PlaceCandidate> DetectLoopCandidates(KeyFrameId query, const BowVector& bow,
                                                   double min_score,
                                                   const CovisibilityProvider& covisibility) const;

  // Relocalization candidates for a frame (ORB-SLAM2 DetectRelocalizationCandidates): as above
  // without the exclusions and without a minimum score.
  std::vector<PlaceCandidate> DetectRelocalizationCandidates(
      const BowVector& bow, const CovisibilityProvider& covisibility) const;

 private:
  struct QueryExclusion;
  std::vector<PlaceCandidate> Query(const BowVector& bow, const QueryExclusion& exclusion,
                                    double min_score,
                                    const CovisibilityProvider& covisibility) const;

  const size_t num_words_;
  const KeyFrameDatabaseOptions options_;
  mutable std::shared_mutex mutex_;
  std::vector<std::vector<KeyFrameId>> inverted_file_;  // word -> keyframes
  std::unordered_map<KeyFrameId, BowVector> bows_;      // keyframe -> its BoW vector
};

}  // namespace dfslam

#endif  // DFSLAM_VOCABULARY_KEYFRAME_DATABASE_H_
