// Relocalization (dfslam/tracking/relocalization.h) and localization-only mode on the synthetic
// worlds: a map is built on a 2 m motion (RGB-D, deterministic local mapping), then the tracker
// is lost (a frame that sees nothing) and gets a frame of another mapped place; frames of
// unmapped places keep it lost without touching the map; in localization-only mode the map's
// keyframes and points do not change. Plus EPnP RANSAC on exact correspondences.
#include "dfslam/tracking/relocalization.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"
#include "tracking/pnp_ransac.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

// Frame k of the mapping motion (as tracker_rgbd_test: 2 m sideways, 15 deg yaw sweep).
Rigid3d MotionPose(int k) {
  const double t = k / 59.0;
  return CameraPose(Eigen::Vector3d(2.0 * t, 0.15 * std::sin(3.0 * t), 0.4 * t),
                    15.0 * std::sin(2.0 * t), 3.0 * std::sin(4.0 * t));
}

constexpr int kMapFrames = 45;

double PositionError(const Rigid3d& pose, const Rigid3d& truth) {
  return (Center(pose) - Center(truth)).norm();
}

double RotationErrorDeg(const Rigid3d& pose, const Rigid3d& truth) {
  return RotationAngle(pose.rotation * truth.rotation.conjugate()) * 180.0 / M_PI;
}

// A rig whose map was built on MotionPose(0 .. kMapFrames - 1).
std::unique_ptr<TrackingRig> MappedRig(DescriptorType type) {
  WorldOptions world;
  world.type = type;
  auto rig = std::make_unique<TrackingRig>(world, SensorType::kRgbd);
  for (int k = 0; k < kMapFrames; ++k) {
    const std::optional<Rigid3d> pose = rig->Step(rig->MakeFrame(k, MotionPose(k)));
    CHECK(pose.has_value()) << "mapping frame " << k << " not tracked";
  }
  return rig;
}

class RelocalizationTest : public ::testing::TestWithParam<DescriptorType> {};

TEST_P(RelocalizationTest, LostTrackerRelocalizesAtAnotherMappedPlace) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  uint64_t index = kMapFrames;
  EXPECT_FALSE(rig->Step(rig->ClutterFrame(index++)));
  ASSERT_EQ(rig->tracker().state(), TrackingState::kLost);
  EXPECT_EQ(rig->tracker().num_relocalizations(), 0);

  // Kidnapped 1.3 m back along the motion (frame 15's place, fresh noise).
  const Rigid3d truth = MotionPose(15);
  const std::optional<Rigid3d> pose = rig->Step(rig->MakeFrame(index++, truth));
  ASSERT_TRUE(pose.has_value()) << "not relocalized at the first frame";
  EXPECT_TRUE(rig->tracker().relocalized());
  EXPECT_EQ(rig->tracker().num_relocalizations(), 1);
  EXPECT_EQ(rig->tracker().state(), TrackingState::kOk);
  const double error = PositionError(*pose, truth);
  std::printf("[%s] relocalized at the first frame: %.2f mm, %.3f deg\n",
              DescriptorTypeName(GetParam()), 1e3 * error, RotationErrorDeg(*pose, truth));
  EXPECT_LT(error, 0.02);
  EXPECT_LT(RotationErrorDeg(*pose, truth), 0.5);
  // The record of the relocalized frame chains to a keyframe of that place.
  const FrameRecord& record = rig->tracker().frame_records().back();
  ASSERT_NE(record.reference, nullptr);
  EXPECT_LT((Center(record.reference->cam_from_world()) - Center(truth)).norm(), 1.0);

  // Tracking goes on from there (reference keyframe, then the motion model).
  double max_error = 0.0;
  for (int k = 16; k < 26; ++k) {
    const std::optional<Rigid3d> next = rig->Step(rig->MakeFrame(index++, MotionPose(k)));
    ASSERT_TRUE(next.has_value()) << "frame of place " << k << " not tracked";
    EXPECT_FALSE(rig->tracker().relocalized());
    max_error = std::max(max_error, PositionError(*next, MotionPose(k)));
  }
  EXPECT_LT(max_error, 0.02);
  EXPECT_EQ(rig->tracker().num_relocalizations(), 1);
}

