// Loop closing on a synthetic drifting loop (loop_test_scene.h): detection, Sim3, correction,
// global BA (stateless steps), reproducibility, and the threaded LoopCloser with a running
// LocalMapper (stop / release handshake, global BA abort, shutdown) under timeouts.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <iostream>
#include <thread>

#include "dfslam/loop/loop_closing.h"
#include "dfslam/loop/loop_steps.h"
#include "dfslam/mapping/local_mapping.h"
#include "loop/loop_test_scene.h"

namespace dfslam {
namespace {

using loop_testing::LoopScene;

LoopClosingOptions SceneOptions() {
  LoopClosingOptions options;
  options.sensor = SensorType::kStereo;
  options.thresholds = {DescriptorType::kOrb, 50.0, 100.0};
  return options;
}

struct StatelessRun {
  int detected_at = -1;
  KeyFrameId loop_keyframe = kInvalidKeyFrameId;
  LoopMatch match;
  LoopCorrectionSummary correction;
  double rmse_before = 0.0, rmse_after_graph = 0.0, rmse_after_ba = 0.0;
  std::vector<Eigen::Vector3d> centres;  // after everything
};

// Builds the scene keyframe by keyframe, running detection after each, until a loop is accepted;
// then corrects it and runs the global BA.
StatelessRun RunStateless(LoopScene* scene) {
  StatelessRun run;
  const LoopClosingOptions options = SceneOptions();
  LoopDetectionState state;
  std::optional<LoopMatch> match;
  std::shared_ptr<KeyFrame> current;
  for (int k = 0; k < scene->options().num_keyframes && !match; ++k) {
    current = scene->AddNextKeyFrame();
    const LoopDetectionResult detected = DetectLoop(current, *scene->map(), *scene->database(),
                                                    scene->vocabulary(), options, &state);
    if (detected.consistent.empty()) continue;
    match = ComputeLoopSim3(current, detected.consistent, options);
    if (match) run.detected_at = k;
  }
  if (!match) return run;
  run.loop_keyframe = match->loop_keyframe->id();
  run.match = *match;
  run.rmse_before = scene->CentreRmse();
  run.correction = CorrectLoop(current, *match, options, scene->map());
  run.rmse_after_graph = scene->CentreRmse();
  const GlobalBundleAdjustmentResult ba =
      RunGlobalBundleAdjustment(*scene->map(), GlobalBundleAdjustmentOptions(10));
  EXPECT_FALSE(ba.aborted);
  ApplyGlobalBundleAdjustment(ba, scene->map());
  run.rmse_after_ba = scene->CentreRmse();
  for (const auto& kf : scene->keyframes()) run.centres.push_back(kf->CameraCenter());
  return run;
}

TEST(LoopClosing, DetectsAndCorrectsADriftingLoop) {
  LoopScene scene;
  const StatelessRun run = RunStateless(&scene);
  ASSERT_GE(run.detected_at, 0) << "no loop detected";
  const int per_turn = scene.options().keyframes_per_turn;
  // Detected on the second pass over the start (not before: nothing to close), against one of
  // the first keyframes (within 3 keyframes = 30 degrees of the same place).
  EXPECT_GE(run.detected_at, per_turn - 4);
  const int place = run.detected_at % per_turn;
  const int loop = static_cast<int>(run.loop_keyframe);
  EXPECT_LE(std::min(std::abs(loop - place), per_turn - std::abs(loop - place)), 3);
  EXPECT_GE(run.match.sim3_inliers, 20);
  EXPECT_GE(run.match.projection_matches, 40);
  // Stereo: rigid Sim3.
  EXPECT_EQ(run.match.current_from_loop.scale, 1.0);
  EXPECT_GT(run.correction.fused_points, 50);
  EXPECT_GT(run.correction.pose_graph.num_edges, run.detected_at);

  // Drift reaches ~0.25 m at the loop (RMSE 0.16 m); measured: essential graph 0.016 m, global
  // BA 0.006 m (the images measure the true scene, so the BA converges towards it).
  EXPECT_GT(run.rmse_before, 0.1);
  EXPECT_LT(run.rmse_after_graph, run.rmse_before / 5.0);
  EXPECT_LT(run.rmse_after_ba, run.rmse_before / 10.0);
  EXPECT_LT(run.rmse_after_ba, run.rmse_after_graph);
  std::cout << "keyframe centre RMSE: before " << run.rmse_before << " m, essential graph "
            << run.rmse_after_graph << " m, global BA " << run.rmse_after_ba << " m (loop "
            << run.detected_at << " <-> " << run.loop_keyframe << ")\n";

  // The loop edge links both keyframes.
  const std::shared_ptr<KeyFrame> current = scene.keyframes()[run.detected_at];
  const auto edges = current->LoopEdges();
  ASSERT_EQ(edges.size(), 1u);
  EXPECT_EQ(edges[0]->id(), run.loop_keyframe);
}

TEST(LoopClosing, StatelessRunIsReproducible) {
  LoopScene a, b;
  const StatelessRun ra = RunStateless(&a);
  const StatelessRun rb = RunStateless(&b);
  ASSERT_GE(ra.detected_at, 0);
  EXPECT_EQ(ra.detected_at, rb.detected_at);
  EXPECT_EQ(ra.loop_keyframe, rb.loop_keyframe);
  ASSERT_EQ(ra.centres.size(), rb.centres.size());
  for (size_t k = 0; k < ra.centres.size(); ++k) EXPECT_EQ(ra.centres[k], rb.centres[k]) << k;
}

TEST(LoopClosing, NoLoopWithoutRevisit) {
  loop_testing::LoopSceneOptions options;
  options.num_keyframes = 30;  // 300 degrees: never back at the start
  LoopScene scene(options);
  const StatelessRun run = RunStateless(&scene);
  EXPECT_EQ(run.detected_at, -1);
}

// ---- Threaded -------------------------------------------------------------------------------

template <class Predicate>
bool WaitFor(Predicate&& predicate, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

struct ThreadedRig {
  LoopScene scene;
  std::unique_ptr<LocalMapper> mapper;
  std::unique_ptr<LoopCloser> closer;
  std::thread mapping_thread, loop_thread;

  explicit ThreadedRig(const loop_testing::LoopSceneOptions& scene_options = {},
                       const LoopClosingOptions& options = SceneOptions())
      : scene(scene_options) {
    for (int k = 0; k < scene.options().num_keyframes; ++k) scene.AddNextKeyFrame();
    LocalMappingOptions mapping;
    mapping.sensor = SensorType::kStereo;
    mapping.thresholds = options.thresholds;
    mapper = std::make_unique<LocalMapper>(scene.map(), &scene.vocabulary(), scene.database(),
                                           mapping);
    closer = std::make_unique<LoopCloser>(scene.map(), scene.database(), &scene.vocabulary(),
                                          mapper.get(), options);
    mapping_thread = std::thread([this] { mapper->Run(); });
    loop_thread = std::thread([this] { closer->Run(); });
  }
  ~ThreadedRig() {
    if (loop_thread.joinable() || mapping_thread.joinable()) Shutdown(10.0);
  }
  void FeedAll() {
    for (const auto& kf : scene.keyframes()) closer->InsertKeyFrame(kf);
  }
  // Finishes both threads; false if they did not end within the timeout.
  bool Shutdown(double seconds) {
    auto done = std::async(std::launch::async, [this] {
      closer->RequestFinish();
      mapper->RequestFinish();
      loop_thread.join();
      mapping_thread.join();
    });
    const bool ok = done.wait_for(std::chrono::duration<double>(seconds)) ==
                    std::future_status::ready;
    if (!ok) {
      ADD_FAILURE() << "shutdown deadlocked";
      std::terminate();  // threads still joinable: cannot continue safely
    }
    return ok;
  }
};

TEST(LoopCloserThreaded, ClosesTheLoopWithLocalMappingRunning) {
  ThreadedRig rig;
  const double before = rig.scene.CentreRmse();
  rig.FeedAll();
  ASSERT_TRUE(WaitFor([&] { return rig.closer->stats().loops_closed >= 1; }, 30.0))
      << "no loop closed";
  ASSERT_TRUE(WaitFor(
      [&] {
        const LoopCloser::Stats s = rig.closer->stats();
        return s.global_ba_completed + s.global_ba_aborted >= s.global_ba_started &&
               rig.closer->KeyFramesInQueue() == 0;
      },
      30.0));
  EXPECT_TRUE(rig.Shutdown(10.0));
  const LoopCloser::Stats s = rig.closer->stats();
  EXPECT_EQ(s.loops_closed, 1);
  EXPECT_EQ(s.global_ba_completed, 1);
  EXPECT_LT(rig.scene.CentreRmse(), before / 10.0);
}

TEST(LoopCloserThreaded, ResetAbortsARunningGlobalBA) {
  ThreadedRig rig;
  rig.closer->SetGlobalBundleAdjustmentObserver(
      [](int) { std::this_thread::sleep_for(std::chrono::milliseconds(200)); });
  rig.FeedAll();
  ASSERT_TRUE(WaitFor([&] { return rig.closer->IsRunningGlobalBA(); }, 30.0));
  auto reset = std::async(std::launch::async, [&] { rig.closer->RequestReset(); });
  ASSERT_EQ(reset.wait_for(std::chrono::seconds(5)), std::future_status::ready)
      << "RequestReset deadlocked";
  EXPECT_FALSE(rig.closer->IsRunningGlobalBA());
  EXPECT_EQ(rig.closer->KeyFramesInQueue(), 0u);
  const LoopCloser::Stats s = rig.closer->stats();
  EXPECT_EQ(s.global_ba_aborted, 1);
  EXPECT_EQ(s.global_ba_completed, 0);
  EXPECT_FALSE(rig.mapper->IsStopped());  // released after the correction
  EXPECT_TRUE(rig.Shutdown(10.0));
}

TEST(LoopCloserThreaded, ShutdownWaitsForTheGlobalBAWithoutDeadlock) {
  ThreadedRig rig;
  rig.closer->SetGlobalBundleAdjustmentObserver(
      [](int) { std::this_thread::sleep_for(std::chrono::milliseconds(20)); });
  rig.FeedAll();
  ASSERT_TRUE(WaitFor([&] { return rig.closer->IsRunningGlobalBA(); }, 30.0));
  EXPECT_TRUE(rig.Shutdown(20.0));
  EXPECT_FALSE(rig.closer->IsRunningGlobalBA());
  const LoopCloser::Stats s = rig.closer->stats();
  EXPECT_EQ(s.global_ba_completed + s.global_ba_aborted, 1);
}

TEST(LoopCloserThreaded, ASecondLoopAbortsTheFirstGlobalBA) {
  // 60 keyframes: the second pass goes on past the start, so after the first loop (about
  // keyframe 38) a second one is found 10 keyframes later while the first global BA, slowed to
  // 100 ms per iteration, still runs.
  loop_testing::LoopSceneOptions scene_options;
  scene_options.num_keyframes = 60;
  ThreadedRig rig(scene_options);
  const double before = rig.scene.CentreRmse();
  rig.closer->SetGlobalBundleAdjustmentObserver(
      [](int) { std::this_thread::sleep_for(std::chrono::milliseconds(100)); });
  rig.FeedAll();
  ASSERT_TRUE(WaitFor([&] { return rig.closer->stats().loops_closed >= 2; }, 30.0))
      << "second loop not closed";
  ASSERT_TRUE(WaitFor([&] { return !rig.closer->IsRunningGlobalBA(); }, 30.0));
  EXPECT_TRUE(rig.Shutdown(10.0));
  const LoopCloser::Stats s = rig.closer->stats();
  EXPECT_EQ(s.loops_closed, 2);
  EXPECT_EQ(s.global_ba_started, 2);
  EXPECT_EQ(s.global_ba_aborted, 1);
  EXPECT_EQ(s.global_ba_completed, 1);
  EXPECT_LT(rig.scene.CentreRmse(), before / 5.0);
}

TEST(LoopCloserDeterministic, ProcessQueueClosesInline) {
  LoopScene scene;
  for (int k = 0; k < scene.options().num_keyframes; ++k) scene.AddNextKeyFrame();
  const double before = scene.CentreRmse();
  LocalMappingOptions mapping;
  mapping.sensor = SensorType::kStereo;
  LocalMapper mapper(scene.map(), &scene.vocabulary(), scene.database(), mapping);
  LoopCloser closer(scene.map(), scene.database(), &scene.vocabulary(), &mapper, SceneOptions());
  for (const auto& kf : scene.keyframes()) closer.InsertKeyFrame(kf);
  EXPECT_EQ(closer.ProcessQueue(), scene.options().num_keyframes - 1);  // keyframe 0 skipped
  const LoopCloser::Stats s = closer.stats();
  EXPECT_EQ(s.loops_closed, 1);
  EXPECT_EQ(s.global_ba_completed, 1);
  EXPECT_FALSE(closer.IsRunningGlobalBA());
  EXPECT_FALSE(mapper.IsStopped());
  EXPECT_LT(scene.CentreRmse(), before / 10.0);
}

TEST(LoopClosingOptions, CheckRejectsBadValues) {
  LoopClosingOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.bow_ratio = 0.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("bow_ratio"), std::string::npos);
  options = LoopClosingOptions();
  options.min_projection_matches = 0;
  EXPECT_FALSE(options.Check(&why));
}

}  // namespace
}  // namespace dfslam
