// LocalMapper: deterministic ProcessQueue (same input, same map) and the threaded Run() with the
// stop / release / reset / finish handshake.
#include "dfslam/mapping/local_mapping.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <thread>
#include <tuple>

#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/util/error.h"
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
using namespace std::chrono_literals;

// A monocular sequence as the tracker would hand it over: keyframes 0 and 1 with an initial map
// of every point both see, then keyframes moving along x whose keypoints are associated with
// the live map points of their world point (keyframe side only, as tracking does); the other
// keypoints are free for triangulation.
class Sequence {
 public:
  static constexpr int kNumKeyFrames = 6;

  explicit Sequence(Map* map) : world_(99), map_(map) {
    ids_ = world_.AddPoints(400, {-3.0, -1.5, 5.0}, {8.0, 1.5, 9.0});
    vocabulary_ = world_.TrainVocabulary();
  }
  const Vocabulary* vocabulary() const { return vocabulary_.get(); }

  // Keyframe k (0-based), built against the current map.
  std::shared_ptr<KeyFrame> Next(int k) {
    const ViewSpec spec =
        View(CamFromWorldAt({0.5 * k, 0.02 * (k % 2), 0.05 * k}, -0.01 * k), ids_, 40, false, 2);
    built_.push_back(MakeSceneKeyFrame(map_, &world_, spec, static_cast<uint64_t>(10 * k),
                                       /*add_to_map=*/k < 2));
    BuiltKeyFrame& kf = built_.back();
    if (k == 1) {
      for (int id : ids_) AddObservedPoint(map_, world_, id, {&built_[0], &built_[1]});
      for (const BuiltKeyFrame& b : built_) {
        b.keyframe->UpdateConnections();
        b.keyframe->ComputeBow(*vocabulary_);  // as the initialiser does
      }
      map_->AddKeyFrameOrigin(built_[0].keyframe);
    } else if (k > 1) {
      for (const auto& [id, point] : LivePointsByWorldId()) {
        const auto it = kf.index_of.find(id);
        if (it != kf.index_of.end()) kf.keyframe->AddMapPoint(it->second, point);
      }
    }
    return kf.keyframe;
  }

 private:
  std::map<int, std::shared_ptr<MapPoint>> LivePointsByWorldId() const {
    std::map<int, std::shared_ptr<MapPoint>> out;
    for (const auto& p : map_->MapPoints()) {
      if (p->IsBad()) continue;
      for (const Observation& obs : p->Observations()) {
        for (const BuiltKeyFrame& b : built_) {
          if (b.keyframe != obs.keyframe) continue;
          const auto w = b.world_of.find(obs.index);
          if (w != b.world_of.end()) out.emplace(w->second, p);
        }
      }
    }
    return out;
  }

  SyntheticWorld world_;
  Map* map_;
  std::vector<int> ids_;
  std::unique_ptr<Vocabulary> vocabulary_;
  std::vector<BuiltKeyFrame> built_;
};

// Everything that defines a map, in id order, for exact comparison.
struct MapDump {
  std::vector<std::pair<KeyFrameId, std::vector<double>>> keyframes;
  std::vector<std::tuple<MapPointId, Eigen::Vector3d, std::vector<std::pair<KeyFrameId, int>>>>
      points;
  bool operator==(const MapDump& o) const { return keyframes == o.keyframes && points == o.points; }
};

MapDump Dump(const Map& map) {
  MapDump dump;
  for (const auto& kf : map.KeyFrames()) {
    const Rigid3d pose = kf->cam_from_world();
    dump.keyframes.push_back(
        {kf->id(),
         {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z(),
          pose.translation.x(), pose.translation.y(), pose.translation.z()}});
  }
  for (const auto& p : map.MapPoints()) {
    std::vector<std::pair<KeyFrameId, int>> obs;
    for (const Observation& o : p->Observations()) obs.push_back({o.keyframe->id(), o.index});
    dump.points.emplace_back(p->id(), p->position(), obs);
  }
  return dump;
}

LocalMappingOptions TestOptions() {
  LocalMappingOptions options;
  options.local_ba.solver.num_threads = 1;
  return options;
}

struct DeterministicRun {
  MapDump dump;
  LocalMapper::Stats stats;
  int callbacks = 0;
};

DeterministicRun RunDeterministic() {
  Map map;
  Sequence sequence(&map);
  KeyFrameDatabase database(sequence.vocabulary()->size());
  LocalMapper mapper(&map, sequence.vocabulary(), &database, TestOptions());
  DeterministicRun run;
  mapper.SetKeyFrameDoneCallback([&run](const std::shared_ptr<KeyFrame>&) { ++run.callbacks; });
  for (int k = 0; k < Sequence::kNumKeyFrames; ++k) {
    mapper.InsertKeyFrame(sequence.Next(k));
    if (k == 0) continue;  // the initial pair is inserted together, as ORB-SLAM2's initialiser
    EXPECT_EQ(mapper.ProcessQueue(), k == 1 ? 2 : 1);
  }
  run.dump = Dump(map);
  run.stats = mapper.stats();
  return run;
}

