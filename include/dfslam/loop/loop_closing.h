// Loop closing (ORB-SLAM2 LoopClosing): the thread shell around the steps of loop_steps.h.
// Local mapping hands every processed keyframe to InsertKeyFrame (LocalMapper::
// SetKeyFrameDoneCallback); for each one, in order: DetectLoop -> ComputeLoopSim3 -> (on success)
// stop local mapping, abort a running global BA, CorrectLoop, release local mapping, and start a
// global BA, which afterwards stops local mapping again to write its result back
// (ApplyGlobalBundleAdjustment) and releases it.
//
//   LoopCloser closer(&map, &database, vocabulary.get(), &mapper, options);
//   mapper.SetKeyFrameDoneCallback([&](const auto& kf) { closer.InsertKeyFrame(kf); });
//   std::thread loop_thread([&] { closer.Run(); });       // threaded mode
//   ... closer.ProcessQueue();                             // or: deterministic mode, inline
//   closer.RequestFinish(); loop_thread.join();
//
// Threads: in threaded mode Run() is the loop-closing thread and the global BA runs in a thread of
// its own (started and joined by this object; a new loop, a reset or the destructor aborts it).
// In deterministic mode nobody calls Run(): ProcessQueue() does all the work, global BA included,
// in the caller's thread, so runs are reproducible.
//
// Thread safety: InsertKeyFrame, the queries, the requests and stats() may be called from any
// thread; Run() and ProcessQueue() must not run at the same time.
#ifndef DFSLAM_LOOP_LOOP_CLOSING_H_
#define DFSLAM_LOOP_LOOP_CLOSING_H_

#include <functional>
#include <memory>

#include "dfslam/loop/loop_steps.h"
#include "dfslam/mapping/local_mapping.h"

namespace dfslam {

class LoopCloser {
 public:
  // Every pointer must outlive the closer. `mapper` is stopped around corrections. Throws
  // SettingsError for invalid options.
  LoopCloser(Map* map, KeyFrameDatabase* database, const Vocabulary* vocabulary,
             LocalMapper* mapper, const LoopClosingOptions& options);
  ~LoopCloser();  // aborts and joins a running global BA
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  // Queues a keyframe processed by local mapping (any thread).
  void InsertKeyFrame(const std::shared_ptr<KeyFrame>& keyframe);
  size_t KeyFramesInQueue() const;

  // Deterministic mode: processes every queued keyframe in the caller's thread, global BA inline.
  // Returns the number processed.
  int ProcessQueue();
  // Threaded mode: the body of the loop-closing thread; returns after RequestFinish() (having
  // waited for a running global BA to end, as ORB-SLAM2's shutdown does).
  void Run();

  void RequestFinish();
  bool IsFinished() const;
  // Drops the queue and the detection state and aborts a global BA. In threaded mode blocks
  // until the thread has done it; otherwise does it at once. Call before clearing the map.
  void RequestReset();

  bool IsRunningGlobalBA() const;
  // Blocks until no global BA runs (tests, shutdown).
  void WaitForGlobalBA();

  // Called by the global BA after each of its iterations (tests use it to slow a BA down).
  void SetGlobalBundleAdjustmentObserver(std::function<void(int iteration)> observer);

  struct Stats {
    int keyframes_processed = 0;
    int loop_candidates = 0;   // keyframes with consistent database candidates
    int loops_detected = 0;    // of those, with an accepted Sim3
    int loops_closed = 0;      // corrections carried out
    int global_ba_started = 0;
    int global_ba_completed = 0;  // written back into the map
    int global_ba_aborted = 0;    // stopped by a new loop, a reset or the shutdown
    double global_ba_seconds = 0.0;
    KeyFrameId last_loop_keyframe = kInvalidKeyFrameId;  // current keyframe of the last loop
    KeyFrameId last_loop_match = kInvalidKeyFrameId;     // its loop keyframe
  };
  Stats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfslam

#endif  // DFSLAM_LOOP_LOOP_CLOSING_H_
