// LocalBundleAdjustment: window selection, error reduction, fixed keyframes, outlier erasure.
#include <gtest/gtest.h>

#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/optim/synthetic_scene.h"
#include "mapping/mapping_test_scene.h"

namespace dfslam {
namespace {

using mapping_testing::AddObservedPoint;
using mapping_testing::BuiltKeyFrame;
using mapping_testing::CamFromWorldAt;
using mapping_testing::MakeSceneKeyFrame;
using mapping_testing::SyntheticWorld;
using mapping_testing::View;
using mapping_testing::ViewSpec;

const Eigen::Vector3d kBoxLo(-2.0, -1.5, 4.0);
const Eigen::Vector3d kBoxHi(2.0, 1.5, 8.0);

bool SamePose(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.coeffs() == b.rotation.coeffs() && a.translation == b.translation;
}

// Sum over keyframes of |centre error| + rotation angle error (radians, times 1 m).
double PoseError(const std::vector<BuiltKeyFrame>& kfs, const std::vector<Rigid3d>& truth) {
  double e = 0.0;
  for (size_t k = 0; k < kfs.size(); ++k) {
    const Rigid3d est = kfs[k].keyframe->cam_from_world();
    e += (est.Inverse().translation - truth[k].Inverse().translation).norm();
    e += RotationAngle(est.rotation * truth[k].rotation.conjugate());
  }
  return e;
}

double PointRmse(const std::vector<std::shared_ptr<MapPoint>>& points,
                 const std::vector<Eigen::Vector3d>& truth) {
  double sum = 0.0;
  for (size_t i = 0; i < points.size(); ++i)
    sum += (points[i]->position() - truth[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(points.size()));
}

TEST(LocalBundleAdjustmentTest, StereoWindowReducesErrorAndErasesOutliers) {
  SyntheticWorld world(17);
  Map map;
  // Inside every view.
  const std::vector<int> ids = world.AddPoints(150, {-1.0, -1.2, 5.0}, {2.0, 1.2, 8.0});
  std::vector<BuiltKeyFrame> kfs;
  std::vector<Rigid3d> truth;
  std::map<int, Eigen::Vector2d> outliers;
  for (int j = 0; j < 5; ++j) outliers[ids[10 * j]] = Eigen::Vector2d(30.0 + 5 * j, -25.0);
  for (int k = 0; k < 5; ++k) {
    truth.push_back(CamFromWorldAt({0.3 * k, 0.02 * k, 0}, 0.02 * k));
    ViewSpec spec = View(truth.back(), ids, 0, /*stereo=*/true);
    if (k == 2) spec.pixel_offsets = outliers;
    kfs.push_back(MakeSceneKeyFrame(&map, &world, spec, k));
  }
  Random random(5);
  for (int k = 1; k < 5; ++k) kfs[k].keyframe->SetPose(PerturbPose(truth[k], 0.5, 0.03, &random));
  std::vector<const BuiltKeyFrame*> views;
  for (const auto& kf : kfs) views.push_back(&kf);
  std::vector<std::shared_ptr<MapPoint>> points;
  std::vector<Eigen::Vector3d> truth_points;
  for (int id : ids) {
    const Eigen::Vector3d noisy =
        world.point(id).position + Eigen::Vector3d(random.Gaussian(0, 0.03),
                                                   random.Gaussian(0, 0.03),
                                                   random.Gaussian(0, 0.03));
    points.push_back(AddObservedPoint(&map, world, id, views, &noisy));
    truth_points.push_back(world.point(id).position);
  }
  ASSERT_EQ(points.size(), 150u);
  for (auto& kf : kfs) kf.keyframe->UpdateConnections();
  const Rigid3d first_before = kfs[0].keyframe->cam_from_world();
  const double pose_error_before = PoseError(kfs, truth);
  const double point_error_before = PointRmse(points, truth_points);

  const LocalBundleAdjustmentSummary summary =
      LocalBundleAdjustment(kfs[4].keyframe, LocalBundleAdjustmentOptions(), &map);
  ASSERT_TRUE(summary.ran);
  EXPECT_EQ(summary.local_keyframes, 5);
  EXPECT_EQ(summary.fixed_keyframes, 0);
  EXPECT_EQ(summary.points, 150);
  EXPECT_EQ(summary.observations, 750);
  EXPECT_EQ(summary.result.num_free_poses, 4);
  // The five shifted keypoints lose their observations, and nothing else does.
  EXPECT_EQ(summary.observations_erased, 5);
  for (const auto& [id, offset] : outliers) {
    const int index = kfs[2].index_of.at(id);
    EXPECT_EQ(kfs[2].keyframe->GetMapPoint(index), nullptr);
    EXPECT_FALSE(points[std::find(ids.begin(), ids.end(), id) - ids.begin()]->IsInKeyFrame(
        kfs[2].keyframe->id()));
  }
  EXPECT_EQ(summary.points_erased, 0);

  EXPECT_TRUE(SamePose(kfs[0].keyframe->cam_from_world(), first_before));
  const double pose_error_after = PoseError(kfs, truth);
  const double point_error_after = PointRmse(points, truth_points);
  EXPECT_LT(pose_error_after, pose_error_before / 100.0)
      << pose_error_before << " -> " << pose_error_after;
  EXPECT_LT(point_error_after, point_error_before / 100.0)
      << point_error_before << " -> " << point_error_after;
  EXPECT_LT(point_error_after, 1e-3);
  std::printf("stereo local BA: pose error %.3g -> %.3g, point RMSE %.3g -> %.3g m, %.3f s\n",
              pose_error_before, pose_error_after, point_error_before, point_error_after,
              summary.result.seconds);
  // Normals and depth ranges follow the moved points.
  for (const auto& p : points) EXPECT_GT(p->MaxDistance(), 3.0);
}

// Monocular window: origin A and B share S1, B and C (current) share S2, D sees 10 points of S2
// (weight 10 < 15: not a covisibility edge of C). Local = {C, B}; fixed = {A, D}.
struct MonoWindowScene {
  SyntheticWorld world{23};
  Map map;
  std::vector<int> s1, s2;
  BuiltKeyFrame a, b, c, d;
  std::vector<std::shared_ptr<MapPoint>> points;
  std::vector<Eigen::Vector3d> truth_points;
  std::vector<Rigid3d> truth;

  MonoWindowScene() {
    // Inside every view, so that every point has two observations or more.
    s1 = world.AddPoints(100, {-1.0, -1.2, 5.0}, {2.0, 1.2, 8.0});
    s2 = world.AddPoints(100, {-1.0, -1.2, 5.0}, {2.0, 1.2, 8.0});
    truth = {CamFromWorldAt({0, 0, 0}), CamFromWorldAt({0.4, 0, 0}, 0.02),
             CamFromWorldAt({0.8, 0.05, 0}, 0.04), CamFromWorldAt({1.2, 0, 0.1}, 0.05)};
    std::vector<int> both = s1;
    both.insert(both.end(), s2.begin(), s2.end());
    const std::vector<int> few(s2.begin(), s2.begin() + 10);
    a = MakeSceneKeyFrame(&map, &world, View(truth[0], s1), 0);
    b = MakeSceneKeyFrame(&map, &world, View(truth[1], both), 1);
    c = MakeSceneKeyFrame(&map, &world, View(truth[2], s2), 2);
    d = MakeSceneKeyFrame(&map, &world, View(truth[3], few), 3);
    for (int id : both) {
      points.push_back(AddObservedPoint(&map, world, id, {&a, &b, &c, &d}));
      truth_points.push_back(world.point(id).position);
    }
    for (auto* kf : {&a, &b, &c, &d}) kf->keyframe->UpdateConnections();
  }
};

TEST(LocalBundleAdjustmentTest, WindowHasCovisiblesFreeAndOtherObserversFixed) {
  MonoWindowScene scene;
  const LocalBundleAdjustmentWindow window =
      CollectLocalBundleAdjustmentWindow(scene.c.keyframe, scene.map);
  ASSERT_EQ(window.local_keyframes.size(), 2u);
  EXPECT_EQ(window.local_keyframes[0], scene.c.keyframe);
  EXPECT_EQ(window.local_keyframes[1], scene.b.keyframe);
  ASSERT_EQ(window.fixed_keyframes.size(), 2u);
  EXPECT_EQ(window.fixed_keyframes[0], scene.a.keyframe);
  EXPECT_EQ(window.fixed_keyframes[1], scene.d.keyframe);
  EXPECT_EQ(window.points.size(), 200u);
  EXPECT_EQ(window.num_free_keyframes, 2);

  // From A: local = {A, B}, A is the origin and stays fixed.
  const LocalBundleAdjustmentWindow from_a =
      CollectLocalBundleAdjustmentWindow(scene.a.keyframe, scene.map);
  ASSERT_EQ(from_a.local_keyframes.size(), 2u);
  EXPECT_TRUE(from_a.local_fixed[0]);
  EXPECT_FALSE(from_a.local_fixed[1]);
  EXPECT_EQ(from_a.num_free_keyframes, 1);
}

TEST(LocalBundleAdjustmentTest, MonocularWindowConvergesWithFixedObserversUntouched) {
  MonoWindowScene scene;
  Random random(9);
  scene.b.keyframe->SetPose(PerturbPose(scene.truth[1], 0.5, 0.03, &random));
  scene.c.keyframe->SetPose(PerturbPose(scene.truth[2], 0.5, 0.03, &random));
  for (const auto& p : scene.points) {
    p->SetPosition(p->position() + Eigen::Vector3d(random.Gaussian(0, 0.03),
                                                   random.Gaussian(0, 0.03),
                                                   random.Gaussian(0, 0.03)));
  }
  const Rigid3d a_before = scene.a.keyframe->cam_from_world();
  const Rigid3d d_before = scene.d.keyframe->cam_from_world();
  const std::vector<BuiltKeyFrame> free_kfs = {scene.b, scene.c};
  const std::vector<Rigid3d> free_truth = {scene.truth[1], scene.truth[2]};
  const double pose_before = PoseError(free_kfs, free_truth);
  const double point_before = PointRmse(scene.points, scene.truth_points);

  BundleAdjustmentOptions options = LocalBundleAdjustmentOptions();
  options.num_iterations = 10;
  const LocalBundleAdjustmentSummary summary =
      LocalBundleAdjustment(scene.c.keyframe, options, &scene.map);
  ASSERT_TRUE(summary.ran);
  EXPECT_EQ(summary.result.num_free_poses, 2);
  EXPECT_EQ(summary.observations_erased, 0);
  EXPECT_TRUE(SamePose(scene.a.keyframe->cam_from_world(), a_before));
  EXPECT_TRUE(SamePose(scene.d.keyframe->cam_from_world(), d_before));
  const double pose_after = PoseError(free_kfs, free_truth);
  const double point_after = PointRmse(scene.points, scene.truth_points);
  EXPECT_LT(pose_after, pose_before / 100.0) << pose_before << " -> " << pose_after;
  EXPECT_LT(point_after, point_before / 100.0) << point_before << " -> " << point_after;
  std::printf("mono local BA: pose error %.3g -> %.3g, point RMSE %.3g -> %.3g m\n", pose_before,
              pose_after, point_before, point_after);
}

TEST(LocalBundleAdjustmentTest, SkipsWithoutFreeKeyFrameAndWhenAborted) {
  MonoWindowScene scene;
  // Remove B's and C's links so that A is alone: only the origin is local.
  Map lone;
  SyntheticWorld world(2);
  const std::vector<int> ids = world.AddPoints(30, kBoxLo, kBoxHi);
  const BuiltKeyFrame only =
      MakeSceneKeyFrame(&lone, &world, View(CamFromWorldAt({0, 0, 0}), ids), 0);
  for (int id : ids) AddObservedPoint(&lone, world, id, {&only});
  const LocalBundleAdjustmentSummary skipped =
      LocalBundleAdjustment(only.keyframe, LocalBundleAdjustmentOptions(), &lone);
  EXPECT_FALSE(skipped.ran);
  EXPECT_EQ(skipped.local_keyframes, 1);

  std::atomic<bool> abort{true};
  BundleAdjustmentOptions options = LocalBundleAdjustmentOptions();
  options.abort = &abort;
  const Rigid3d before = scene.c.keyframe->cam_from_world();
  const LocalBundleAdjustmentSummary aborted =
      LocalBundleAdjustment(scene.c.keyframe, options, &scene.map);
  EXPECT_FALSE(aborted.ran);
  EXPECT_TRUE(SamePose(scene.c.keyframe->cam_from_world(), before));
}

}  // namespace
}  // namespace dfslam
