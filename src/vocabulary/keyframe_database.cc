#include "dfslam/vocabulary/keyframe_database.h"

#include <algorithm>
#include <mutex>

#include "dfslam/util/error.h"

namespace dfslam {

// Which keyframes a query ignores: none (relocalization), or the query keyframe and those
// connected to it (loop detection).
struct KeyFrameDatabase::QueryExclusion {
  bool active = false;
  KeyFrameId query = kInvalidKeyFrameId;
  const CovisibilityProvider* covisibility = nullptr;

  bool Excludes(KeyFrameId id) const {
    return active && (id == query || covisibility->IsConnected(query, id));
  }
};

namespace {

// Per-query state of a keyframe that shares words with the query.
struct Sharing {
  int common_words = 0;
  bool eligible = false;  // not excluded
  bool scored = false;    // passed the common-word test and was scored
  double score = 0.0;
};

}  // namespace

bool KeyFrameDatabaseOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(min_common_words_ratio >= 0.0 && min_common_words_ratio <= 1.0)) {
    return fail("min_common_words_ratio must be in [0, 1]");
  }
  if (!(min_group_score_ratio >= 0.0 && min_group_score_ratio <= 1.0)) {
    return fail("min_group_score_ratio must be in [0, 1]");
  }
  if (covisibles_per_group < 0) return fail("covisibles_per_group must be >= 0");
  return true;
}

KeyFrameDatabase::KeyFrameDatabase(size_t num_words, const KeyFrameDatabaseOptions& options)
    : num_words_(num_words), options_(options), inverted_file_(num_words) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("keyframe database options: " + why);
}

void KeyFrameDatabase::Add(KeyFrameId id, const BowVector& bow) {
  if (id == kInvalidKeyFrameId) throw InvalidArgument("KeyFrameDatabase::Add: invalid keyframe id");
  for (const BowEntry& entry : bow) {
    if (entry.word >= num_words_) {
      throw InvalidArgument("KeyFrameDatabase::Add: word " + std::to_string(entry.word) +
                            " outside the vocabulary (" + std::to_string(num_words_) +
                            " words): BoW vector from another vocabulary?");
    }
  }
  std::unique_lock<std::shared_mutex> lock(mutex_);
  if (const auto it = bows_.find(id); it != bows_.end()) {
    for (const BowEntry& entry : it->second) {
      std::vector<KeyFrameId>& list = inverted_file_[entry.word];
      const auto pos = std::find(list.begin(), list.end(), id);
      if (pos != list.end()) list.erase(pos);
    }
  }
  for (const BowEntry& entry : bow) inverted_file_[entry.word].push_back(id);
  bows_[id] = bow;
}

void KeyFrameDatabase::Erase(KeyFrameId id) {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  const auto it = bows_.find(id);
  if (it == bows_.end()) return;
  for (const BowEntry& entry : it->second) {
    std::vector<KeyFrameId>& list = inverted_file_[entry.word];
    const auto pos = std::find(list.begin(), list.end(), id);
    if (pos != list.end()) {
      *pos = list.back();
      list.pop_back();
    }
  }
  bows_.erase(it);
}

void KeyFrameDatabase::Clear() {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  for (std::vector<KeyFrameId>& list : inverted_file_) list.clear();
  bows_.clear();
}

size_t KeyFrameDatabase::size() const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  return bows_.size();
}

bool KeyFrameDatabase::Contains(KeyFrameId id) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  return bows_.count(id) != 0;
}

std::vector<KeyFrameId> KeyFrameDatabase::KeyFramesWithWord(WordId word) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  if (word >= num_words_) return {};
  return inverted_file_[word];
}

std::vector<PlaceCandidate> KeyFrameDatabase::DetectLoopCandidates(
    KeyFrameId query, const BowVector& bow, double min_score,
    const CovisibilityProvider& covisibility) const {
  QueryExclusion exclusion;
  exclusion.active = true;
  exclusion.query = query;
  exclusion.covisibility = &covisibility;
  return Query(bow, exclusion, min_score, covisibility);
}

std::vector<PlaceCandidate> KeyFrameDatabase::DetectRelocalizationCandidates(
    const BowVector& bow, const CovisibilityProvider& covisibility) const {
  return Query(bow, QueryExclusion{}, /*min_score=*/0.0, covisibility);
}

std::vector<PlaceCandidate> KeyFrameDatabase::Query(
    const BowVector& bow, const QueryExclusion& exclusion, double min_score,
    const CovisibilityProvider& covisibility) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  // 1. Keyframes sharing words with the query, and how many.
  std::unordered_map<KeyFrameId, Sharing> sharing;
  for (const BowEntry& entry : bow) {
    if (entry.word >= num_words_) continue;
    for (KeyFrameId id : inverted_file_[entry.word]) ++sharing[id].common_words;
  }
  int max_common = 0;
  for (auto& [id, s] : sharing) {
    s.eligible = !exclusion.Excludes(id);
    if (s.eligible) max_common = std::max(max_common, s.common_words);
  }
  if (max_common == 0) return {};
  const double min_common = options_.min_common_words_ratio * max_common;

  // 2. Score those sharing enough words; keep those reaching min_score.
  std::vector<KeyFrameId> matches;
  for (auto& [id, s] : sharing) {
    if (!s.eligible || !(s.common_words > min_common)) continue;
    s.scored = true;
    s.score = L1Score(bow, bows_.at(id));
    if (s.score >= min_score) matches.push_back(id);
  }
  std::sort(matches.begin(), matches.end());  // a fixed order, independent of hashing

  // 3. Accumulate each match's score over its covisibility group; keep the group's best member.
  std::unordered_map<KeyFrameId, PlaceCandidate> best_of_group;
  double best_group_score = 0.0;
  for (KeyFrameId id : matches) {
    const Sharing& s = sharing.at(id);
    PlaceCandidate group{id, s.score, s.score, s.common_words};
    for (KeyFrameId neighbour : covisibility.BestCovisibles(id, options_.covisibles_per_group)) {
      const auto it = sharing.find(neighbour);
      if (neighbour == id || it == sharing.end() || !it->second.scored) continue;
      group.group_score += it->second.score;
      if (it->second.score > group.score) {
        group.id = neighbour;
        group.score = it->second.score;
        group.common_words = it->second.common_words;
      }
    }
    best_group_score = std::max(best_group_score, group.group_score);
    auto [pos, inserted] = best_of_group.emplace(group.id, group);
    if (!inserted && group.group_score > pos->second.group_score) pos->second = group;
  }

  // 4. Groups close enough to the best one, best first.
  const double min_group_score = options_.min_group_score_ratio * best_group_score;
  std::vector<PlaceCandidate> result;
  for (const auto& [id, candidate] : best_of_group) {
    if (candidate.group_score > min_group_score) result.push_back(candidate);
  }
  std::sort(result.begin(), result.end(), [](const PlaceCandidate& a, const PlaceCandidate& b) {
    if (a.group_score != b.group_score) return a.group_score > b.group_score;
    if (a.score != b.score) return a.score > b.score;
    return a.id < b.id;
  });
  return result;
}

}  // namespace dfslam
