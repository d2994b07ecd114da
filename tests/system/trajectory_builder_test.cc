// Trajectories from frame records: relative poses follow later keyframe corrections, culled
// references are chained through their parents (ORB-SLAM2 SaveTrajectoryTUM), untracked frames
// are skipped.
#include "system/trajectory_builder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"

namespace dfslam {
namespace {

using system_internal::KeyFrameTrajectoryOf;
using system_internal::RecordCamFromWorld;
using system_internal::TrajectoryFromRecords;

Camera TestCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

Rigid3d Pose(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized())), t);
}

std::shared_ptr<KeyFrame> AddKeyFrame(Map& map, uint64_t index, const Rigid3d& cam_from_world) {
  Features features;
  features.descriptors.type = DescriptorType::kOrb;
  features.descriptors.data.create(0, kOrbDescriptorBytes, CV_8UC1);
  Frame frame =
      Frame::Monocular(index, 0.1 * static_cast<double>(index), features, TestCamera(), {1.0, 1.2});
  frame.SetPose(cam_from_world);
  std::shared_ptr<KeyFrame> keyframe = map.NewKeyFrame(frame);
  map.AddKeyFrame(keyframe);
  return keyframe;
}

void ExpectNear(const Rigid3d& a, const Rigid3d& b) {
  EXPECT_LT((a.translation - b.translation).norm(), 1e-12);
  EXPECT_LT(RotationAngle(a.rotation * b.rotation.conjugate()), 1e-12);
}

class TrajectoryBuilderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    kf0 = AddKeyFrame(map, 0, Pose(0.1, {0, 0, 1}, {0.0, 0.0, 0.0}));
    kf1 = AddKeyFrame(map, 5, Pose(0.2, {0, 1, 0}, {0.3, -0.1, 0.05}));
    kf2 = AddKeyFrame(map, 10, Pose(-0.15, {1, 1, 0}, {0.6, 0.2, -0.1}));
    kf1->ChangeParent(kf0);
    kf2->ChangeParent(kf1);
  }
  FrameRecord Record(double t, const std::shared_ptr<KeyFrame>& reference,
                     const Rigid3d& cam_from_reference) const {
    FrameRecord r;
    r.timestamp = t;
    r.reference = reference;
    r.cam_from_reference = cam_from_reference;
    r.state = TrackingState::kOk;
    return r;
  }

  Map map;
  std::shared_ptr<KeyFrame> kf0, kf1, kf2;
  const Rigid3d relative = Pose(0.05, {1, 0, 1}, {0.01, 0.02, -0.03});
};

TEST_F(TrajectoryBuilderTest, LiveReferenceComposesAndFollowsCorrections) {
  const FrameRecord record = Record(1.05, kf2, relative);
  ExpectNear(*RecordCamFromWorld(record), relative * kf2->cam_from_world());
  // A later correction of the reference moves the frame with it.
  const Rigid3d corrected = Pose(-0.1, {0, 0, 1}, {0.7, 0.1, -0.2});
  kf2->SetPose(corrected);
  ExpectNear(*RecordCamFromWorld(record), relative * corrected);
}

TEST_F(TrajectoryBuilderTest, CulledReferencesChainThroughParents) {
  const Rigid3d kf2_from_kf1 = kf2->cam_from_world() * kf1->world_from_cam();
  ASSERT_TRUE(kf2->SetBadFlag());
  map.EraseKeyFrame(kf2->id());
  // After culling, the frame follows its reference's parent (moved by a correction).
  const Rigid3d kf1_corrected = Pose(0.25, {0, 1, 0}, {0.35, -0.12, 0.04});
  kf1->SetPose(kf1_corrected);
  const FrameRecord record = Record(1.05, kf2, relative);
  ExpectNear(*RecordCamFromWorld(record), relative * kf2_from_kf1 * kf1_corrected);
  // Two culled keyframes in a row: chained to the root.
  ASSERT_TRUE(kf1->SetBadFlag());
  const Rigid3d kf1_from_kf0_now = kf1_corrected * kf0->world_from_cam();
  ExpectNear(*RecordCamFromWorld(record),
             relative * kf2_from_kf1 * kf1_from_kf0_now * kf0->cam_from_world());
}