// ORB-SLAM2: within fps frames of a relocalization local-map tracking needs 50 inliers, not 30.
TEST_P(RelocalizationTest, FramesRightAfterARelocalizationNeedFiftyInliers) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  ViewOptions sparse;
  sparse.max_keypoints = 55;  // 30 to 50 mapped inliers at frame 44's place
  sparse.clutter_fraction = 0.0;
  uint64_t index = kMapFrames;
  // Without a relocalization such a frame is tracked (>= 30 inliers)...
  ASSERT_TRUE(rig->Step(rig->MakeFrame(index++, MotionPose(kMapFrames - 1), sparse)));
  // ... right after one it is not.
  EXPECT_FALSE(rig->Step(rig->ClutterFrame(index++)));
  ASSERT_TRUE(rig->Step(rig->MakeFrame(index++, MotionPose(kMapFrames - 2))));
  ASSERT_TRUE(rig->tracker().relocalized());
  // (One full frame first: the sparse one then searches with the usual window, not factor 5.)
  ASSERT_TRUE(rig->Step(rig->MakeFrame(index++, MotionPose(kMapFrames - 2))));
  EXPECT_FALSE(rig->Step(rig->MakeFrame(index++, MotionPose(kMapFrames - 1), sparse)));
  EXPECT_EQ(rig->tracker().state(), TrackingState::kLost);
  // And it relocalizes again on the next full frame.
  EXPECT_TRUE(rig->Step(rig->MakeFrame(index++, MotionPose(kMapFrames - 1))));
  EXPECT_EQ(rig->tracker().num_relocalizations(), 2);
}

TEST_P(RelocalizationTest, TeleportedTrackerIsBackWithinThreeFrames) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  // No lost frame in between: frame 44 -> frame 5's place (1.7 m, 9 degrees of yaw).
  uint64_t index = kMapFrames;
  int back_at = -1;
  double error = 1e9;
  for (int step = 0; step < 3 && back_at < 0; ++step) {
    const Rigid3d truth = MotionPose(5 + step);
    const std::optional<Rigid3d> pose = rig->Step(rig->MakeFrame(index++, truth));
    if (pose && PositionError(*pose, truth) < 0.02) {
      back_at = step;
      error = PositionError(*pose, truth);
    }
  }
  std::printf("[%s] teleported: back at frame %d after the jump, %.2f mm, %d relocalizations\n",
              DescriptorTypeName(GetParam()), back_at, 1e3 * error,
              rig->tracker().num_relocalizations());
  ASSERT_GE(back_at, 0);
  EXPECT_LT(error, 0.02);
}

TEST_P(RelocalizationTest, UnmappedPlacesStayLostAndLeaveTheMapAlone) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  uint64_t index = kMapFrames;
  EXPECT_FALSE(rig->Step(rig->ClutterFrame(index++)));
  const MapSnapshot before = MapSnapshot::Of(rig->map());
  const size_t database_size = rig->database().size();
  // Another world: structured points with descriptors this map has never seen.
  WorldOptions elsewhere;
  elsewhere.type = GetParam();
  elsewhere.seed = 99;
  const SyntheticWorld other(elsewhere);
  for (int k = 0; k < 3; ++k) {
    EXPECT_FALSE(rig->Step(other.RgbdFrame(index, MotionPose(10 * k), {}, 7000 + index)));
    ++index;
    EXPECT_FALSE(rig->Step(rig->ClutterFrame(index++)));
    EXPECT_EQ(rig->tracker().state(), TrackingState::kLost);
  }
  EXPECT_EQ(rig->tracker().num_relocalizations(), 0);
  EXPECT_TRUE(MapSnapshot::Of(rig->map()) == before);
  EXPECT_EQ(rig->database().size(), database_size);
  EXPECT_EQ(rig->mapper().KeyFramesInQueue(), 0u);
}

