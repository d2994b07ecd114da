// Local mapping (ORB-SLAM2 LocalMapping): turns keyframes handed over by the tracker into map
// structure. For each queued keyframe, in order:
//   1. ProcessNewKeyFrame: BoW, associate the tracked points (add observations, normals,
//      descriptors), remember the new points for culling, UpdateConnections, add to the map.
//   2. CullRecentMapPoints: drop recent points found in < 25% of the frames that predicted them,
//      or with <= 2 (mono) / 3 observations two keyframes after creation (a stereo observation
//      counts twice, as ORB-SLAM2); forget them after three.
//   3. CreateNewMapPoints: triangulate unmatched keypoints against the best covisibles
//      (SearchForTriangulation; parallax, positive depth, reprojection and scale checks).
//   4. If the queue is empty: SearchInNeighbors (Fuse both ways with first and second neighbours,
//      then refresh descriptors, normals and connections).
//   5. If the queue is still empty and no stop is requested: local BA (keyframe + covisibles free,
//      their other observers fixed; Ceres, abortable through InterruptBA) and CullKeyFrames
//      (keyframes whose points are 90% seen by >= 3 other keyframes at the same or finer scale).
//   6. Hands the keyframe to the `on_keyframe_done` callback (the loop closer's queue, issue 7).
//
// The algorithms are stateless functions in dfslam/mapping/mapping_steps.h; this class is the
// thin shell: a queue, Run() for the thread, ProcessQueue() for the deterministic mode, and
// ORB-SLAM2's stop / release / reset / finish handshake with the tracker and the loop closer.
//
// Thread safety: InsertKeyFrame, the state queries and the request methods may be called from any
// thread. Run() runs in the local-mapping thread; in deterministic mode the caller's thread calls
// ProcessQueue() instead and Run() is never started. Map edits take Map::update_mutex() only where
// ORB-SLAM2 takes mMutexMapUpdate (local BA write-back).
#ifndef DFSLAM_MAPPING_LOCAL_MAPPING_H_
#define DFSLAM_MAPPING_LOCAL_MAPPING_H_

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>

#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/match/searches.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

struct LocalMappingOptions {
  SensorType sensor = SensorType::kMonocular;  // monocular changes neighbour counts and checks
  SearchThresholds thresholds;                 // descriptor thresholds (Settings::Matcher())
  // Covisibles used to triangulate new points (ORB-SLAM2: 20 monocular, 10 otherwise).
  int triangulation_neighbours_mono = 20;
  int triangulation_neighbours = 10;
  // Ratio test of SearchForTriangulation; ORB-SLAM2 applies none there (1 = off).
  double triangulation_ratio = 1.0;
  // Neighbours for SearchInNeighbors: first neighbours (20 mono, 10 otherwise), and 5 second
  // neighbours of each.
  int fuse_neighbours_mono = 20;
  int fuse_neighbours = 10;
  int fuse_second_neighbours = 5;
  double recent_point_min_found_ratio = 0.25;  // CullRecentMapPoints found / visible
  double redundant_keyframe_ratio = 0.9;       // CullKeyFrames: redundant observation share
  int redundant_min_observers = 3;             // ... seen by at least this many other keyframes
  // Stereo/RGB-D: points deeper than this (metres) do not count for keyframe culling
  // (Settings::ClosePointDepth(); <= 0 counts all).
  double close_point_depth = 0.0;
  // ProcessNewKeyFrame clears the keyframe's links to points that went bad between tracking and
  // mapping, so the keypoints can be triangulated again; false: ORB-SLAM2 (links kept).
  bool clear_bad_point_links = true;
  BundleAdjustmentOptions local_ba = LocalBundleAdjustmentOptions();
  bool Check(std::string* why) const;
};

class LocalMapper {
 public:
  // `map` and `vocabulary` must outlive the mapper. `database` (may be null) gets culled
  // keyframes erased. Throws SettingsError for invalid options.
  LocalMapper(Map* map, const Vocabulary* vocabulary, KeyFrameDatabase* database,
              const LocalMappingOptions& options);
  ~LocalMapper();
  LocalMapper(const LocalMapper&) = delete;
  LocalMapper& operator=(const LocalMapper&) = delete;

