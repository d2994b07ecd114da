#include "tracking/mono_initializer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "dfslam/map/map_point.h"
#include "dfslam/match/searches.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/util/logging.h"

namespace dfslam::tracking {

namespace {

Eigen::Vector2d Pixel(const Frame& frame, int i) {
  const cv::Point2f& p = frame.features().undistorted(i).pt;
  return Eigen::Vector2d(p.x, p.y);
}

void StartReference(const Frame& frame, MonoInitializerState* state) {
  state->reference = frame;
  state->previous_matched.resize(frame.size());
  for (int i = 0; i < frame.size(); ++i) state->previous_matched[i] = Pixel(frame, i);
  state->matches.assign(frame.size(), -1);
}

// Lower median (ORB-SLAM2 ComputeSceneMedianDepth(2) takes element (n - 1) / 2).
double LowerMedian(std::vector<double> values) {
  if (values.empty()) return -1.0;
  const size_t mid = (values.size() - 1) / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  return values[mid];
}

MonoInitResult Result(MonoInitStatus status, std::string detail, int num_matches = 0) {
  MonoInitResult result;
  result.status = status;
  result.detail = std::move(detail);
  result.num_matches = num_matches;
  return result;
}

// A two-view reconstruction is trusted only once the same reference reconstructs on
// options.mono_init_confirmations consecutive frames with translation directions within
// options.mono_init_max_direction_change_deg of each other. On real hand-held footage a single
// frame pair can pass every two-view check with a wrong motion (fast rotation, rolling shutter,
// blur: tum_fr1_rpy_gray frames 0-1 reconstruct with 1.8 deg of parallax from a 3 mm baseline,
// frames 0-2 .. 0-9 do not), and a map built on it is lost within half a second; real parallax
// persists from one frame to the next. Sets *wait when not (yet) confirmed.
bool Confirmed(const TrackerOptions& options, const TwoViewResult& two_view,
               MonoInitializerState* state, std::string* wait) {
  const Eigen::Vector3d direction = two_view.cam2_from_cam1.translation.normalized();
  const double cos_limit = std::cos(options.mono_init_max_direction_change_deg * M_PI / 180.0);
  const bool consistent = state->consecutive_reconstructions > 0 &&
                          direction.dot(state->last_translation) >= cos_limit;
  state->consecutive_reconstructions = consistent ? state->consecutive_reconstructions + 1 : 1;
  state->last_translation = direction;
  if (state->consecutive_reconstructions >= options.mono_init_confirmations) return true;
  std::ostringstream why;
  why << "two-view reconstruction " << state->consecutive_reconstructions << " of "
      << options.mono_init_confirmations << " consecutive (parallax " << two_view.parallax_deg
      << " deg): waiting for the next frame to confirm it";
  *wait = why.str();
  return false;
}

}  // namespace

void MonoInitializerState::Clear() {
  reference.reset();
  previous_matched.clear();
  matches.clear();
  consecutive_reconstructions = 0;
  last_translation.setZero();
}

const char* MonoInitStatusName(MonoInitStatus status) {
  switch (status) {
    case MonoInitStatus::kReferenceSet:
      return "reference_set";
    case MonoInitStatus::kNoReference:
      return "no_reference";
    case MonoInitStatus::kRestart:
      return "restart";
    case MonoInitStatus::kNotYet:
      return "not_yet";
    case MonoInitStatus::kRejected:
      return "rejected";
    case MonoInitStatus::kInitialized:
      return "initialized";
  }
  return "unknown";
}

std::optional<TwoViewMap> RefineTwoView(const TrackerOptions& options, const Frame& reference,
                                        const Frame& current,
                                        const std::vector<std::pair<int, int>>& pairs,
                                        const TwoViewResult& two_view, std::string* why) {
  CHECK(why != nullptr);
  CHECK_EQ(pairs.size(), two_view.triangulated.size());
  std::vector<std::pair<int, int>> kept_pairs;
  std::vector<Eigen::Vector3d> points;
  std::vector<ReprojectionObservation> observations;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!two_view.triangulated[k]) continue;
    const int point_index = static_cast<int>(points.size());
    points.push_back(two_view.points_in_cam1[k]);
    kept_pairs.push_back(pairs[k]);
    for (int view = 0; view < 2; ++view) {
      const Frame& frame = view == 0 ? reference : current;
      const int i = view == 0 ? pairs[k].first : pairs[k].second;
      ReprojectionObservation observation;
      observation.pose_index = view;
      observation.point_index = point_index;
      observation.pixel = Pixel(frame, i);
      observation.octave = frame.features().undistorted(i).octave;
      observations.push_back(observation);
    }
  }
  const FrameFeatures& features = current.features();
  std::vector<double> level_sigma2(features.num_levels());
  for (int l = 0; l < features.num_levels(); ++l) level_sigma2[l] = features.LevelSigma2(l);
  std::vector<Rigid3d> poses = {Rigid3d(), two_view.cam2_from_cam1};
  std::vector<bool> outliers;
  BundleAdjust(features.camera(), level_sigma2, &poses, {true, false}, &points, observations,
               &outliers, options.init_ba);

  TwoViewMap result;
  result.cam2_from_cam1 = poses[1];
  std::vector<double> depths;
  for (size_t p = 0; p < points.size(); ++p) {
    if (outliers[2 * p] || outliers[2 * p + 1]) continue;  // classified with positive depth too
    result.pairs.push_back(kept_pairs[p]);
    result.points.push_back(points[p]);
    depths.push_back(points[p].z());
  }
  const double median_depth = LowerMedian(depths);
  if (!(median_depth > 0.0)) {
    *why = "no positive median depth after the two-view BA";
    return std::nullopt;
  }
  if (static_cast<int>(result.points.size()) < options.min_mono_init_points) {
    *why = std::to_string(result.points.size()) + " points after the two-view BA (need " +
           std::to_string(options.min_mono_init_points) + ")";
    return std::nullopt;
  }
  const double scale = 1.0 / median_depth;
  result.cam2_from_cam1.translation *= scale;
  for (Eigen::Vector3d& point : result.points) point *= scale;
  return result;
}