TEST(LocalMapperTest, DeterministicProcessQueueGivesIdenticalMaps) {
  const DeterministicRun a = RunDeterministic();
  const DeterministicRun b = RunDeterministic();
  EXPECT_EQ(a.stats.keyframes_processed, Sequence::kNumKeyFrames);
  // The processed keyframe is never culled by its own step: every one reaches the callback.
  EXPECT_EQ(a.callbacks, Sequence::kNumKeyFrames);
  std::printf(
      "deterministic run: %d created, %d culled points, %d culled keyframes, %d BA, "
      "%zu points, %zu keyframes\n",
      a.stats.points_created, a.stats.points_culled, a.stats.keyframes_culled,
      a.stats.local_ba_runs, a.dump.points.size(), a.dump.keyframes.size());
  // Keyframe flow: the initial pair is processed together, so the first of them is rushed
  // (fusion, BA and culling skipped); nothing interrupts a BA or drops a keyframe here.
  EXPECT_EQ(a.stats.keyframes_rushed, 1);
  EXPECT_EQ(a.stats.local_ba_interrupted, 0);
  EXPECT_EQ(a.stats.keyframes_dropped, 0);
  EXPECT_GT(a.stats.points_created, 50);  // points entering view are triangulated (70 measured)
  EXPECT_GE(a.stats.local_ba_runs, 3);    // from the third keyframe on
  EXPECT_GT(a.dump.points.size(), 250u);  // 304 measured
  EXPECT_TRUE(a.dump == b.dump);
  EXPECT_EQ(a.stats.points_created, b.stats.points_created);
  EXPECT_EQ(a.stats.points_culled, b.stats.points_culled);
  EXPECT_EQ(a.stats.keyframes_culled, b.stats.keyframes_culled);
}

TEST(LocalMapperTest, DeterministicModeHandshake) {
  Map map;
  Sequence sequence(&map);
  LocalMapper mapper(&map, sequence.vocabulary(), nullptr, TestOptions());
  mapper.InsertKeyFrame(sequence.Next(0));
  mapper.InsertKeyFrame(sequence.Next(1));
  EXPECT_EQ(mapper.KeyFramesInQueue(), 2u);
  mapper.RequestStop();
  EXPECT_TRUE(mapper.StopRequested());
  EXPECT_TRUE(mapper.IsStopped());  // nothing runs: stopped at once
  EXPECT_FALSE(mapper.SetNotStop(true));
  EXPECT_EQ(mapper.ProcessQueue(), 0);
  mapper.Release();  // drops the queue, as ORB-SLAM2
  EXPECT_FALSE(mapper.IsStopped());
  EXPECT_EQ(mapper.KeyFramesInQueue(), 0u);
  EXPECT_EQ(mapper.stats().keyframes_dropped, 2);

  // A stop is held off while the tracker forbids it.
  EXPECT_TRUE(mapper.SetNotStop(true));
  mapper.RequestStop();
  EXPECT_FALSE(mapper.IsStopped());
  EXPECT_TRUE(mapper.SetNotStop(false));
  EXPECT_TRUE(mapper.IsStopped());
  mapper.Release();

  mapper.InsertKeyFrame(sequence.Next(2));
  mapper.RequestReset();  // immediate without a thread
  EXPECT_EQ(mapper.KeyFramesInQueue(), 0u);
  EXPECT_EQ(mapper.stats().keyframes_dropped, 3);
  // Without a running thread nothing can become idle later: the wait returns at once.
  {
    const auto start = std::chrono::steady_clock::now();
    EXPECT_TRUE(mapper.WaitUntilAcceptsKeyFrames(2.0));
    EXPECT_LT(std::chrono::steady_clock::now() - start, 100ms);
  }
  mapper.InsertKeyFrame(sequence.Next(3));
  EXPECT_EQ(mapper.ProcessQueue(), 1);
  EXPECT_TRUE(mapper.AcceptKeyFrames());
  EXPECT_FALSE(mapper.IsFinished());
  mapper.RequestFinish();
  EXPECT_TRUE(mapper.IsFinished());
}

template <class Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds timeout = 5000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

// Runs `call` in another thread; true if it returned within the timeout.
template <class Call>
bool ReturnsWithin(Call call, std::chrono::milliseconds timeout = 5000ms) {
  auto future = std::async(std::launch::async, call);
  return future.wait_for(timeout) == std::future_status::ready;
}

