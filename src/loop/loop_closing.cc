// LoopCloser: queue, thread body, stop handshake with local mapping and the global-BA thread.
#include "dfslam/loop/loop_closing.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace dfslam {

bool LoopClosingOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!thresholds.Check(why)) return false;
  if (min_keyframes_between_loops < 0) {
    return fail("LoopClosingOptions.min_keyframes_between_loops must be >= 0");
  }
  if (consistency_threshold < 0) return fail("LoopClosingOptions.consistency_threshold must be >= 0");
  if (!(bow_ratio > 0.0 && bow_ratio <= 1.0)) return fail("LoopClosingOptions.bow_ratio must be in (0, 1]");
  if (min_bow_matches < 3) return fail("LoopClosingOptions.min_bow_matches must be >= 3");
  if (!ransac.Check(why)) return false;
  if (!(sim3_search_radius > 0.0) || !(projection_radius > 0.0) || !(fuse_radius > 0.0)) {
    return fail("LoopClosingOptions: search radii must be > 0");
  }
  if (!sim3_optimization.Check(why)) return false;
  if (min_sim3_inliers < 3 || min_projection_matches < 3) {
    return fail("LoopClosingOptions.min_sim3_inliers / min_projection_matches must be >= 3");
  }
  if (essential_graph_min_weight < 1) {
    return fail("LoopClosingOptions.essential_graph_min_weight must be >= 1");
  }
  if (!pose_graph.Check(why)) return false;
  if (global_ba_iterations < 1) return fail("LoopClosingOptions.global_ba_iterations must be >= 1");
  return true;
}

struct LoopCloser::Impl {
  Map* map = nullptr;
  KeyFrameDatabase* database = nullptr;
  const Vocabulary* vocabulary = nullptr;
  LocalMapper* mapper = nullptr;
  LoopClosingOptions options;

  mutable std::mutex mutex;  // queue, flags, stats
  std::condition_variable cv;
  std::deque<std::shared_ptr<KeyFrame>> queue;
  bool running = false;
  bool finish_requested = false;
  bool finished = false;
  bool reset_requested = false;
  Stats stats;

  LoopDetectionState detection;  // the processing thread's

  // Global BA thread (started and joined only by the processing thread, or by a reset).
  std::mutex gba_mutex;  // guards gba_thread
  std::thread gba_thread;
  std::atomic<bool> gba_abort{false};
  std::atomic<bool> gba_running{false};
  std::function<void(int)> observer;

  std::shared_ptr<KeyFrame> PopFront() {
    std::lock_guard<std::mutex> lock(mutex);
    if (queue.empty()) return nullptr;
    std::shared_ptr<KeyFrame> kf = std::move(queue.front());
    queue.pop_front();
    return kf;
  }
  void ProcessKeyFrame(const std::shared_ptr<KeyFrame>& keyframe, bool inline_gba);
  void Correct(const std::shared_ptr<KeyFrame>& keyframe, const LoopMatch& match, bool inline_gba);
  void StopMapping(LocalMapper::StopOwner owner) const;
  void AbortGlobalBA();  // abort + join
  void JoinGlobalBA();   // wait for it to end by itself
  void GlobalBA(bool threaded);
  void ResetLocked();
};

