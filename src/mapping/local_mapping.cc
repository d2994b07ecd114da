// LocalMapper: the thread shell around the steps of mapping_steps.h (ORB-SLAM2 LocalMapping::Run
// and its stop / release / reset / finish handshake).
#include "dfslam/mapping/local_mapping.h"

#include <chrono>
#include <utility>

#include "dfslam/mapping/mapping_steps.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace dfslam {

bool LocalMappingOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!thresholds.Check(why)) return false;
  if (triangulation_neighbours_mono < 1 || triangulation_neighbours < 1) {
    return fail("LocalMappingOptions.triangulation_neighbours[_mono] must be >= 1");
  }
  if (!(triangulation_ratio > 0.0 && triangulation_ratio <= 1.0)) {
    return fail("LocalMappingOptions.triangulation_ratio must be in (0, 1]");
  }
  if (fuse_neighbours_mono < 0 || fuse_neighbours < 0 || fuse_second_neighbours < 0) {
    return fail("LocalMappingOptions.fuse_neighbours[_mono] / fuse_second_neighbours must be >= 0");
  }
  if (!(recent_point_min_found_ratio >= 0.0 && recent_point_min_found_ratio <= 1.0)) {
    return fail("LocalMappingOptions.recent_point_min_found_ratio must be in [0, 1]");
  }
  if (!(redundant_keyframe_ratio > 0.0 && redundant_keyframe_ratio <= 1.0)) {
    return fail("LocalMappingOptions.redundant_keyframe_ratio must be in (0, 1]");
  }
  if (redundant_min_observers < 1) {
    return fail("LocalMappingOptions.redundant_min_observers must be >= 1");
  }
  if (!(close_point_depth == close_point_depth)) {
    return fail("LocalMappingOptions.close_point_depth must be a number");
  }
  return local_ba.Check(why);
}

// All flags and the queue are guarded by `mutex`; `cv` is notified on every change of them.
// `recent` and `current` belong to whichever thread processes keyframes (Run's thread, or the
// caller of ProcessQueue); a reset touches `recent` only from that thread (or when Run is not
// running).
struct LocalMapper::Impl {
  Map* map = nullptr;
  const Vocabulary* vocabulary = nullptr;
  KeyFrameDatabase* database = nullptr;
  LocalMappingOptions options;
  std::function<void(const std::shared_ptr<KeyFrame>&)> on_keyframe_done;

  mutable std::mutex mutex;
  std::condition_variable cv;
  std::deque<std::shared_ptr<KeyFrame>> queue;
  bool accept_keyframes = true;
  bool stop_requested = false;  // stop_owners != 0
  unsigned stop_owners = 0;      // bit per StopOwner holding a stop
  bool stopped = false;
  bool not_stop = false;
  bool reset_requested = false;
  bool finish_requested = false;
  bool running = false;       // Run() is executing
  bool run_finished = false;  // Run() returned after RequestFinish (ORB-SLAM2 mbFinished)
  Stats stats;
  std::atomic<bool> abort_ba{false};

  RecentMapPoints recent;

  bool HasQueued() const {
    std::lock_guard<std::mutex> lock(mutex);
    return !queue.empty();
  }
  void SetAccept(bool accept) {
    std::lock_guard<std::mutex> lock(mutex);
    accept_keyframes = accept;
  }
  // ORB-SLAM2 Stop(): becomes stopped if a stop is requested and allowed.
  bool TryStopLocked() {
    if (stop_requested && !not_stop) {
      if (!stopped) {
        stopped = true;
        cv.notify_all();
        VLOG(1) << "local mapping stopped";
      }
      return true;
    }
    return false;
  }
  // Caller holds the mutex and owns `recent` (processing thread, or no thread running).
  void ResetLocked() {
    stats.keyframes_dropped += static_cast<int>(queue.size());
    queue.clear();
    recent.clear();
    reset_requested = false;
    cv.notify_all();
  }
  std::shared_ptr<KeyFrame> PopFront() {
    std::lock_guard<std::mutex> lock(mutex);
    if (queue.empty()) return nullptr;
    std::shared_ptr<KeyFrame> kf = std::move(queue.front());
    queue.pop_front();
    return kf;
  }
  void ProcessKeyFrame(const std::shared_ptr<KeyFrame>& keyframe);
};