TEST_P(RelocalizationTest, RelocalizeIsDeterministicAndReportsTheCandidate) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  const TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, GetParam());
  RelocalizationResult results[2];
  Rigid3d poses[2];
  for (int run = 0; run < 2; ++run) {
    Frame frame = rig->MakeFrame(100, MotionPose(30));
    const Timer timer;
    results[run] = Relocalize(options.relocalization, options.thresholds, options.pose,
                              rig->vocabulary(), rig->database(), rig->map(), &frame);
    ASSERT_TRUE(results[run].ok);
    poses[run] = frame.cam_from_world();
    std::printf("[%s] Relocalize: %.1f ms, %d candidates, %d inliers\n",
                DescriptorTypeName(GetParam()), timer.ElapsedMs(), results[run].candidates,
                results[run].inliers);
    int associated = 0;
    for (int i = 0; i < frame.size(); ++i) associated += frame.map_point(i) != nullptr ? 1 : 0;
    EXPECT_EQ(associated, results[run].inliers);
  }
  EXPECT_GE(results[0].inliers, options.relocalization.min_inliers);
  EXPECT_GE(results[0].candidates, 1);
  ASSERT_NE(results[0].keyframe, nullptr);
  EXPECT_EQ(results[0].keyframe, results[1].keyframe);
  EXPECT_EQ(results[0].inliers, results[1].inliers);
  EXPECT_EQ(poses[0].translation, poses[1].translation);
  EXPECT_LT(PositionError(poses[0], MotionPose(30)), 0.02);
}

TEST_P(RelocalizationTest, LocalizationModeTracksWithoutChangingTheMap) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  rig->mapper().RequestStop();
  ASSERT_TRUE(rig->mapper().IsStopped());
  rig->tracker().SetLocalizationMode(true);
  EXPECT_TRUE(rig->tracker().localization_mode());
  const size_t keyframes = rig->map().NumKeyFrames();
  const size_t points = rig->map().NumMapPoints();
  const size_t database_size = rig->database().size();
  std::vector<Eigen::Vector3d> positions;
  for (const auto& point : rig->map().MapPoints()) positions.push_back(point->position());

  // Back along the mapped motion, then a lost frame and a relocalization, then on to the end.
  uint64_t index = kMapFrames;
  double max_error = 0.0;
  int tracked = 0;
  for (int k = kMapFrames - 1; k >= 20; k -= 2) {
    const std::optional<Rigid3d> pose = rig->Step(rig->MakeFrame(index++, MotionPose(k)));
    if (!pose) continue;
    ++tracked;
    max_error = std::max(max_error, PositionError(*pose, MotionPose(k)));
  }
  EXPECT_FALSE(rig->Step(rig->ClutterFrame(index++)));
  const std::optional<Rigid3d> relocalized = rig->Step(rig->MakeFrame(index++, MotionPose(40)));
  ASSERT_TRUE(relocalized.has_value());
  EXPECT_TRUE(rig->tracker().relocalized());
  max_error = std::max(max_error, PositionError(*relocalized, MotionPose(40)));
  std::printf("[%s] localization mode: %d / 13 frames tracked, max error %.2f mm\n",
              DescriptorTypeName(GetParam()), tracked, 1e3 * max_error);
  EXPECT_EQ(tracked, 13);
  EXPECT_LT(max_error, 0.02);
  EXPECT_EQ(rig->map().NumKeyFrames(), keyframes);
  EXPECT_EQ(rig->map().NumMapPoints(), points);
  EXPECT_EQ(rig->database().size(), database_size);
  EXPECT_EQ(rig->mapper().KeyFramesInQueue(), 0u);
  std::vector<Eigen::Vector3d> after;
  for (const auto& point : rig->map().MapPoints()) after.push_back(point->position());
  EXPECT_TRUE(after == positions);

  // Mapping again: keyframes are inserted as the camera leaves the mapped part.
  rig->tracker().SetLocalizationMode(false);
  rig->mapper().Release();
  // (The map's last keyframe may be frame 44's: go 25 frames beyond it.)
  for (int k = 41; k < 70; ++k) {
    ASSERT_TRUE(rig->Step(rig->MakeFrame(index++, MotionPose(k)))) << k;
  }
  EXPECT_GT(rig->map().NumKeyFrames(), keyframes);
}

