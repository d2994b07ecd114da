// Frame -> PoseObservation -> OptimizePose -> pose and outliers back into the Frame.
#include "tracking/pose_adapter.h"

#include <gtest/gtest.h>

#include "dfslam/map/map_point.h"
#include "tracking/stereo_initializer.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

// A map from an RGB-D frame at the identity, and a second frame at `truth` associated to it
// through the world point ids; `wrong` associations are shuffled to other points.
struct Scene {
  Map map;
  std::unique_ptr<Vocabulary> vocabulary;
  std::optional<Frame> frame;
  std::vector<bool> is_wrong;
};

void MakeScene(const SyntheticWorld& world, const Rigid3d& truth, int wrong, Scene* scene) {
  scene->vocabulary = world.TrainVocabulary();
  std::vector<int> ids0, ids1;
  Frame first = world.RgbdFrame(0, Rigid3d(), {}, 1, true, &ids0);
  ASSERT_NE(tracking::InitializeFromDepth(500, *scene->vocabulary, &scene->map, &first), nullptr);
  std::map<int, std::shared_ptr<MapPoint>> point_of_world;
  for (int i = 0; i < first.size(); ++i) {
    if (ids0[i] >= 0 && first.map_point(i) != nullptr) point_of_world[ids0[i]] = first.map_point(i);
  }
  scene->frame = world.RgbdFrame(1, truth, {}, 2, true, &ids1);
  Frame& frame = *scene->frame;
  scene->is_wrong.assign(frame.size(), false);
  std::vector<std::shared_ptr<MapPoint>> all = scene->map.MapPoints();
  int made_wrong = 0;
  for (int j = 0; j < frame.size(); ++j) {
    const auto it = point_of_world.find(ids1[j]);
    if (ids1[j] < 0 || it == point_of_world.end()) continue;
    if (made_wrong < wrong) {  // a gross outlier: some other point
      frame.SetMapPoint(j, all[(j * 37 + 11) % all.size()]);
      scene->is_wrong[j] = true;
      ++made_wrong;
    } else {
      frame.SetMapPoint(j, it->second);
    }
  }
}

TEST(PoseAdapterTest, RecoversThePoseAndFlagsGrossOutliers) {
  WorldOptions options;
  const SyntheticWorld world(options);
  const Rigid3d truth = CameraPose(Eigen::Vector3d(0.1, -0.03, 0.05), 3.0, -1.0);
  Scene scene;
  MakeScene(world, truth, 40, &scene);
  const int associated = scene.frame->NumTrackedPoints();
  ASSERT_GT(associated, 400);
  // Start 5 cm and 2 degrees away.
  scene.frame->SetPose(CameraPose(Eigen::Vector3d(0.14, 0.0, 0.07), 5.0, 0.0));
  const PoseOptimizationResult result =
      tracking::OptimizeFramePose(PoseOptimizationOptions(), &*scene.frame);
  ASSERT_TRUE(result.optimized);
  EXPECT_LT((Center(scene.frame->cam_from_world()) - Center(truth)).norm(), 0.005);
  EXPECT_LT(RotationAngle(scene.frame->cam_from_world().rotation * truth.rotation.conjugate()),
            0.2 * M_PI / 180.0);
  int flagged_wrong = 0, flagged = 0;
  for (int i = 0; i < scene.frame->size(); ++i) {
    if (scene.frame->map_point(i) == nullptr) continue;
    flagged += scene.frame->IsOutlier(i) ? 1 : 0;
    flagged_wrong += scene.frame->IsOutlier(i) && scene.is_wrong[i] ? 1 : 0;
  }
  EXPECT_GE(flagged_wrong, 38);                         // (nearly) every shuffled association
  EXPECT_LE(flagged, flagged_wrong + associated / 20);  // and few good ones
  EXPECT_EQ(result.num_inliers + result.num_outliers, associated);

  const tracking::DiscardResult discard = tracking::DiscardOutliers({}, &*scene.frame);
  EXPECT_EQ(static_cast<int>(discard.discarded.size()), flagged);
  EXPECT_EQ(discard.remaining, associated - flagged);
  EXPECT_EQ(discard.remaining_mapped, discard.remaining);
  EXPECT_EQ(scene.frame->NumTrackedPoints(), discard.remaining);
  for (int i = 0; i < scene.frame->size(); ++i) EXPECT_FALSE(scene.frame->IsOutlier(i));
  // Temporary points do not count as mapped.
  tracking::TemporaryPoints temporaries;
  for (int i = 0; i < scene.frame->size(); ++i) {
    if (scene.frame->map_point(i) != nullptr) temporaries.insert(scene.frame->map_point(i).get());
  }
  EXPECT_EQ(tracking::DiscardOutliers(temporaries, &*scene.frame).remaining_mapped, 0);
}

TEST(PoseAdapterTest, ObservationsCarryDepthAndOctave) {
  WorldOptions options;
  const SyntheticWorld world(options);
  Scene scene;
  MakeScene(world, Rigid3d(), 0, &scene);
  std::vector<int> indices;
  const std::vector<PoseObservation> observations =
      tracking::MakePoseObservations(*scene.frame, &indices);
  ASSERT_EQ(static_cast<int>(observations.size()), scene.frame->NumTrackedPoints());
  for (size_t k = 0; k < observations.size(); ++k) {
    const int i = indices[k];
    const FrameFeatures& f = scene.frame->features();
    EXPECT_EQ(observations[k].octave, f.undistorted(i).octave);
    EXPECT_DOUBLE_EQ(observations[k].pixel.x(), f.undistorted(i).pt.x);
    EXPECT_DOUBLE_EQ(observations[k].right_x, f.HasDepth(i) ? f.right_x(i) : -1.0);
    EXPECT_EQ(observations[k].point_in_world, scene.frame->map_point(i)->position());
  }
}

TEST(PoseAdapterTest, TooFewCorrespondencesLeaveThePose) {
  WorldOptions options;
  const SyntheticWorld world(options);
  Frame frame = world.RgbdFrame(0, Rigid3d(), {}, 1);
  const Rigid3d start = CameraPose(Eigen::Vector3d(0.3, 0, 0), 1.0);
  frame.SetPose(start);
  const PoseOptimizationResult result = tracking::OptimizeFramePose({}, &frame);
  EXPECT_FALSE(result.optimized);
  EXPECT_EQ(frame.cam_from_world().translation, start.translation);
}

}  // namespace
}  // namespace dfslam::tracking_testing
