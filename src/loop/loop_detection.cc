// Loop detection (ORB-SLAM2 LoopClosing::DetectLoop): database candidates above the lowest
// covisible score, kept once their covisibility groups are consistent over consecutive keyframes.
#include <algorithm>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

// Lowest BoW score between `current` and its covisibility-graph neighbours (1 without any, as
// ORB-SLAM2).
double MinCovisibleScore(const KeyFrame& current, const Vocabulary& vocabulary) {
  const BowVector bow = current.bow();
  double min_score = 1.0;
  for (const std::shared_ptr<KeyFrame>& kf : current.OrderedCovisibles()) {
    if (kf->IsBad() || !kf->HasBow()) continue;
    min_score = std::min(min_score, vocabulary.Score(bow, kf->bow()));
  }
  return min_score;
}

// The candidate and every keyframe sharing points with it.
std::set<KeyFrameId> GroupOf(const KeyFrame& candidate) {
  std::set<KeyFrameId> group = {candidate.id()};
  for (const std::shared_ptr<KeyFrame>& kf : candidate.ConnectedKeyFrames()) group.insert(kf->id());
  return group;
}

bool Intersects(const std::set<KeyFrameId>& a, const std::set<KeyFrameId>& b) {
  for (KeyFrameId id : a) {
    if (b.count(id) > 0) return true;
  }
  return false;
}

}  // namespace

LoopDetectionResult DetectLoop(const std::shared_ptr<KeyFrame>& current, const Map& map,
                               const KeyFrameDatabase& database, const Vocabulary& vocabulary,
                               const LoopClosingOptions& options, LoopDetectionState* state) {
  CHECK(current != nullptr);
  CHECK(state != nullptr);
  LoopDetectionResult result;
  if (current->id() < state->last_loop_keyframe + options.min_keyframes_between_loops ||
      !current->HasBow()) {
    result.skipped = true;
    return result;
  }
  result.min_score = MinCovisibleScore(*current, vocabulary);
  std::vector<std::shared_ptr<KeyFrame>> candidates;
  for (const PlaceCandidate& c :
       database.DetectLoopCandidates(current->id(), current->bow(), result.min_score, map)) {
    if (c.id >= current->id()) continue;  // inserted after `current`: not a loop
    std::shared_ptr<KeyFrame> kf = map.GetKeyFrame(c.id);
    if (kf != nullptr && !kf->IsBad()) candidates.push_back(std::move(kf));
  }
  result.num_candidates = static_cast<int>(candidates.size());
  if (candidates.empty()) {
    state->groups.clear();
    return result;
  }

  // A candidate group is consistent with a previous group when they share a keyframe; it then
  // inherits that group's consistency + 1 (each previous group extended at most once).
  std::vector<ConsistentGroup> current_groups;
  std::vector<char> previous_extended(state->groups.size(), 0);
  for (const std::shared_ptr<KeyFrame>& candidate : candidates) {
    const std::set<KeyFrameId> group = GroupOf(*candidate);
    bool enough = false;
    bool consistent_with_any = false;
    for (size_t g = 0; g < state->groups.size(); ++g) {
      if (!Intersects(group, state->groups[g].keyframes)) continue;
      consistent_with_any = true;
      const int consistency = state->groups[g].consistency + 1;
      if (!previous_extended[g]) {
        current_groups.push_back({group, consistency});
        previous_extended[g] = 1;
      }
      if (consistency >= options.consistency_threshold && !enough) {
        result.consistent.push_back(candidate);
        enough = true;
      }
    }
    if (!consistent_with_any) current_groups.push_back({group, 0});
  }
  state->groups = std::move(current_groups);
  VLOG(1) << "loop detection: keyframe " << current->id() << " min score " << result.min_score
          << ", " << result.num_candidates << " candidates, " << result.consistent.size()
          << " consistent";
  return result;
}

}  // namespace dfslam