MonoInitResult CreateInitialMap(const Vocabulary& vocabulary, const TwoViewMap& two_view_map,
                                Frame reference, Map* map, Frame* current) {
  CHECK(map != nullptr && current != nullptr);
  reference.SetPose(Rigid3d());
  current->SetPose(two_view_map.cam2_from_cam1);
  for (int i = 0; i < current->size(); ++i) current->ClearMapPoint(i);
  reference.ComputeBow(vocabulary);
  current->ComputeBow(vocabulary);
  MonoInitResult result;
  result.status = MonoInitStatus::kInitialized;
  result.initial = map->NewKeyFrame(reference);
  result.current = map->NewKeyFrame(*current);
  map->AddKeyFrame(result.initial);
  map->AddKeyFrame(result.current);
  for (size_t k = 0; k < two_view_map.points.size(); ++k) {
    const auto [i1, i2] = two_view_map.pairs[k];
    std::shared_ptr<MapPoint> point = map->NewMapPoint(two_view_map.points[k], result.current);
    Associate(result.initial, i1, point);
    Associate(result.current, i2, point);
    point->ComputeDistinctiveDescriptor();
    point->UpdateNormalAndDepth();
    current->SetMapPoint(i2, point);
    map->AddMapPoint(point);
  }
  result.initial->UpdateConnections();
  result.current->UpdateConnections();
  map->AddKeyFrameOrigin(result.initial);
  result.num_points = static_cast<int>(two_view_map.points.size());
  result.num_matches = result.num_points;
  return result;
}

MonoInitResult StepMonocularInitialization(const TrackerOptions& options,
                                           const Vocabulary& vocabulary,
                                           MonoInitializerState* state, Map* map, Frame* current) {
  CHECK(state != nullptr && map != nullptr && current != nullptr);
  if (!state->reference) {
    if (current->size() <= options.min_mono_init_keypoints) {
      return Result(MonoInitStatus::kNoReference, "too few keypoints for a reference frame");
    }
    StartReference(*current, state);
    return Result(MonoInitStatus::kReferenceSet, "reference frame set");
  }
  if (current->size() <= options.min_mono_init_keypoints) {
    state->Clear();
    return Result(MonoInitStatus::kRestart, "too few keypoints in the current frame");
  }
  const Frame& reference = *state->reference;
  const int num_matches =
      SearchForInitialization(reference.features(), current->features(), options.thresholds,
                              options.init_search, &state->previous_matched, &state->matches);
  if (num_matches < options.min_mono_init_matches) {
    state->Clear();
    return Result(MonoInitStatus::kRestart, std::to_string(num_matches) + " initialisation matches",
                  num_matches);
  }
  std::vector<std::pair<int, int>> pairs;
  std::vector<Eigen::Vector2d> pixels1, pixels2;
  for (int i1 = 0; i1 < static_cast<int>(state->matches.size()); ++i1) {
    const int i2 = state->matches[i1];
    if (i2 < 0) continue;
    pairs.emplace_back(i1, i2);
    pixels1.push_back(Pixel(reference, i1));
    pixels2.push_back(Pixel(*current, i2));
  }
  const TwoViewResult two_view =
      ReconstructTwoView(current->features().camera().K(), pixels1, pixels2, options.two_view);
  if (!two_view.success) {
    state->consecutive_reconstructions = 0;
    return Result(MonoInitStatus::kNotYet, "two-view reconstruction: " + two_view.failure,
                  num_matches);
  }
  if (std::string wait; !Confirmed(options, two_view, state, &wait)) {
    return Result(MonoInitStatus::kNotYet, wait, num_matches);
  }
  std::string why;
  const std::optional<TwoViewMap> refined =
      RefineTwoView(options, reference, *current, pairs, two_view, &why);
  if (!refined) {
    state->Clear();
    return Result(MonoInitStatus::kRejected, why, num_matches);
  }
  MonoInitResult result = CreateInitialMap(vocabulary, *refined, reference, map, current);
  result.num_matches = num_matches;
  state->Clear();
  LOG(INFO) << "New monocular map from frames " << result.initial->frame_index() << " and "
            << current->index() << " with " << result.num_points << " points ("
            << (two_view.used_homography ? "homography" : "fundamental") << ")";
  return result;
}

}  // namespace dfslam::tracking
