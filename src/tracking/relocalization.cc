// Relocalization (ORB-SLAM2 Tracking::Relocalization): database candidates, BoW matches, EPnP
// RANSAC, pose BA and projection searches per candidate (dfslam/tracking/relocalization.h).
#include "dfslam/tracking/relocalization.h"

#include <cmath>
#include <unordered_set>
#include <utility>
#include <vector>

#include "dfslam/map/map_point.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "tracking/frame_tracking.h"
#include "tracking/pnp_ransac.h"
#include "tracking/pose_adapter.h"

namespace dfslam {

namespace {

bool Fail(std::string* why, const std::string& field, const std::string& problem) {
  if (why != nullptr) *why = field + " " + problem;
  return false;
}

bool Positive(double value) { return std::isfinite(value) && value > 0.0; }

// Pose BA on the frame's associations, then outliers dropped; returns the remaining inliers
// (0 when the BA had too few correspondences).
int OptimizeAndDrop(const PoseOptimizationOptions& pose_options, Frame* frame) {
  const PoseOptimizationResult result = tracking::OptimizeFramePose(pose_options, frame);
  if (!result.optimized) return 0;
  return tracking::DiscardOutliers(tracking::TemporaryPoints(), frame).remaining;
}

std::unordered_set<MapPointId> AssociatedIds(const Frame& frame) {
  std::unordered_set<MapPointId> ids;
  for (const auto& point : frame.map_points()) {
    if (point != nullptr) ids.insert(point->id());
  }
  return ids;
}

// BoW matches of `keyframe` as PnP correspondences; `indices` gets the frame keypoint of each.
void MakeCorrespondences(const Frame& frame, const std::vector<std::shared_ptr<MapPoint>>& matches,
                         std::vector<tracking::PnpCorrespondence>* correspondences,
                         std::vector<int>* indices) {
  const FrameFeatures& features = frame.features();
  correspondences->clear();
  indices->clear();
  for (int i = 0; i < frame.size() && i < static_cast<int>(matches.size()); ++i) {
    if (matches[i] == nullptr || matches[i]->IsBad()) continue;
    const cv::KeyPoint& kp = features.undistorted(i);
    tracking::PnpCorrespondence c;
    c.point_in_world = matches[i]->position();
    c.pixel = Eigen::Vector2d(kp.pt.x, kp.pt.y);
    c.sigma2 = features.LevelSigma2(kp.octave);
    correspondences->push_back(c);
    indices->push_back(i);
  }
}

// The keyframes whose points the projection searches of step 5 use: the candidate, then its
// options.covisible_keyframes best covisibles (same map, not bad).
std::vector<std::shared_ptr<const KeyFrame>> SearchKeyFrames(const RelocalizationOptions& options,
                                                             const KeyFrame& keyframe) {
  std::vector<std::shared_ptr<const KeyFrame>> keyframes;
  if (options.covisible_keyframes <= 0) return keyframes;
  for (const auto& covisible : keyframe.BestCovisibles(options.covisible_keyframes)) {
    if (covisible == nullptr || covisible->IsBad()) continue;
    if (covisible->map_id() != keyframe.map_id()) continue;
    keyframes.push_back(covisible);
  }
  return keyframes;
}

// SearchByProjection of the candidate's points, then of each covisible's, skipping the points
// already associated; returns the associations added.
int SearchCandidatePoints(const KeyFrame& keyframe,
                          const std::vector<std::shared_ptr<const KeyFrame>>& covisibles,
                          const SearchThresholds& thresholds,
                          const KeyFrameProjectionSearchOptions& search, Frame* frame) {
  int added = SearchByProjection(keyframe, AssociatedIds(*frame), thresholds, search, frame);
  for (const auto& covisible : covisibles) {
    added += SearchByProjection(*covisible, AssociatedIds(*frame), thresholds, search, frame);
  }
  return added;
}

// Steps 4-6 for one candidate whose RANSAC found `ransac`: returns the inliers at the end.
int VerifyCandidate(const RelocalizationOptions& options, const SearchThresholds& thresholds,
                    const PoseOptimizationOptions& pose_options, const KeyFrame& keyframe,
                    const tracking::PnpRansacResult& ransac,
                    const std::vector<std::shared_ptr<MapPoint>>& matches,
                    const std::vector<int>& indices, Frame* frame) {
  tracking::ClearAssociations(frame);
  frame->SetPose(ransac.cam_from_world);
  for (size_t k = 0; k < indices.size(); ++k) {
    if (!ransac.inliers[k]) continue;
    frame->SetMapPoint(indices[k], matches[indices[k]]);
    frame->SetOutlier(indices[k], false);
  }
  int good = OptimizeAndDrop(pose_options, frame);
  VLOG(1) << "frame " << frame->index() << ": relocalization candidate " << keyframe.id() << " "
          << ransac.num_inliers << " RANSAC inliers, " << good << " after the pose BA";
  if (good < options.min_pose_inliers) return good;
  if (good >= options.min_inliers) return good;

  KeyFrameProjectionSearchOptions search;
  search.radius = options.search_radius;
  search.max_distance = thresholds.loose;
  search.check_orientation = options.check_orientation;
  const std::vector<std::shared_ptr<const KeyFrame>> covisibles = SearchKeyFrames(options, keyframe);
  int added = SearchCandidatePoints(keyframe, covisibles, thresholds, search, frame);
  if (good + added < options.min_inliers) return good;
  good = OptimizeAndDrop(pose_options, frame);
  if (good > options.fine_search_min_inliers && good < options.min_inliers) {
    search.radius = options.fine_search_radius;
    search.max_distance =
        thresholds.strict + options.fine_distance_fraction * (thresholds.loose - thresholds.strict);
    added = SearchCandidatePoints(keyframe, covisibles, thresholds, search, frame);
    if (good + added >= options.min_inliers) good = OptimizeAndDrop(pose_options, frame);
  }
  VLOG(1) << "frame " << frame->index() << ": relocalization candidate " << keyframe.id() << " "
          << good << " inliers after the projection searches";
  return good;
}

}  // namespace

bool RelocalizationOptions::Check(std::string* why) const {
  if (!(bow_ratio > 0.0 && bow_ratio <= 1.0)) return Fail(why, "bow_ratio", "must be in (0, 1]");
  if (min_bow_matches < 4) return Fail(why, "min_bow_matches", "must be >= 4");
  if (!(ransac_probability > 0.0 && ransac_probability < 1.0)) {
    return Fail(why, "ransac_probability", "must be in (0, 1)");
  }
  if (ransac_min_inliers < 4) return Fail(why, "ransac_min_inliers", "must be >= 4");
  if (!(ransac_min_inlier_ratio >= 0.0 && ransac_min_inlier_ratio <= 1.0)) {
    return Fail(why, "ransac_min_inlier_ratio", "must be in [0, 1]");
  }
  if (ransac_max_iterations < 1) return Fail(why, "ransac_max_iterations", "must be >= 1");
  if (!Positive(ransac_chi2)) return Fail(why, "ransac_chi2", "must be > 0");
  if (min_pose_inliers < 0) return Fail(why, "min_pose_inliers", "must be >= 0");
  if (min_inliers < min_pose_inliers) {
    return Fail(why, "min_inliers", "must be >= min_pose_inliers");
  }
  if (!Positive(search_radius)) return Fail(why, "search_radius", "must be > 0");
  if (!Positive(fine_search_radius)) return Fail(why, "fine_search_radius", "must be > 0");
  if (fine_search_min_inliers < 0) return Fail(why, "fine_search_min_inliers", "must be >= 0");
  if (covisible_keyframes < 0) return Fail(why, "covisible_keyframes", "must be >= 0");
  if (!(fine_distance_fraction >= 0.0 && fine_distance_fraction <= 1.0)) {
    return Fail(why, "fine_distance_fraction", "must be in [0, 1]");
  }
  return true;
}

RelocalizationResult Relocalize(const RelocalizationOptions& options,
                                const SearchThresholds& thresholds,
                                const PoseOptimizationOptions& pose_options,
                                const Vocabulary& vocabulary, const KeyFrameDatabase& database,
                                const Map& map, Frame* frame, int only_map_id) {
  CHECK(frame != nullptr);
  RelocalizationResult result;
  frame->ComputeBow(vocabulary);
  const std::vector<PlaceCandidate> candidates =
      database.DetectRelocalizationCandidates(frame->bow(), map);
  result.candidates = static_cast<int>(candidates.size());

  BowSearchOptions bow_search;
  bow_search.ratio = options.bow_ratio;
  bow_search.check_orientation = options.check_orientation;
  tracking::PnpRansacOptions ransac_options;
  ransac_options.probability = options.ransac_probability;
  ransac_options.min_inliers = options.ransac_min_inliers;
  ransac_options.min_inlier_ratio = options.ransac_min_inlier_ratio;
  ransac_options.max_iterations = options.ransac_max_iterations;
  ransac_options.chi2 = options.ransac_chi2;
  Random random(options.seed + frame->index());

  std::vector<std::shared_ptr<MapPoint>> matches;
  std::vector<tracking::PnpCorrespondence> correspondences;
  std::vector<int> indices;
  for (const PlaceCandidate& candidate : candidates) {
    const std::shared_ptr<KeyFrame> keyframe = map.GetKeyFrame(candidate.id);
    if (keyframe == nullptr || keyframe->IsBad()) continue;
    if (only_map_id >= 0 && keyframe->map_id() != only_map_id) continue;
    const int num_matches = SearchByBow(*keyframe, *frame, thresholds, bow_search, &matches);
    VLOG(1) << "frame " << frame->index() << ": relocalization candidate " << keyframe->id()
            << " (score " << candidate.score << ") " << num_matches << " BoW matches";
    if (num_matches < options.min_bow_matches) continue;
    ++result.candidates_matched;
    MakeCorrespondences(*frame, matches, &correspondences, &indices);
    const tracking::PnpRansacResult ransac =
        tracking::EpnpRansac(correspondences, frame->features().camera(), ransac_options, &random);
    if (!ransac.ok) continue;
    ++result.candidates_ransac;
    const int good = VerifyCandidate(options, thresholds, pose_options, *keyframe, ransac, matches,
                                     indices, frame);
    if (good >= options.min_inliers) {
      result.ok = true;
      result.inliers = good;
      result.keyframe = keyframe;
      return result;
    }
  }
  tracking::ClearAssociations(frame);
  return result;
}

}  // namespace dfslam