void LocalMapper::Impl::ProcessKeyFrame(const std::shared_ptr<KeyFrame>& keyframe) {
  Stats delta;
  delta.bad_point_links =
      ProcessNewKeyFrame(keyframe, vocabulary, map, &recent, options.clear_bad_point_links)
          .bad_points_dropped;
  delta.points_culled = CullRecentMapPoints(*keyframe, options, map, &recent);
  delta.points_created =
      CreateNewMapPoints(keyframe, options, map, &recent, [this] { return HasQueued(); });
  const bool rushed = HasQueued();
  if (!rushed) SearchInNeighbors(keyframe, options, map);
  abort_ba.store(false);
  bool stop = false;
  {
    std::lock_guard<std::mutex> lock(mutex);
    stop = stop_requested || reset_requested;  // a reset discards this work anyway
  }
  if (HasQueued()) delta.keyframes_rushed = 1;
  if (!HasQueued() && !stop) {
    if (map->NumKeyFramesOfMap(keyframe->map_id()) > 2) {
      BundleAdjustmentOptions ba = options.local_ba;
      ba.abort = &abort_ba;
      const Timer timer;
      const LocalBundleAdjustmentSummary summary = LocalBundleAdjustment(keyframe, ba, map);
      if (summary.ran) {
        delta.local_ba_runs = 1;
        delta.local_ba_seconds = timer.ElapsedSeconds();
        // The flag is only set by requests that abort the BA (InsertKeyFrame, InterruptBA, stop,
        // reset, finish), so a set flag after the run means it was cut short.
        if (abort_ba.load()) delta.local_ba_interrupted = 1;
      }
    }
    delta.keyframes_culled = CullKeyFrames(keyframe, options, map, database);
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    stats.keyframes_processed += 1;
    stats.keyframes_culled += delta.keyframes_culled;
    stats.points_created += delta.points_created;
    stats.points_culled += delta.points_culled;
    stats.local_ba_runs += delta.local_ba_runs;
    stats.local_ba_seconds += delta.local_ba_seconds;
    stats.keyframes_rushed += delta.keyframes_rushed;
    stats.local_ba_interrupted += delta.local_ba_interrupted;
    stats.bad_point_links += delta.bad_point_links;
  }
  VLOG(1) << "local mapping: keyframe " << keyframe->id() << " +" << delta.points_created
          << " points, -" << delta.points_culled << " points, -" << delta.keyframes_culled
          << " keyframes";
  if (on_keyframe_done && !keyframe->IsBad()) on_keyframe_done(keyframe);
}

LocalMapper::LocalMapper(Map* map, const Vocabulary* vocabulary, KeyFrameDatabase* database,
                         const LocalMappingOptions& options)
    : impl_(std::make_unique<Impl>()) {
  CHECK(map != nullptr);
  std::string why;
  if (!options.Check(&why)) throw SettingsError(DescribeProblem("", "LocalMappingOptions", why));
  impl_->map = map;
  impl_->vocabulary = vocabulary;
  impl_->database = database;
  impl_->options = options;
}

LocalMapper::~LocalMapper() = default;

void LocalMapper::SetKeyFrameDoneCallback(
    std::function<void(const std::shared_ptr<KeyFrame>&)> callback) {
  impl_->on_keyframe_done = std::move(callback);
}

void LocalMapper::InsertKeyFrame(const std::shared_ptr<KeyFrame>& keyframe) {
  CHECK(keyframe != nullptr);
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->queue.push_back(keyframe);
  impl_->abort_ba.store(true);
  impl_->cv.notify_all();
}

size_t LocalMapper::KeyFramesInQueue() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->queue.size();
}

bool LocalMapper::AcceptKeyFrames() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->accept_keyframes;
}

void LocalMapper::InterruptBA() { impl_->abort_ba.store(true); }

bool LocalMapper::WaitUntilAcceptsKeyFrames(double timeout_seconds) const {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  if (m.running && timeout_seconds > 0.0) {
    m.cv.wait_for(lock, std::chrono::duration<double>(timeout_seconds), [&m] {
      return (m.accept_keyframes && m.queue.empty()) || m.stop_requested || m.stopped ||
             m.finish_requested || !m.running;
    });
  }
  return m.accept_keyframes && m.queue.empty() && !m.stop_requested;
}

int LocalMapper::ProcessQueue() {
  Impl& m = *impl_;
  {
    std::unique_lock<std::mutex> lock(m.mutex);
    CHECK(!m.running) << "ProcessQueue() called while Run() is running";
    if (m.reset_requested) m.ResetLocked();
    if (m.stopped || m.TryStopLocked()) return 0;
    m.accept_keyframes = false;
  }
  int processed = 0;
  while (true) {
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      if (m.stop_requested && !m.not_stop) break;
    }
    const std::shared_ptr<KeyFrame> keyframe = m.PopFront();
    if (keyframe == nullptr) break;
    m.ProcessKeyFrame(keyframe);
    ++processed;
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  m.TryStopLocked();
  if (m.reset_requested) m.ResetLocked();
  m.accept_keyframes = true;
  return processed;
}