// The Tracker moves old records off culled keyframes (ReanchorOnLiveAncestor) so that culled
// keyframes are freed: the pose must stay bit-identical through later corrections and cullings,
// and nothing but the test may hold the culled keyframe afterwards.
TEST_F(TrajectoryBuilderTest, ReanchoringKeepsThePoseExactlyAndReleasesTheCulledKeyFrame) {
  FrameRecord original = Record(1.05, kf2, relative);
  FrameRecord moved = original;
  EXPECT_FALSE(ReanchorOnLiveAncestor(&moved));  // kf2 is live: nothing to do
  ASSERT_TRUE(kf2->SetBadFlag());
  map.EraseKeyFrame(kf2->id());
  ASSERT_TRUE(ReanchorOnLiveAncestor(&moved));
  EXPECT_EQ(moved.reference, kf1);
  const auto exactly_equal = [](const Rigid3d& a, const Rigid3d& b) {
    return a.translation == b.translation && a.rotation.coeffs() == b.rotation.coeffs();
  };
  EXPECT_TRUE(exactly_equal(*RecordCamFromWorld(moved), *RecordCamFromWorld(original)));
  kf1->SetPose(Pose(0.25, {0, 1, 0}, {0.35, -0.12, 0.04}));
  EXPECT_TRUE(exactly_equal(*RecordCamFromWorld(moved), *RecordCamFromWorld(original)));
  ASSERT_TRUE(kf1->SetBadFlag());  // the new reference is culled too: moved on to the root
  ASSERT_TRUE(ReanchorOnLiveAncestor(&moved));
  EXPECT_EQ(moved.reference, kf0);
  EXPECT_TRUE(exactly_equal(*RecordCamFromWorld(moved), *RecordCamFromWorld(original)));
  // Only `original` and the test's pointer hold kf2 now: dropping them frees it.
  const std::weak_ptr<KeyFrame> culled = kf2;
  original.reference.reset();
  kf2.reset();
  EXPECT_TRUE(culled.expired());
}

TEST_F(TrajectoryBuilderTest, UntrackedRecordsAreSkipped) {
  std::vector<FrameRecord> records;
  records.push_back(Record(0.0, kf0, Rigid3d()));
  FrameRecord no_reference = Record(0.033, nullptr, Rigid3d());
  no_reference.state = TrackingState::kNotInitialized;
  records.push_back(no_reference);
  FrameRecord lost = Record(0.066, kf0, relative);
  lost.state = TrackingState::kLost;
  records.push_back(lost);
  records.push_back(Record(0.1, kf1, relative));
  EXPECT_FALSE(RecordCamFromWorld(no_reference));
  EXPECT_FALSE(RecordCamFromWorld(lost));

  const Trajectory trajectory = TrajectoryFromRecords(records);
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_EQ(trajectory[0].timestamp, 0.0);
  EXPECT_EQ(trajectory[1].timestamp, 0.1);
  ExpectNear(trajectory[0].world_from_cam, kf0->world_from_cam());
  ExpectNear(trajectory[1].world_from_cam, (relative * kf1->cam_from_world()).Inverse());
}

TEST_F(TrajectoryBuilderTest, KeyFrameTrajectorySkipsCulledKeyFrames) {
  ASSERT_TRUE(kf1->SetBadFlag());  // kf1 stays in the map, flagged bad
  const Trajectory trajectory = KeyFrameTrajectoryOf(map);
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_DOUBLE_EQ(trajectory[0].timestamp, kf0->timestamp());
  EXPECT_DOUBLE_EQ(trajectory[1].timestamp, kf2->timestamp());
  ExpectNear(trajectory[1].world_from_cam, kf2->world_from_cam());
}

}  // namespace
}  // namespace dfslam
