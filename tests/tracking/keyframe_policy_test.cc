// ORB-SLAM2's NeedNewKeyFrame conditions, one at a time, and CreateNewKeyFrame's new points.
#include "tracking/keyframe_policy.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "dfslam/map/map_point.h"
#include "tracking/tracking_rig.h"

namespace dfslam::tracking_testing {
namespace {

using tracking::DecideKeyFrame;
using tracking::KeyFrameDecision;
using tracking::KeyFrameInputs;

// RGB-D, mapper idle, 10 frames after the last keyframe, 5 keyframes, half the reference's
// points tracked, enough close points tracked.
KeyFrameInputs Base() {
  KeyFrameInputs in;
  in.sensor = SensorType::kRgbd;
  in.max_frames = 30;
  in.frame_index = 110;
  in.last_keyframe_index = 100;
  in.keyframes_in_map = 5;
  in.tracked_inliers = 200;
  in.reference_tracked = 400;
  in.tracked_close = 150;
  in.untracked_close = 20;
  in.mapping_accepts = true;
  in.mapping_queue = 0;
  return in;
}

bool Insert(const KeyFrameInputs& in) { return DecideKeyFrame({}, in).insert; }

TEST(KeyFramePolicyTest, IdleMapperInsertsWhenTrackingFallsBelowTheReferenceRatio) {
  KeyFrameInputs in = Base();
  EXPECT_TRUE(Insert(in));   // c1b and c2: 200 < 0.75 * 400
  in.tracked_inliers = 300;  // not below 0.75 * 400
  EXPECT_FALSE(Insert(in));
  in.tracked_inliers = 299;
  EXPECT_TRUE(Insert(in));
}

TEST(KeyFramePolicyTest, CloseDepthPointsForceAKeyFrame) {
  KeyFrameInputs in = Base();
  in.tracked_inliers = 390;
  EXPECT_FALSE(Insert(in));
  in.tracked_close = 99;    // < 100 tracked close ...
  in.untracked_close = 71;  // ... and > 70 untracked close: bNeedToInsertClose
  EXPECT_TRUE(Insert(in));
  in.untracked_close = 70;
  EXPECT_FALSE(Insert(in));
  in.sensor = SensorType::kMonocular;  // never for monocular
  in.tracked_close = 0;
  in.untracked_close = 500;
  in.tracked_inliers = 380;  // not below 0.9 * 400
  EXPECT_FALSE(Insert(in));
}

TEST(KeyFramePolicyTest, MonocularAndSingleKeyFrameRatios) {
  KeyFrameInputs in = Base();
  in.sensor = SensorType::kMonocular;
  in.tracked_inliers = 359;  // < 0.9 * 400
  EXPECT_TRUE(Insert(in));
  in.tracked_inliers = 360;
  EXPECT_FALSE(Insert(in));
  in = Base();
  in.keyframes_in_map = 1;  // ratio 0.4
  in.tracked_inliers = 200;
  EXPECT_FALSE(Insert(in));
  in.tracked_inliers = 159;
  EXPECT_TRUE(Insert(in));
}

TEST(KeyFramePolicyTest, TooFewInliersNeverMakeAKeyFrame) {
  KeyFrameInputs in = Base();
  in.tracked_inliers = 15;  // c2 needs more than 15
  EXPECT_FALSE(Insert(in));
  in.tracked_inliers = 16;
  EXPECT_TRUE(Insert(in));
}

TEST(KeyFramePolicyTest, BusyMapper) {
  KeyFrameInputs in = Base();
  in.mapping_accepts = false;
  // c1a (30 frames) and c1c (weak) both false: nothing, not even an interrupt.
  KeyFrameDecision d = DecideKeyFrame({}, in);
  EXPECT_FALSE(d.insert);
  EXPECT_FALSE(d.interrupt_ba);
  // Weak tracking (c1c: < 0.25 * 400) on RGB-D: interrupt BA, insert while the queue is short.
  in.tracked_inliers = 99;
  in.mapping_queue = 2;
  d = DecideKeyFrame({}, in);
  EXPECT_TRUE(d.insert);
  EXPECT_TRUE(d.interrupt_ba);
  in.mapping_queue = 3;
  d = DecideKeyFrame({}, in);
  EXPECT_FALSE(d.insert);
  EXPECT_TRUE(d.interrupt_ba);
  // c1a: max_frames since the last keyframe; monocular only interrupts.
  in = Base();
  in.mapping_accepts = false;
  in.sensor = SensorType::kMonocular;
  in.frame_index = in.last_keyframe_index + 30;
  d = DecideKeyFrame({}, in);
  EXPECT_FALSE(d.insert);
  EXPECT_TRUE(d.interrupt_ba);
  in.frame_index -= 1;
  EXPECT_FALSE(DecideKeyFrame({}, in).interrupt_ba);
}

// `due`: the keyframe would be made by an idle mapper; due && !insert is what the run summary
// counts as refused (mapper busy) and what makes the next frame wait (busyMapperWaitMs).
TEST(KeyFramePolicyTest, DueCountsKeyFramesRefusedByABusyMapper) {
  KeyFrameInputs in = Base();
  in.sensor = SensorType::kMonocular;
  in.tracked_inliers = 359;  // c2: < 0.9 * 400
  KeyFrameDecision d = DecideKeyFrame({}, in);
  EXPECT_TRUE(d.due);
  EXPECT_TRUE(d.insert);
  in.mapping_accepts = false;  // busy, 10 of 30 frames: c1b fails, no c1a: refused silently
  d = DecideKeyFrame({}, in);
  EXPECT_TRUE(d.due);
  EXPECT_FALSE(d.insert);
  EXPECT_FALSE(d.interrupt_ba);  // ORB-SLAM2 interrupts only when c1a / c1c hold
  in.tracked_inliers = 360;      // c2 fails: not due
  EXPECT_FALSE(DecideKeyFrame({}, in).due);
  in.tracked_inliers = 359;
  KeyFramePolicyOptions options;
  options.min_frames = 20;  // min_frames not passed, no c1a: not due even with an idle mapper
  in.mapping_accepts = true;
  EXPECT_FALSE(DecideKeyFrame(options, in).due);
  in.mapping_stopped = true;  // stopped (loop correction): never due
  EXPECT_FALSE(DecideKeyFrame({}, in).due);
  // RGB-D, busy with a short queue and weak tracking: due and inserted.
  in = Base();
  in.mapping_accepts = false;
  in.tracked_inliers = 99;
  in.mapping_queue = 2;
  d = DecideKeyFrame({}, in);
  EXPECT_TRUE(d.due && d.insert);
}

TEST(KeyFramePolicyTest, WaitForIdleMapperWaitsOnlyWhenAskedAndARunningMapperIsBusy) {
  Map map;
  LocalMapper mapper(&map, nullptr, nullptr, LocalMappingOptions());
  KeyFramePolicyOptions options;
  EXPECT_EQ(tracking::WaitForIdleMapper(options, mapper), 0.0);  // default 0: ORB-SLAM2
  options.busy_mapper_wait_ms = 500.0;
  // No Run() (deterministic mode): returns at once.
  EXPECT_LT(tracking::WaitForIdleMapper(options, mapper), 0.1);
  std::string why;
  options.busy_mapper_wait_ms = -1.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("busy_mapper_wait_ms"), std::string::npos) << why;
}

TEST(KeyFramePolicyTest, StoppedMapperAndRecentRelocalization) {
  KeyFrameInputs in = Base();
  in.mapping_stopped = true;
  EXPECT_FALSE(Insert(in));
  in = Base();
  in.last_relocalization_index = 100;
  in.keyframes_in_map = 31;  // more keyframes than max_frames: wait max_frames frames
  EXPECT_FALSE(Insert(in));
  in.frame_index = 130;
  EXPECT_TRUE(Insert(in));
  in.frame_index = 110;
  in.keyframes_in_map = 30;
  EXPECT_TRUE(Insert(in));
}

TEST(KeyFramePolicyTest, MinObservationsOfReferencePoints) {
  EXPECT_EQ(tracking::ReferenceMinObservations(1), 2);
  EXPECT_EQ(tracking::ReferenceMinObservations(2), 2);
  EXPECT_EQ(tracking::ReferenceMinObservations(3), 3);
}

TEST(KeyFramePolicyTest, CountClosePoints) {
  WorldOptions world;
  const SyntheticWorld w(world);
  Frame frame = w.RgbdFrame(0, Rigid3d(), {}, 1);
  int tracked = 0, untracked = 0;
  tracking::CountClosePoints(frame, 3.0, &tracked, &untracked);
  int close = 0;
  for (int i = 0; i < frame.size(); ++i) {
    close += frame.features().HasDepth(i) && frame.features().depth(i) < 3.0 ? 1 : 0;
  }
  EXPECT_EQ(tracked, 0);
  EXPECT_EQ(untracked, close);
  EXPECT_GT(close, 100);
}

// Stereo / RGB-D ratio tests compare the inliers with >= nMinObs observations against the
// reference count (ratio_counts_confirmed, default); ORB-SLAM2 compares every inlier. Case from
// rendered tum_loop: right after a keyframe, 500 inliers of which ~100 are confirmed, reference
// ~100: ORB-SLAM2's c2 stays false until fewer than 100 close points are tracked.
TEST(KeyFramePolicyTest, RatioTestsCountConfirmedInliersForDepthSensors) {
  KeyFrameInputs in = Base();
  in.tracked_inliers = 500;  // not below 0.75 * 400
  in.tracked_confirmed = 299;
  EXPECT_TRUE(Insert(in));  // c1b and c2: 299 < 300
  KeyFramePolicyOptions orbslam2;
  orbslam2.ratio_counts_confirmed = false;
  EXPECT_FALSE(DecideKeyFrame(orbslam2, in).insert);
  in.tracked_confirmed = 300;
  EXPECT_FALSE(Insert(in));
  in.tracked_confirmed = -1;  // not counted: every inlier, as ORB-SLAM2
  EXPECT_FALSE(Insert(in));
  // c1c (weak tracking) with a busy mapper, 10 frames after the last keyframe.
  in.mapping_accepts = false;
  in.tracked_confirmed = 99;  // < 0.25 * 400
  KeyFrameDecision d = DecideKeyFrame({}, in);
  EXPECT_TRUE(d.insert);
  EXPECT_TRUE(d.interrupt_ba);
  in.tracked_confirmed = 100;
  EXPECT_FALSE(DecideKeyFrame({}, in).insert);
  // c2 still needs more than 15 inliers of any kind.
  in.mapping_accepts = true;
  in.tracked_inliers = 15;
  in.tracked_confirmed = 10;
  EXPECT_FALSE(Insert(in));
  // Monocular ignores the confirmed count (0.9 ratio on every inlier).
  in = Base();
  in.sensor = SensorType::kMonocular;
  in.tracked_inliers = 380;
  in.tracked_confirmed = 10;
  EXPECT_FALSE(Insert(in));
}

// A fresh RGB-D keyframe's own points have 2 observations (one stereo observation): confirmed
// at nMinObs 2, not at 3; an outlier-flagged association never counts.
TEST(KeyFramePolicyTest, CountConfirmedInliers) {
  WorldOptions world;
  const SyntheticWorld w(world);
  const std::unique_ptr<Vocabulary> vocabulary = w.TrainVocabulary();
  Map map;
  Frame frame = w.RgbdFrame(0, Rigid3d(), {}, 1);
  frame.SetPose(Rigid3d());
  TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, DescriptorType::kOrb);
  options.close_point_depth = 3.2;
  int created = 0;
  ASSERT_NE(tracking::CreateKeyFrame(options, *vocabulary, &map, &frame, &created), nullptr);
  ASSERT_GT(created, 100);
  EXPECT_EQ(tracking::CountConfirmedInliers(frame, 2), created);
  EXPECT_EQ(tracking::CountConfirmedInliers(frame, 3), 0);
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.map_point(i) == nullptr) continue;
    frame.SetOutlier(i, true);
    break;
  }
  EXPECT_EQ(tracking::CountConfirmedInliers(frame, 2), created - 1);
}