void LoopCloser::Impl::StopMapping(LocalMapper::StopOwner owner) const {
  mapper->RequestStop(owner);
  while (!mapper->IsStopped() && !mapper->IsFinished()) {
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

void LoopCloser::Impl::AbortGlobalBA() {
  std::lock_guard<std::mutex> lock(gba_mutex);
  if (gba_thread.joinable()) {
    if (gba_running.load()) gba_abort.store(true);
    gba_thread.join();
  }
  gba_abort.store(false);
}

void LoopCloser::Impl::JoinGlobalBA() {
  std::lock_guard<std::mutex> lock(gba_mutex);
  if (gba_thread.joinable()) gba_thread.join();
}

void LoopCloser::Impl::GlobalBA(bool threaded) {
  const Timer timer;
  BundleAdjustmentOptions ba = GlobalBundleAdjustmentOptions(options.global_ba_iterations);
  ba.abort = &gba_abort;
  {
    std::lock_guard<std::mutex> lock(mutex);
    ba.on_iteration = observer;
  }
  const GlobalBundleAdjustmentResult result = RunGlobalBundleAdjustment(*map, ba);
  bool applied = false;
  if (!result.aborted && !gba_abort.load()) {
    // Inline: the caller has local mapping stopped. Per-owner stop: this Release does not resume
    // local mapping while another owner (the localization mode) holds a stop.
    if (threaded) StopMapping(LocalMapper::StopOwner::kGlobalBA);
    const int propagated = ApplyGlobalBundleAdjustment(result, map);
    if (threaded) mapper->Release(LocalMapper::StopOwner::kGlobalBA);
    applied = true;
    LOG(INFO) << "global BA: " << result.keyframes.size() << " keyframes, "
              << result.points.size() << " points, " << result.summary.num_iterations()
              << " iterations, " << propagated << " keyframes propagated, "
              << timer.ElapsedSeconds() << " s";
  } else {
    LOG(INFO) << "global BA aborted";
  }
  std::lock_guard<std::mutex> lock(mutex);
  (applied ? stats.global_ba_completed : stats.global_ba_aborted) += 1;
  stats.global_ba_seconds += timer.ElapsedSeconds();
}

void LoopCloser::Impl::Correct(const std::shared_ptr<KeyFrame>& keyframe, const LoopMatch& match,
                               bool inline_gba) {
  // Abort (and join) a running global BA first: it may itself be stopping local mapping.
  AbortGlobalBA();
  StopMapping(LocalMapper::StopOwner::kLoopCorrection);
  // A loop into another map of the multi-map store merges the two first (docs/loop_closing.md).
  MergeMapOfLoop(keyframe, match, map);
  CorrectLoop(keyframe, match, options, map);
  detection.last_loop_keyframe = keyframe->id();
  {
    std::lock_guard<std::mutex> lock(mutex);
    stats.loops_closed += 1;
    stats.last_loop_keyframe = keyframe->id();
    stats.last_loop_match = match.loop_keyframe->id();
    if (options.run_global_ba) stats.global_ba_started += 1;
  }
  if (options.run_global_ba && inline_gba) {
    GlobalBA(/*threaded=*/false);
    mapper->Release(LocalMapper::StopOwner::kLoopCorrection);
    return;
  }
  mapper->Release(LocalMapper::StopOwner::kLoopCorrection);
  if (options.run_global_ba) {
    std::lock_guard<std::mutex> lock(gba_mutex);
    gba_abort.store(false);
    gba_running.store(true);
    gba_thread = std::thread([this] {
      GlobalBA(/*threaded=*/true);
      gba_running.store(false);
    });
  }
}

void LoopCloser::Impl::ProcessKeyFrame(const std::shared_ptr<KeyFrame>& keyframe,
                                       bool inline_gba) {
  {
    std::lock_guard<std::mutex> lock(mutex);
    stats.keyframes_processed += 1;
  }
  if (keyframe->IsBad()) return;
  keyframe->SetNotErase();
  const LoopDetectionResult detected =
      DetectLoop(keyframe, *map, *database, *vocabulary, options, &detection);
  if (detected.consistent.empty()) {
    keyframe->SetErase();
    return;
  }
  for (const auto& c : detected.consistent) c->SetNotErase();
  const std::optional<LoopMatch> match = ComputeLoopSim3(keyframe, detected.consistent, options);
  for (const auto& c : detected.consistent) {
    if (!match || c != match->loop_keyframe) c->SetErase();
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    stats.loop_candidates += 1;
    if (match) stats.loops_detected += 1;
  }
  if (!match) {
    keyframe->SetErase();
    return;
  }
  LOG(INFO) << "loop detected: keyframe " << keyframe->id() << " <-> "
            << match->loop_keyframe->id() << " (" << match->bow_matches << " BoW, "
            << match->sim3_inliers << " Sim3 inliers, " << match->projection_matches
            << " matches, scale " << match->current_from_loop.scale << ")";
  // The two loop keyframes stay protected from culling (ORB-SLAM2 keeps loop-edge keyframes).
  Correct(keyframe, *match, inline_gba);
}

void LoopCloser::Impl::ResetLocked() {
  queue.clear();
  detection = LoopDetectionState();
  reset_requested = false;
  cv.notify_all();
}

LoopCloser::LoopCloser(Map* map, KeyFrameDatabase* database, const Vocabulary* vocabulary,
                       LocalMapper* mapper, const LoopClosingOptions& options)
    : impl_(std::make_unique<Impl>()) {
  CHECK(map != nullptr && database != nullptr && vocabulary != nullptr && mapper != nullptr);
  std::string why;
  if (!options.Check(&why)) throw SettingsError(DescribeProblem("", "LoopClosingOptions", why));
  impl_->map = map;
  impl_->database = database;
  impl_->vocabulary = vocabulary;
  impl_->mapper = mapper;
  impl_->options = options;
}

LoopCloser::~LoopCloser() { impl_->AbortGlobalBA(); }

void LoopCloser::InsertKeyFrame(const std::shared_ptr<KeyFrame>& keyframe) {
  CHECK(keyframe != nullptr);
  std::lock_guard<std::mutex> lock(impl_->mutex);
  // Keyframe 0 never closes a loop (ORB-SLAM2 skips it in InsertKeyFrame).
  if (keyframe->id() == 0) return;
  impl_->queue.push_back(keyframe);
  impl_->cv.notify_all();
}

size_t LoopCloser::KeyFramesInQueue() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->queue.size();
}

int LoopCloser::ProcessQueue() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    CHECK(!impl_->running) << "ProcessQueue() called while Run() is running";
    if (impl_->reset_requested) impl_->ResetLocked();
  }
  int processed = 0;
  while (std::shared_ptr<KeyFrame> keyframe = impl_->PopFront()) {
    impl_->ProcessKeyFrame(keyframe, /*inline_gba=*/true);
    ++processed;
  }
  return processed;
}