  // Called with every processed keyframe (after culling; not called for culled ones). Set before
  // Run() starts.
  void SetKeyFrameDoneCallback(std::function<void(const std::shared_ptr<KeyFrame>&)> callback);

  // Tracker side.
  void InsertKeyFrame(const std::shared_ptr<KeyFrame>& keyframe);  // also aborts a running BA
  size_t KeyFramesInQueue() const;
  bool AcceptKeyFrames() const;  // false while busy (ORB-SLAM2 mbAcceptKeyFrames)
  void InterruptBA();            // abort the running local BA (it keeps its best estimate)
  // Blocks until the mapper is idle (accepts keyframes, none queued), is stopped or asked to
  // stop, or finishes, or until `timeout_seconds` have passed. Returns whether it is idle and
  // not asked to stop at the end. Without a running Run() (deterministic mode) it returns at once.
  // Used by the tracker's optional wait for a busy mapper
  // (KeyFramePolicyOptions::busy_mapper_wait_ms).
  bool WaitUntilAcceptsKeyFrames(double timeout_seconds) const;

  // Deterministic mode: processes every queued keyframe in the caller's thread (steps 1-6 above,
  // with the "queue empty" conditions evaluated as usual). Returns the number processed.
  int ProcessQueue();
  // Threaded mode: the body of the local-mapping thread; returns after RequestFinish().
  void Run();

  // Who holds a stop. Stops are per owner: local mapping stays stopped while any owner holds one,
  // so one party's Release cannot undo another's stop (a global BA ending in localization mode
  // must not resume mapping). Requesting twice for one owner is the same as once.
  enum class StopOwner { kOther = 0, kLoopCorrection, kGlobalBA, kLocalizationMode };

  // Stop handshake (the loop closer stops local mapping while it corrects a loop).
  void RequestStop(StopOwner owner = StopOwner::kOther);
  bool StopRequested() const;                  // by any owner
  bool StopRequestedBy(StopOwner owner) const;  // by this owner
  bool IsStopped() const;
  // Returns false (and does nothing) if a stop is already under way; otherwise forbids stopping
  // while `not_stop` is true (the tracker sets it while it inserts a keyframe).
  bool SetNotStop(bool not_stop);
  // Withdraws `owner`'s stop; when no owner holds one any more, resumes after the stop and drops
  // the queued keyframes (as ORB-SLAM2).
  void Release(StopOwner owner = StopOwner::kOther);

  // Reset: empties the queue and the recent-points list. In threaded mode blocks until the
  // thread has done it (also while it is stopped, unlike ORB-SLAM2); without a running Run()
  // (deterministic mode) does it at once.
  void RequestReset();
  void RequestFinish();
  bool IsFinished() const;

  // Statistics (for the System's report): keyframes processed, culled, points created, culled.
  struct Stats {
    int keyframes_processed = 0;
    int keyframes_culled = 0;
    int points_created = 0;
    int points_culled = 0;
    int local_ba_runs = 0;
    double local_ba_seconds = 0.0;
    // Keyframes processed while another one was waiting in the queue: their fusion, local BA and
    // keyframe culling were skipped (ORB-SLAM2 does the same; a sign of a starved mapper).
    int keyframes_rushed = 0;
    // Local BAs that an abort request (a new keyframe, InterruptBA, stop, reset) cut short.
    int local_ba_interrupted = 0;
    // Queued keyframes thrown away unprocessed by Release (after a stop) or a reset.
    int keyframes_dropped = 0;
    // Links of processed keyframes to points that went bad between tracking and mapping
    // (cleared with clear_bad_point_links, else kept as ORB-SLAM2).
    int bad_point_links = 0;
  };
  Stats stats() const;

 private:
  // Implementation-defined members (queue, mutexes, flags, recent points list, options).
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfslam

#endif  // DFSLAM_MAPPING_LOCAL_MAPPING_H_