// New keyframe of an RGB-D frame without associations: points for every keypoint closer than
// close_point_depth plus one (ORB-SLAM2 creates before it tests), at least 101; all in the map,
// observed by the keyframe, which is not yet in the map.
TEST(KeyFramePolicyTest, StereoKeyFrameCreatesTheClosestPoints) {
  WorldOptions world;
  const SyntheticWorld w(world);
  const std::unique_ptr<Vocabulary> vocabulary = w.TrainVocabulary();
  for (const double close_depth : {1.6, 3.2}) {
    Map map;
    Frame frame = w.RgbdFrame(0, Rigid3d(), {}, 1);
    frame.SetPose(Rigid3d());
    std::vector<double> depths;
    for (int i = 0; i < frame.size(); ++i) {
      if (frame.features().HasDepth(i)) depths.push_back(frame.features().depth(i));
    }
    std::sort(depths.begin(), depths.end());
    const int close = static_cast<int>(std::lower_bound(depths.begin(), depths.end(), close_depth) -
                                       depths.begin());
    TrackerOptions options = RigTrackerOptions(SensorType::kRgbd, DescriptorType::kOrb);
    options.close_point_depth = close_depth;
    int created = 0;
    const std::shared_ptr<KeyFrame> keyframe =
        tracking::CreateKeyFrame(options, *vocabulary, &map, &frame, &created);
    ASSERT_NE(keyframe, nullptr);
    EXPECT_EQ(created, std::min<int>(std::max(close, 100) + 1, depths.size())) << close_depth;
    EXPECT_EQ(static_cast<int>(map.NumMapPoints()), created);
    EXPECT_EQ(map.NumKeyFrames(), 0u);
    EXPECT_TRUE(keyframe->HasBow());
    EXPECT_EQ(keyframe->TrackedMapPoints(1), created);
    for (int i = 0; i < frame.size(); ++i) {
      if (frame.features().HasDepth(i) && frame.features().depth(i) < close_depth) {
        ASSERT_NE(frame.map_point(i), nullptr);
        EXPECT_EQ(keyframe->GetMapPoint(i), frame.map_point(i));
        EXPECT_EQ(frame.map_point(i)->IndexInKeyFrame(keyframe->id()), i);
      }
    }
  }
}

// Along a motion the policy makes keyframes; a static camera makes none.
TEST(KeyFramePolicyTest, KeyFramesFollowMotion) {
  WorldOptions world;
  TrackingRig rig(world, SensorType::kRgbd);
  for (int k = 0; k < 40; ++k) ASSERT_TRUE(rig.Step(rig.MakeFrame(k, Rigid3d())));
  EXPECT_EQ(rig.map().NumKeyFrames(), 1u);
  for (int k = 40; k < 100; ++k) {
    const double t = (k - 40) / 59.0;
    ASSERT_TRUE(rig.Step(rig.MakeFrame(k, CameraPose(Eigen::Vector3d(2.0 * t, 0, 0), 10.0 * t))));
  }
  const std::vector<std::shared_ptr<KeyFrame>> keyframes = rig.map().KeyFrames();
  EXPECT_GE(keyframes.size(), 4u);
  for (size_t i = 1; i < keyframes.size(); ++i) EXPECT_GE(keyframes[i]->frame_index(), 41u);
}

}  // namespace
}  // namespace dfslam::tracking_testing