// The tracker's wait for an idle mapper (Tracking.busyMapperWaitMs): after each insertion the
// wait returns once that keyframe is processed, and at once on a stop request.
TEST(LocalMapperTest, WaitUntilAcceptsKeyFramesReturnsWhenTheQueueIsProcessed) {
  Map map;
  Sequence sequence(&map);
  LocalMapper mapper(&map, sequence.vocabulary(), nullptr, TestOptions());
  std::thread mapping([&mapper] { mapper.Run(); });
  // The initial pair goes in together; once the thread has taken it, Run() is executing (before
  // that the wait would return at once, as in deterministic mode).
  mapper.InsertKeyFrame(sequence.Next(0));
  mapper.InsertKeyFrame(sequence.Next(1));
  ASSERT_TRUE(WaitFor([&] { return mapper.KeyFramesInQueue() == 0; }));
  for (int k = 1; k < Sequence::kNumKeyFrames; ++k) {
    if (k > 1) mapper.InsertKeyFrame(sequence.Next(k));
    EXPECT_TRUE(mapper.WaitUntilAcceptsKeyFrames(10.0)) << "keyframe " << k;
    EXPECT_EQ(mapper.KeyFramesInQueue(), 0u);
    EXPECT_EQ(mapper.stats().keyframes_processed, k + 1);
  }
  EXPECT_LE(mapper.stats().keyframes_rushed, 1);
  mapper.RequestStop();
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(mapper.WaitUntilAcceptsKeyFrames(10.0));
  EXPECT_LT(std::chrono::steady_clock::now() - start, 2000ms);
  mapper.RequestFinish();
  mapping.join();
}

TEST(LocalMapperTest, ThreadedRunHandshakeWithoutDeadlock) {
  Map map;
  Sequence sequence(&map);
  LocalMapper mapper(&map, sequence.vocabulary(), nullptr, TestOptions());
  std::atomic<int> done{0};
  mapper.SetKeyFrameDoneCallback([&done](const std::shared_ptr<KeyFrame>&) { ++done; });
  std::thread mapping([&mapper] { mapper.Run(); });

  // The "tracker": another thread inserts keyframes, waiting for the mapper to be idle between.
  std::thread tracker([&] {
    for (int k = 0; k < Sequence::kNumKeyFrames; ++k) {
      mapper.InsertKeyFrame(sequence.Next(k));
      if (k == 0) continue;
      WaitFor([&] { return mapper.KeyFramesInQueue() == 0 && mapper.AcceptKeyFrames(); });
    }
  });
  tracker.join();
  ASSERT_TRUE(
      WaitFor([&] { return mapper.stats().keyframes_processed == Sequence::kNumKeyFrames; }));
  EXPECT_GT(mapper.stats().points_created, 50);
  EXPECT_GE(mapper.stats().local_ba_runs, 1);

  // Stop, then reset while stopped (ORB-SLAM2 would block here), then release.
  mapper.RequestStop();
  ASSERT_TRUE(WaitFor([&] { return mapper.IsStopped(); }));
  EXPECT_FALSE(mapper.SetNotStop(true));
  Map scratch;
  SyntheticWorld world(1);
  const auto extra = MakeSceneKeyFrame(&scratch, &world, View(CamFromWorldAt({0, 0, 0}), {}), 0);
  mapper.InsertKeyFrame(extra.keyframe);
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(mapper.KeyFramesInQueue(), 1u);  // not processed while stopped
  EXPECT_TRUE(ReturnsWithin([&] { mapper.RequestReset(); }));
  EXPECT_EQ(mapper.KeyFramesInQueue(), 0u);
  EXPECT_TRUE(mapper.IsStopped());
  mapper.Release();
  EXPECT_FALSE(mapper.IsStopped());
  EXPECT_FALSE(mapper.StopRequested());

  // SetNotStop holds a stop off until lifted.
  EXPECT_TRUE(mapper.SetNotStop(true));
  mapper.RequestStop();
  std::this_thread::sleep_for(30ms);
  EXPECT_FALSE(mapper.IsStopped());
  EXPECT_TRUE(mapper.SetNotStop(false));
  ASSERT_TRUE(WaitFor([&] { return mapper.IsStopped(); }));
  mapper.Release();

  // Reset while running, then finish.
  EXPECT_TRUE(ReturnsWithin([&] { mapper.RequestReset(); }));
  EXPECT_FALSE(mapper.IsFinished());
  mapper.RequestFinish();
  ASSERT_TRUE(WaitFor([&] { return mapper.IsFinished(); }));
  mapping.join();
  EXPECT_EQ(done.load(), Sequence::kNumKeyFrames);
}

TEST(LocalMapperTest, FinishWhileStoppedAndInvalidOptions) {
  Map map;
  LocalMapper mapper(&map, nullptr, nullptr, TestOptions());
  std::thread mapping([&mapper] { mapper.Run(); });
  mapper.RequestStop();
  ASSERT_TRUE(WaitFor([&] { return mapper.IsStopped(); }));
  mapper.RequestFinish();
  ASSERT_TRUE(WaitFor([&] { return mapper.IsFinished(); }));
  mapping.join();

  LocalMappingOptions bad = TestOptions();
  bad.redundant_keyframe_ratio = 1.5;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("redundant_keyframe_ratio"), std::string::npos);
  EXPECT_THROW(LocalMapper(&map, nullptr, nullptr, bad), SettingsError);
}

}  // namespace
}  // namespace dfslam