// Localization mode beyond the map: sideways to x = 6.5 m (the map ends near x = 1.5 m), where
// few map points are seen and the temporary visual-odometry points carry the tracking (ORB-SLAM2
// mbVO), then a jump back into the mapped part: relocalized, the map still unchanged.
TEST_P(RelocalizationTest, LocalizationModeBeyondTheMapUsesVisualOdometry) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  rig->mapper().RequestStop();
  rig->tracker().SetLocalizationMode(true);
  const size_t keyframes = rig->map().NumKeyFrames();
  const size_t points = rig->map().NumMapPoints();
  uint64_t index = kMapFrames;
  const Rigid3d last = MotionPose(kMapFrames - 1);
  const Eigen::Vector3d start = Center(last);
  int tracked = 0, steps = 0, visual_odometry = 0;
  double max_error = 0.0;
  for (double x = start.x() + 0.1; x <= 6.5; x += 0.1, ++steps) {
    // The last mapped orientation, moved sideways.
    const Rigid3d truth =
        Rigid3d(last.Inverse().rotation, Eigen::Vector3d(x, start.y(), start.z())).Inverse();
    const std::optional<Rigid3d> pose = rig->Step(rig->MakeFrame(index++, truth));
    if (!pose) continue;
    ++tracked;
    visual_odometry += rig->tracker().visual_odometry() ? 1 : 0;
    max_error = std::max(max_error, PositionError(*pose, truth));
  }
  const std::optional<Rigid3d> back = rig->Step(rig->MakeFrame(index++, MotionPose(20)));
  std::printf(
      "[%s] localization mode beyond the map: %d / %d tracked (%d on visual odometry), max error "
      "%.1f mm; back: %s\n",
      DescriptorTypeName(GetParam()), tracked, steps, visual_odometry, 1e3 * max_error,
      back ? "relocalized" : "lost");
  EXPECT_EQ(tracked, steps);
  EXPECT_GE(visual_odometry, 3);
  EXPECT_LT(max_error, 0.1);
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(rig->tracker().relocalized());
  EXPECT_FALSE(rig->tracker().visual_odometry());
  EXPECT_LT(PositionError(*back, MotionPose(20)), 0.02);
  EXPECT_EQ(rig->map().NumKeyFrames(), keyframes);
  EXPECT_EQ(rig->map().NumMapPoints(), points);
}

INSTANTIATE_TEST_SUITE_P(Descriptors, RelocalizationTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

// EPnP RANSAC on exact correspondences with 40% gross outliers.
TEST(PnpRansacTest, RecoversThePoseAndTheInliers) {
  const Camera camera = TestCamera();
  const Rigid3d truth = CameraPose(Eigen::Vector3d(0.3, -0.1, 0.2), 12.0, -4.0);
  Random random(3);
  std::vector<tracking::PnpCorrespondence> correspondences;
  std::vector<bool> expected;
  for (int i = 0; i < 100; ++i) {
    tracking::PnpCorrespondence c;
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another scene).
    const double z = random.Uniform(2, 6), y = random.Uniform(-1.5, 1.5), x = random.Uniform(-2, 2);
    const Eigen::Vector3d in_cam(x, y, z);
    c.point_in_world = truth.Inverse() * in_cam;
    c.pixel = camera.Project(in_cam);
    const bool outlier = i % 5 < 2;
    if (outlier) {
      const double v = random.Uniform(0, 480), u = random.Uniform(0, 640);
      c.pixel = Eigen::Vector2d(u, v);
    }
    c.sigma2 = 1.0;
    correspondences.push_back(c);
    expected.push_back(!outlier);
  }
  tracking::PnpRansacOptions options;
  Random sampler(1);
  const tracking::PnpRansacResult result =
      tracking::EpnpRansac(correspondences, camera, options, &sampler);
  ASSERT_TRUE(result.ok);
  EXPECT_EQ(result.num_inliers, 60);
  EXPECT_EQ(result.inliers, expected);
  EXPECT_LT((result.cam_from_world.translation - truth.translation).norm(), 1e-6);
  EXPECT_LT(RotationAngle(result.cam_from_world.rotation * truth.rotation.conjugate()), 1e-6);
  EXPECT_LE(result.iterations, options.max_iterations);

  // More outliers than min_inlier_ratio allows: no pose.
  for (int i = 0; i < 100; i += 5) correspondences[i + 2].pixel = Eigen::Vector2d(1, 1);
  for (int i = 0; i < 100; i += 5) correspondences[i + 3].pixel = Eigen::Vector2d(600, 2);
  Random sampler2(1);
  EXPECT_FALSE(tracking::EpnpRansac(correspondences, camera, options, &sampler2).ok);
}

