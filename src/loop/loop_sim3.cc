// Sim3 between the current keyframe and a loop candidate (ORB-SLAM2 LoopClosing::ComputeSim3):
// BoW matches -> Sim3 RANSAC -> SearchBySim3 -> OptimizeSim3 -> projection of the loop
// neighbourhood's points with the corrected pose.
#include <unordered_set>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/util/logging.h"

namespace dfslam {

namespace {

Eigen::Vector2d Pixel(const KeyFrame& kf, int i) {
  const cv::KeyPoint& kp = kf.features().undistorted(i);
  return Eigen::Vector2d(kp.pt.x, kp.pt.y);
}

// RANSAC input from the non-null entries of matches (current keypoint -> candidate point).
// `indices` receives the current keypoint index of each correspondence.
std::vector<Sim3Correspondence> RansacInput(const KeyFrame& current, const KeyFrame& candidate,
                                            const std::vector<std::shared_ptr<MapPoint>>& matches,
                                            std::vector<int>* indices) {
  const Rigid3d current_from_world = current.cam_from_world();
  const Rigid3d candidate_from_world = candidate.cam_from_world();
  const FrameFeatures& f1 = current.features();
  const FrameFeatures& f2 = candidate.features();
  std::vector<Sim3Correspondence> out;
  indices->clear();
  for (int i1 = 0; i1 < static_cast<int>(matches.size()); ++i1) {
    const std::shared_ptr<MapPoint>& p2 = matches[i1];
    const std::shared_ptr<MapPoint> p1 = current.GetMapPoint(i1);
    if (p2 == nullptr || p1 == nullptr || p1->IsBad() || p2->IsBad()) continue;
    const int i2 = p2->IndexInKeyFrame(candidate.id());
    if (i2 < 0) continue;
    Sim3Correspondence c;
    c.point1_in_cam1 = current_from_world * p1->position();
    c.point2_in_cam2 = candidate_from_world * p2->position();
    c.pixel1 = Pixel(current, i1);
    c.pixel2 = Pixel(candidate, i2);
    c.sigma2_1 = f1.LevelSigma2(f1.undistorted(i1).octave);
    c.sigma2_2 = f2.LevelSigma2(f2.undistorted(i2).octave);
    out.push_back(c);
    indices->push_back(i1);
  }
  return out;
}

// OptimizeSim3 over the non-null matches; outliers are cleared from *matches. Returns inliers
// (0 on failure).
int RefineSim3(const KeyFrame& current, const KeyFrame& candidate,
               const LoopClosingOptions& options, std::vector<std::shared_ptr<MapPoint>>* matches,
               Sim3d* current_from_candidate) {
  std::vector<int> indices;
  const std::vector<Sim3Correspondence> input = RansacInput(current, candidate, *matches, &indices);
  std::vector<Sim3Match> sim3_matches;
  sim3_matches.reserve(input.size());
  for (const Sim3Correspondence& c : input) {
    Sim3Match m;
    m.point1_in_cam1 = c.point1_in_cam1;
    m.point2_in_cam2 = c.point2_in_cam2;
    m.pixel1 = c.pixel1;
    m.pixel2 = c.pixel2;
    sim3_matches.push_back(m);
  }
  for (size_t k = 0; k < indices.size(); ++k) {
    sim3_matches[k].octave1 = current.features().undistorted(indices[k]).octave;
    const int i2 = (*matches)[indices[k]]->IndexInKeyFrame(candidate.id());
    sim3_matches[k].octave2 = candidate.features().undistorted(i2).octave;
  }
  // Drop entries that did not make it into the input (no live point on one side).
  std::vector<std::shared_ptr<MapPoint>> kept(matches->size(), nullptr);
  for (int i1 : indices) kept[i1] = (*matches)[i1];
  *matches = std::move(kept);

  const FrameFeatures& f = current.features();
  std::vector<double> sigma2(f.num_levels());
  for (int l = 0; l < f.num_levels(); ++l) sigma2[l] = f.LevelSigma2(l);
  Sim3OptimizationOptions sim3_options = options.sim3_optimization;
  sim3_options.fix_scale = options.FixScale();
  std::vector<bool> outliers;
  const Sim3OptimizationResult r = OptimizeSim3(current.camera(), sigma2, sim3_matches,
                                                current_from_candidate, &outliers, sim3_options);
  if (!r.success) return 0;
  for (size_t k = 0; k < indices.size(); ++k) {
    if (outliers[k]) (*matches)[indices[k]] = nullptr;
  }
  return r.num_inliers;
}

std::vector<std::shared_ptr<MapPoint>> NeighbourhoodPoints(const KeyFrame& loop_keyframe,
                                                           const std::shared_ptr<KeyFrame>& self) {
  std::vector<std::shared_ptr<KeyFrame>> group = {self};
  for (const auto& kf : loop_keyframe.OrderedCovisibles()) group.push_back(kf);
  std::unordered_set<MapPointId> seen;
  std::vector<std::shared_ptr<MapPoint>> points;
  for (const auto& kf : group) {
    if (kf == nullptr || kf->IsBad()) continue;
    for (const auto& p : kf->MapPoints()) {
      if (seen.insert(p->id()).second) points.push_back(p);
    }
  }
  return points;
}

int CountNonNull(const std::vector<std::shared_ptr<MapPoint>>& v) {
  int n = 0;
  for (const auto& p : v) n += p != nullptr ? 1 : 0;
  return n;
}

}  // namespace

std::optional<LoopMatch> ComputeLoopSim3(const std::shared_ptr<KeyFrame>& current,
                                         const std::vector<std::shared_ptr<KeyFrame>>& candidates,
                                         const LoopClosingOptions& options,
                                         LoopSim3Diagnostics* diagnostics) {
  CHECK(current != nullptr);
  LoopSim3Diagnostics diag;
  diag.candidates = static_cast<int>(candidates.size());
  std::optional<LoopMatch> accepted;
  BowSearchOptions bow_options;
  bow_options.ratio = options.bow_ratio;
  for (const std::shared_ptr<KeyFrame>& candidate : candidates) {
    if (candidate == nullptr || candidate->IsBad() || !candidate->HasBow()) continue;
    LoopMatch match;
    match.loop_keyframe = candidate;
    match.bow_matches = SearchByBow(*current, *candidate, options.thresholds, bow_options,
                                    &match.current_matches);
    if (match.bow_matches < options.min_bow_matches) continue;
    ++diag.with_enough_bow_matches;

    std::vector<int> indices;
    const std::vector<Sim3Correspondence> input =
        RansacInput(*current, *candidate, match.current_matches, &indices);
    Sim3RansacOptions ransac = options.ransac;
    ransac.fix_scale = options.FixScale();
    ransac.seed = options.ransac.seed ^ (current->id() * 1000003ULL + candidate->id());
    const Sim3RansacResult r = EstimateSim3Ransac(current->camera(), input, ransac);
    if (!r.success) continue;
    ++diag.ransac_successes;

    // Guided matching from the RANSAC inliers, then refinement.
    std::vector<std::shared_ptr<MapPoint>> guided(current->size(), nullptr);
    for (size_t k = 0; k < indices.size(); ++k) {
      if (r.inliers[k]) guided[indices[k]] = match.current_matches[indices[k]];
    }
    Sim3SearchOptions sim3_search;
    sim3_search.radius = options.sim3_search_radius;
    SearchBySim3(*current, *candidate, r.cam1_from_cam2, options.thresholds, sim3_search, &guided);
    Sim3d current_from_candidate = r.cam1_from_cam2;
    const int inliers = RefineSim3(*current, *candidate, options, &guided, &current_from_candidate);
    if (inliers < options.min_sim3_inliers) continue;
    ++diag.refined;

    match.current_from_loop = current_from_candidate;
    match.current_from_world = current_from_candidate * Sim3d(candidate->cam_from_world());
    match.current_matches = std::move(guided);
    match.sim3_inliers = inliers;
    match.loop_map_points = NeighbourhoodPoints(*candidate, candidate);
    Sim3ProjectionSearchOptions projection;
    projection.radius = options.projection_radius;
    SearchByProjection(*current, match.current_from_world, match.loop_map_points,
                       options.thresholds, projection, &match.current_matches);
    match.projection_matches = CountNonNull(match.current_matches);
    diag.best_projection_matches = std::max(diag.best_projection_matches, match.projection_matches);
    // As ORB-SLAM2: the first candidate with a refined Sim3 decides.
    if (match.projection_matches >= options.min_projection_matches) accepted = std::move(match);
    break;
  }
  VLOG(1) << "loop sim3: keyframe " << current->id() << " " << diag.candidates << " candidates, "
          << diag.with_enough_bow_matches << " with BoW matches, " << diag.ransac_successes
          << " RANSAC, " << diag.refined << " refined, " << diag.best_projection_matches
          << " projection matches";
  if (diagnostics != nullptr) *diagnostics = diag;
  return accepted;
}

}  // namespace dfslam