void LoopCloser::Run() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    CHECK(!m.running) << "Run() started twice";
    m.running = true;
    m.finished = false;
  }
  while (true) {
    bool reset = false;
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      if (m.finish_requested) break;
      reset = m.reset_requested;
    }
    if (reset) {
      m.AbortGlobalBA();  // not under `mutex`: the BA thread takes it to record its stats
      std::lock_guard<std::mutex> lock(m.mutex);
      m.ResetLocked();
      continue;
    }
    if (std::shared_ptr<KeyFrame> keyframe = m.PopFront()) {
      m.ProcessKeyFrame(keyframe, /*inline_gba=*/false);
      continue;
    }
    std::unique_lock<std::mutex> lock(m.mutex);
    m.cv.wait_for(lock, std::chrono::milliseconds(5), [&m] {
      return !m.queue.empty() || m.reset_requested || m.finish_requested;
    });
  }
  m.JoinGlobalBA();
  std::lock_guard<std::mutex> lock(m.mutex);
  if (m.reset_requested) m.ResetLocked();
  m.running = false;
  m.finished = true;
  m.cv.notify_all();
}

void LoopCloser::RequestFinish() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->finish_requested = true;
  impl_->cv.notify_all();
}

bool LoopCloser::IsFinished() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->finished || (!impl_->running && impl_->finish_requested);
}

void LoopCloser::RequestReset() {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  m.reset_requested = true;
  m.gba_abort.store(true);
  m.cv.notify_all();
  if (m.running) {
    m.cv.wait(lock, [&m] { return !m.reset_requested || !m.running; });
  }
  if (m.reset_requested) {
    lock.unlock();
    m.AbortGlobalBA();
    lock.lock();
    m.ResetLocked();
  }
}

bool LoopCloser::IsRunningGlobalBA() const { return impl_->gba_running.load(); }

void LoopCloser::WaitForGlobalBA() {
  while (impl_->gba_running.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void LoopCloser::SetGlobalBundleAdjustmentObserver(std::function<void(int)> observer) {
  std::lock_guard<std::mutex> lock(impl_->mutex);  // GlobalBA copies it under this mutex
  impl_->observer = std::move(observer);
}

LoopCloser::Stats LoopCloser::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace dfslam