// A sparse map, as fast rotation leaves on real footage: every keyframe keeps only every 8th of
// its point matches (a different 8th per keyframe). With an acceptance threshold above what any
// single keyframe's points can give, only the searches over the candidate's covisible keyframes
// (covisible_keyframes) reach it, and the pose they verify is the true one.
TEST_P(RelocalizationTest, ProjectionSearchesUseTheCandidatesCovisibles) {
  std::unique_ptr<TrackingRig> rig = MappedRig(GetParam());
  TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, GetParam());
  int most_points = 0;
  for (const auto& keyframe : rig->map().KeyFrames()) {
    for (int i = 0; i < keyframe->size(); ++i) {
      if ((i + static_cast<int>(keyframe->id())) % 8 != 0) keyframe->EraseMapPointMatch(i);
    }
    most_points = std::max(most_points, keyframe->TrackedMapPoints(1));
  }
  options.relocalization.min_inliers = most_points + 10;
  RelocalizationResult results[2];
  Rigid3d poses[2];
  const int covisibles[2] = {0, 10};
  for (int run = 0; run < 2; ++run) {
    options.relocalization.covisible_keyframes = covisibles[run];
    Frame frame = rig->MakeFrame(100, MotionPose(30));
    results[run] = Relocalize(options.relocalization, options.thresholds, options.pose,
                              rig->vocabulary(), rig->database(), rig->map(), &frame);
    poses[run] = frame.cam_from_world();
    std::printf("[%s] covisible_keyframes %d: ok %d, %d inliers (need %d)\n",
                DescriptorTypeName(GetParam()), covisibles[run], results[run].ok ? 1 : 0,
                results[run].inliers, options.relocalization.min_inliers);
  }
  EXPECT_FALSE(results[0].ok) << "one keyframe's points cannot reach the threshold";
  ASSERT_TRUE(results[1].ok);
  EXPECT_GE(results[1].inliers, options.relocalization.min_inliers);
  EXPECT_LT(PositionError(poses[1], MotionPose(30)), 0.02);
  EXPECT_LT(RotationErrorDeg(poses[1], MotionPose(30)), 0.5);
}

TEST(RelocalizationOptionsTest, ChecksFields) {
  RelocalizationOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.min_inliers = 5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("min_inliers"), std::string::npos);
  options = RelocalizationOptions();
  options.ransac_probability = 1.0;
  EXPECT_FALSE(options.Check(&why));
  options = RelocalizationOptions();
  options.covisible_keyframes = -1;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("covisible_keyframes"), std::string::npos);
  TrackerOptions tracker;
  tracker.relocalization.search_radius = 0.0;
  EXPECT_FALSE(tracker.Check(&why));
  EXPECT_NE(why.find("relocalization"), std::string::npos);
}

}  // namespace
}  // namespace dfslam::tracking_testing
