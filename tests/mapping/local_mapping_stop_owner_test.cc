// LocalMapper stop requests are per owner: one owner's Release does not resume local mapping
// while another owner still holds a stop (a global BA ending during localization mode used to
// resume mapping through the single stop flag).
#include "dfslam/mapping/local_mapping.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace dfslam {
namespace {

using Owner = LocalMapper::StopOwner;
using namespace std::chrono_literals;

template <class Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds timeout = 5000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

// The sequence of the bug: localization mode stops mapping, a loop correction and its global BA
// stop and release it; mapping must stay stopped until the localization mode releases it.
void CheckOwnersAgainst(LocalMapper* mapper) {
  mapper->RequestStop(Owner::kLocalizationMode);
  ASSERT_TRUE(WaitFor([&] { return mapper->IsStopped(); }));
  mapper->RequestStop(Owner::kLoopCorrection);
  mapper->RequestStop(Owner::kLoopCorrection);  // twice = once
  EXPECT_TRUE(mapper->IsStopped());
  mapper->Release(Owner::kLoopCorrection);
  EXPECT_TRUE(mapper->IsStopped());
  EXPECT_TRUE(mapper->StopRequested());
  EXPECT_FALSE(mapper->StopRequestedBy(Owner::kLoopCorrection));
  EXPECT_TRUE(mapper->StopRequestedBy(Owner::kLocalizationMode));
  mapper->RequestStop(Owner::kGlobalBA);
  mapper->Release(Owner::kGlobalBA);
  mapper->Release(Owner::kGlobalBA);  // releasing a stop not held changes nothing
  mapper->Release();                  // nor does the default owner's
  std::this_thread::sleep_for(10ms);
  EXPECT_TRUE(mapper->IsStopped());
  EXPECT_FALSE(mapper->SetNotStop(true));  // still stopped: the tracker may not insert
  mapper->Release(Owner::kLocalizationMode);
  EXPECT_FALSE(mapper->IsStopped());
  EXPECT_FALSE(mapper->StopRequested());
  // The last release resumes: a new stop works as before.
  mapper->RequestStop(Owner::kGlobalBA);
  ASSERT_TRUE(WaitFor([&] { return mapper->IsStopped(); }));
  mapper->Release(Owner::kGlobalBA);
  EXPECT_FALSE(mapper->IsStopped());
}

TEST(LocalMapperStopOwners, OneReleaseDoesNotUndoAnotherOwnersStopDeterministic) {
  Map map;
  LocalMapper mapper(&map, nullptr, nullptr, LocalMappingOptions());
  CheckOwnersAgainst(&mapper);
}

TEST(LocalMapperStopOwners, OneReleaseDoesNotUndoAnotherOwnersStopThreaded) {
  Map map;
  LocalMapper mapper(&map, nullptr, nullptr, LocalMappingOptions());
  std::thread mapping([&mapper] { mapper.Run(); });
  CheckOwnersAgainst(&mapper);
  // Finish while two owners hold a stop.
  mapper.RequestStop(Owner::kLocalizationMode);
  mapper.RequestStop(Owner::kGlobalBA);
  ASSERT_TRUE(WaitFor([&] { return mapper.IsStopped(); }));
  mapper.RequestFinish();
  ASSERT_TRUE(WaitFor([&] { return mapper.IsFinished(); }));
  mapping.join();
}

}  // namespace
}  // namespace dfslam