void LocalMapper::Run() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    CHECK(!m.running) << "Run() started twice";
    m.running = true;
    m.run_finished = false;
  }
  while (true) {
    {
      // A finish request lets the keyframes already handed over be processed first: they are in
      // the map and the database, and a saved map should hold them with their points and links.
      std::lock_guard<std::mutex> lock(m.mutex);
      if (m.finish_requested && m.queue.empty()) break;
      m.accept_keyframes = false;
    }
    if (std::shared_ptr<KeyFrame> keyframe = m.PopFront()) {
      m.ProcessKeyFrame(keyframe);
    } else {
      std::unique_lock<std::mutex> lock(m.mutex);
      if (m.TryStopLocked()) {
        // Stopped: wait for Release or RequestFinish, serving reset requests meanwhile (ORB-SLAM2
        // would not, and a reset requested during a stop would never return).
        while (m.stopped && !m.finish_requested) {
          if (m.reset_requested) m.ResetLocked();
          m.cv.wait(lock);
        }
        if (m.finish_requested) break;
      }
    }
    std::unique_lock<std::mutex> lock(m.mutex);
    if (m.reset_requested) m.ResetLocked();
    m.accept_keyframes = true;
    m.cv.notify_all();  // a tracker may wait for an idle mapper (WaitUntilAcceptsKeyFrames)
    if (m.finish_requested && m.queue.empty()) break;
    // Sleep until there is work or a request (at most ~3 ms, as ORB-SLAM2's usleep(3000)).
    m.cv.wait_for(lock, std::chrono::milliseconds(3), [&m] {
      return !m.queue.empty() || m.reset_requested || m.finish_requested ||
             (m.stop_requested && !m.not_stop && !m.stopped);
    });
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  if (m.reset_requested) m.ResetLocked();
  // Left only when the finish came while stopped (a loop correction or localization mode):
  // counted, so that processed + dropped always equals what was handed over.
  m.stats.keyframes_dropped += static_cast<int>(m.queue.size());
  m.queue.clear();
  m.running = false;
  m.run_finished = true;
  m.stopped = true;  // as ORB-SLAM2 SetFinish
  m.accept_keyframes = true;
  m.cv.notify_all();
}

namespace {
unsigned OwnerBit(LocalMapper::StopOwner owner) { return 1u << static_cast<unsigned>(owner); }
}  // namespace

void LocalMapper::RequestStop(StopOwner owner) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->stop_owners |= OwnerBit(owner);
  impl_->stop_requested = true;
  impl_->abort_ba.store(true);
  // Without a running thread (deterministic mode) nothing is processing: stop at once.
  if (!impl_->running) impl_->TryStopLocked();
  impl_->cv.notify_all();
}

bool LocalMapper::StopRequested() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stop_requested;
}

bool LocalMapper::StopRequestedBy(StopOwner owner) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return (impl_->stop_owners & OwnerBit(owner)) != 0;
}

bool LocalMapper::IsStopped() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stopped;
}

bool LocalMapper::SetNotStop(bool not_stop) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (not_stop && impl_->stopped) return false;
  impl_->not_stop = not_stop;
  if (!not_stop && !impl_->running) impl_->TryStopLocked();
  impl_->cv.notify_all();
  return true;
}

void LocalMapper::Release(StopOwner owner) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->run_finished) return;
  impl_->stop_owners &= ~OwnerBit(owner);
  if (impl_->stop_owners != 0) {  // another owner still holds its stop
    VLOG(1) << "local mapping: one stop released, " << impl_->stop_owners << " still held";
    return;
  }
  impl_->stopped = false;
  impl_->stop_requested = false;
  impl_->stats.keyframes_dropped += static_cast<int>(impl_->queue.size());
  impl_->queue.clear();
  impl_->cv.notify_all();
  VLOG(1) << "local mapping released";
}

void LocalMapper::RequestReset() {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mutex);
  m.reset_requested = true;
  m.abort_ba.store(true);
  m.cv.notify_all();
  if (m.running) {
    m.cv.wait(lock, [&m] { return !m.reset_requested || !m.running; });
  }
  if (m.reset_requested) m.ResetLocked();  // no thread (deterministic mode) or it just ended
}

void LocalMapper::RequestFinish() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->finish_requested = true;
  impl_->abort_ba.store(true);
  impl_->cv.notify_all();
}

bool LocalMapper::IsFinished() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return !impl_->running && (impl_->run_finished || impl_->finish_requested);
}

LocalMapper::Stats LocalMapper::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace dfslam
