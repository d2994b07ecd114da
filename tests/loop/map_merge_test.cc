// MergeMapOfLoop (issue 15, multi-map store): a map is moved into another's frame by the Sim3 of
// a verified loop, keyframes rescaled to rigid poses, points mapped, ids relabelled; keypoint
// projections (the observations) are unchanged by the move.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "map/map_test_support.h"

namespace dfslam {
namespace {

using map_testing::MakeKeyFrame;

Rigid3d Pose(double yaw, const Eigen::Vector3d& t) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())), t);
}

Eigen::Vector2d Normalised(const Rigid3d& cam_from_world, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = cam_from_world * p;
  return c.head<2>() / c.z();
}

struct TwoMaps {
  Map map;
  std::shared_ptr<KeyFrame> a, b1, b2;
  std::vector<std::shared_ptr<MapPoint>> points;  // observed by b1 and b2
};

void Build(TwoMaps* m) {
  m->a = MakeKeyFrame(m->map, 30, 1, Pose(0.1, {0.2, 0.0, 0.1}));
  m->map.AddKeyFrameOrigin(m->a);
  m->map.StartNewMap();
  m->b1 = MakeKeyFrame(m->map, 30, 2, Pose(0.0, {0.0, 0.0, 0.0}));
  m->b2 = MakeKeyFrame(m->map, 30, 3, Pose(-0.2, {0.3, 0.05, -0.1}));
  m->map.AddKeyFrameOrigin(m->b1);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d p(-1.0 + 0.2 * i, 0.1 * (i % 3), 4.0 + 0.1 * i);
    auto point = m->map.NewMapPoint(p, m->b1);
    Associate(m->b1, i, point);
    Associate(m->b2, i, point);
    m->map.AddMapPoint(point);
    m->points.push_back(point);
  }
}

TEST(MergeMapOfLoop, MovesTheCurrentMapByTheLoopSim3) {
  TwoMaps m;
  Build(&m);
  // world_a_from_world_b, the transform the merge must apply.
  const Sim3d w(2.0, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                Eigen::Vector3d(1.0, -2.0, 0.5));
  LoopMatch match;
  match.loop_keyframe = m.a;
  match.current_from_world = Sim3d(m.b2->cam_from_world()) * w.Inverse();
  std::vector<Eigen::Vector3d> before;
  std::vector<Eigen::Vector2d> seen_b1, seen_b2;
  for (const auto& p : m.points) {
    before.push_back(p->position());
    seen_b1.push_back(Normalised(m.b1->cam_from_world(), p->position()));
    seen_b2.push_back(Normalised(m.b2->cam_from_world(), p->position()));
  }
  const Eigen::Vector3d b1_centre = m.b1->CameraCenter();
  const Rigid3d a_pose = m.a->cam_from_world();

  EXPECT_EQ(MergeMapOfLoop(m.b2, match, &m.map), 2);

  EXPECT_EQ(m.b1->map_id(), 0);
  EXPECT_EQ(m.b2->map_id(), 0);
  EXPECT_EQ(m.map.active_map_id(), 0);
  EXPECT_EQ(m.map.num_merges(), 1);
  EXPECT_DOUBLE_EQ(m.b1->map_scale(), 2.0);
  EXPECT_DOUBLE_EQ(m.a->map_scale(), 1.0);
  EXPECT_TRUE((m.a->cam_from_world().translation - a_pose.translation).norm() < 1e-12);
  EXPECT_LT((m.b1->CameraCenter() - w * b1_centre).norm(), 1e-9);
  for (size_t i = 0; i < m.points.size(); ++i) {
    EXPECT_LT((m.points[i]->position() - w * before[i]).norm(), 1e-9);
    EXPECT_LT((Normalised(m.b1->cam_from_world(), m.points[i]->position()) - seen_b1[i]).norm(),
              1e-9);
    EXPECT_LT((Normalised(m.b2->cam_from_world(), m.points[i]->position()) - seen_b2[i]).norm(),
              1e-9);
  }
  // The current keyframe is now at the loop's corrected pose (rotation and centre).
  const Sim3d corrected = match.current_from_world;
  EXPECT_LT(m.b2->cam_from_world().rotation.angularDistance(corrected.rotation), 1e-9);
  EXPECT_LT((m.b2->CameraCenter() - corrected.Inverse().translation).norm(), 1e-9);
  ASSERT_EQ(m.map.KeyFrameOrigins().size(), 1u);
  EXPECT_EQ(m.map.KeyFrameOrigins()[0]->id(), m.a->id());
}

TEST(MergeMapOfLoop, SameMapDoesNothing) {
  TwoMaps m;
  Build(&m);
  LoopMatch match;
  match.loop_keyframe = m.b1;
  match.current_from_world = Sim3d(m.b2->cam_from_world());
  const Eigen::Vector3d before = m.points[0]->position();
  EXPECT_EQ(MergeMapOfLoop(m.b2, match, &m.map), 0);
  EXPECT_EQ(m.map.num_merges(), 0);
  EXPECT_EQ(m.b2->map_id(), 1);
  EXPECT_EQ(m.points[0]->position(), before);
}

}  // namespace
}  // namespace dfslam
