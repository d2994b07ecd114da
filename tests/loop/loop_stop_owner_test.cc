// A loop correction and its global BA while another owner (the localization mode) holds a stop
// of local mapping: they stop and release it for themselves only, so local mapping stays stopped
// until that owner releases it (before per-owner stops, the correction's Release, or the global
// BA's at its end, resumed local mapping in localization mode).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "dfslam/loop/loop_closing.h"
#include "dfslam/mapping/local_mapping.h"
#include "loop/loop_test_scene.h"

namespace dfslam {
namespace {

using loop_testing::LoopScene;
using Owner = LocalMapper::StopOwner;

LoopClosingOptions Options() {
  LoopClosingOptions options;
  options.sensor = SensorType::kStereo;
  options.thresholds = {DescriptorType::kOrb, 50.0, 100.0};
  return options;
}

template <class Predicate>
bool WaitFor(Predicate&& predicate, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::unique_ptr<LocalMapper> MakeMapper(LoopScene* scene) {
  LocalMappingOptions mapping;
  mapping.sensor = SensorType::kStereo;
  mapping.thresholds = Options().thresholds;
  return std::make_unique<LocalMapper>(scene->map(), &scene->vocabulary(), scene->database(),
                                       mapping);
}

TEST(LoopStopOwners, ThreadedGlobalBAKeepsLocalizationModeStop) {
  LoopScene scene;
  for (int k = 0; k < scene.options().num_keyframes; ++k) scene.AddNextKeyFrame();
  std::unique_ptr<LocalMapper> mapper = MakeMapper(&scene);
  LoopCloser closer(scene.map(), scene.database(), &scene.vocabulary(), mapper.get(), Options());
  std::thread mapping_thread([&] { mapper->Run(); });
  std::thread loop_thread([&] { closer.Run(); });
  mapper->RequestStop(Owner::kLocalizationMode);  // as System::ActivateLocalizationMode
  ASSERT_TRUE(WaitFor([&] { return mapper->IsStopped(); }, 5.0));
  for (const auto& kf : scene.keyframes()) closer.InsertKeyFrame(kf);
  const bool closed = WaitFor(
      [&] {
        const LoopCloser::Stats s = closer.stats();
        return s.loops_closed >= 1 && s.global_ba_completed + s.global_ba_aborted >= 1 &&
               closer.KeyFramesInQueue() == 0;
      },
      60.0);
  EXPECT_TRUE(closed) << "loop not closed / global BA not finished";
  EXPECT_EQ(closer.stats().global_ba_completed, 1);
  EXPECT_TRUE(mapper->IsStopped()) << "the loop closer's Release resumed local mapping";
  EXPECT_TRUE(mapper->StopRequestedBy(Owner::kLocalizationMode));
  EXPECT_FALSE(mapper->StopRequestedBy(Owner::kLoopCorrection));
  EXPECT_FALSE(mapper->StopRequestedBy(Owner::kGlobalBA));
  mapper->Release(Owner::kLocalizationMode);  // as DeactivateLocalizationMode
  EXPECT_FALSE(mapper->IsStopped());
  closer.RequestFinish();
  mapper->RequestFinish();
  loop_thread.join();
  mapping_thread.join();
}

TEST(LoopStopOwners, InlineCorrectionKeepsLocalizationModeStop) {
  LoopScene scene;
  for (int k = 0; k < scene.options().num_keyframes; ++k) scene.AddNextKeyFrame();
  std::unique_ptr<LocalMapper> mapper = MakeMapper(&scene);
  LoopCloser closer(scene.map(), scene.database(), &scene.vocabulary(), mapper.get(), Options());
  mapper->RequestStop(Owner::kLocalizationMode);
  ASSERT_TRUE(mapper->IsStopped());
  for (const auto& kf : scene.keyframes()) closer.InsertKeyFrame(kf);
  closer.ProcessQueue();
  EXPECT_EQ(closer.stats().loops_closed, 1);
  EXPECT_EQ(closer.stats().global_ba_completed, 1);
  EXPECT_TRUE(mapper->IsStopped());
  mapper->Release(Owner::kLocalizationMode);
  EXPECT_FALSE(mapper->IsStopped());
}

}  // namespace
}  // namespace dfslam
