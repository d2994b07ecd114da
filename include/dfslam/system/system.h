// dfslam::System: the public facade (ORB-SLAM2's System). Built from a settings file and a
// vocabulary, it owns the feature extractor, the map, the keyframe database, the tracker and the
// worker threads (local mapping; loop closing comes with issue 7).
//
//   SystemOptions options;
//   options.settings_path = "Examples/RGB-D/TUM1.yaml";
//   options.vocabulary_path = "Vocabulary/orb.dfvoc";
//   options.sensor = SensorType::kRgbd;
//   options.descriptor = DescriptorType::kTFeat;   // optional override of the settings
//   System slam(options);
//   for (...) { std::optional<Rigid3d> cam_from_world = slam.TrackRGBD(rgb, depth, t); }
//   slam.Shutdown();
//   slam.SaveTrajectory("trajectory.txt", TrajectoryFormat::kTum);
//
// Threads: by default local mapping runs in its own thread, as ORB-SLAM2. Deterministic mode
// (options.deterministic, or System.deterministic in the settings) runs the workers inline after
// each frame, so two runs on the same input give byte-identical trajectories.
//
// Errors: the constructor throws FileError / SettingsError / ModelError naming the file and the
// field (missing settings, a vocabulary of the other descriptor type, a bad model...). Track*
// throws InvalidArgument for an empty image, a wrong image type or size, or a timestamp that is
// not larger than the previous one; a black or textureless image is not an error (the frame is
// simply not tracked).
//
// Thread safety: Track*, Reset, Shutdown and the Save* methods must be called from one thread
// (the caller's "tracking thread"); the state and statistics getters from any thread.
#ifndef DFSLAM_SYSTEM_SYSTEM_H_
#define DFSLAM_SYSTEM_SYSTEM_H_

#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"
#include "dfslam/io/settings.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/system/system_observer.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/util/timer.h"
#include "dfslam/util/types.h"

namespace dfslam {

// TrackingState comes from dfslam/tracking/tracker.h.

struct SystemOptions {
  std::string settings_path;    // ORB-SLAM2-style YAML (docs/settings.md); required
  std::string vocabulary_path;  // .dfvoc; "" = Vocabulary.path of the settings file
  SensorType sensor = SensorType::kMonocular;
  // Overrides Descriptor.type of the settings (the --descriptor flag of the examples).
  std::optional<DescriptorType> descriptor;
  // Overrides Descriptor.model of the settings ("" = keep).
  std::string descriptor_model;
  // Overrides System.deterministic of the settings.
  std::optional<bool> deterministic;
  // Loop closing (ORB-SLAM2's third thread; inline in deterministic mode). false disables it.
  bool loop_closing = true;
  bool Check(std::string* why) const;
};

// Per-frame tracking time (feature extraction included) and map size at the end.
struct SystemStats {
  SampleStats tracking_ms;    // every frame passed to Track*
  SampleStats extraction_ms;  // feature extraction part of it
  int frames = 0;
  int frames_tracked = 0;  // frames that ended in TrackingState::kOk
  int frames_lost = 0;     // frames that ended in kLost
  // Monocular frames that ended in kRotationOnly: lost against the map, with a pose from the
  // rotation since the last frame (TrackerOptions::rotation_only; they are in the trajectory).
  int frames_rotation_only = 0;
  int num_keyframes = 0;
  int num_map_points = 0;
  int num_resets = 0;
  // Frames relocalized after tracking was lost (or, in localization mode, while it tracked mostly
  // visual-odometry points) and tracked, since construction.
  int relocalizations = 0;
  // Loop closing (0 when disabled): verified loops (accepted Sim3), corrections carried out,
  // global BAs written back into the map / aborted by a new loop, a reset or the shutdown.
  int loops_detected = 0;
  int loops_closed = 0;
  int global_ba_completed = 0;
  int global_ba_aborted = 0;
  // Multi-map store (docs/system.md): maps made (the first included), merges carried out, and
  // the map the tracker works in at the end.
  int maps_created = 0;
  int map_merges = 0;
  int active_map = 0;
  // Keyframe flow between tracking and local mapping (docs/mapping.md, "Keyframes under a busy
  // mapper"), since construction. Tracker: keyframes made by the keyframe decision (the
  // initialisation's are not counted), keyframes that were due but refused because the mapper
  // was busy (ORB-SLAM2: monocular while it is not idle, stereo / RGB-D with 3 queued), of the
  // inserted ones those made after waiting for the mapper (Tracking.busyMapperWaitMs), BA
  // interrupts asked, and the time the tracker spent waiting. Mapper: keyframes processed and
  // culled, processed with another one waiting (fusion, local BA and culling skipped), local BAs
  // cut short, and queued keyframes dropped by a stop release or a reset.
  int keyframes_inserted = 0;
  int keyframes_refused_busy = 0;
  int keyframes_after_wait = 0;
  int ba_interrupts = 0;
  double tracker_wait_seconds = 0.0;
  double tracker_max_wait_seconds = 0.0;
  int keyframes_processed = 0;
  int keyframes_culled = 0;
  int keyframes_rushed = 0;
  int local_ba_runs = 0;
  int local_ba_interrupted = 0;
  double local_ba_seconds = 0.0;
  int keyframes_dropped = 0;
  // Links of processed keyframes to points culled or fused between tracking and mapping
  // (LocalMapping.clearBadPointLinks).
  int bad_point_links = 0;
};

class System {
 public:
  explicit System(const SystemOptions& options);
  ~System();  // calls Shutdown() if the caller did not
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Images: CV_8UC1 grey or CV_8UC3 colour (RGB or BGR as Camera.RGB says), of the settings'
  // size if it gives one. Depth: CV_16UC1 or CV_32FC1 registered to the colour image. Stereo: a
  // rectified pair when the settings have no LEFT/RIGHT rectification block, raw otherwise.
  // Return the camera pose cam_from_world, or nullopt when the frame is not tracked.
  std::optional<Rigid3d> TrackMonocular(const cv::Mat& image, double timestamp);
  std::optional<Rigid3d> TrackStereo(const cv::Mat& left, const cv::Mat& right, double timestamp);
  std::optional<Rigid3d> TrackRGBD(const cv::Mat& image, const cv::Mat& depth, double timestamp);

  // Clears the map and the trajectory recorded so far and restarts initialisation.
  void Reset();

  // Localization-only mode (ORB-SLAM2 ActivateLocalizationMode): stops local mapping (waits until
  // it has stopped) and tracks against the existing map without inserting keyframes or points,
  // relocalizing when lost. Deactivate lets local mapping resume (its queue is dropped, as
  // ORB-SLAM2). Call from the tracking thread between Track* calls; both are idempotent.
  void ActivateLocalizationMode();
  void DeactivateLocalizationMode();
  bool localization_mode() const;  // any thread
  // Stops the worker threads after they finish their queues. Idempotent.
  void Shutdown();

  TrackingState state() const;
  SystemStats stats() const;
  const Settings& settings() const;
  DescriptorType descriptor_type() const;
  // What computes the descriptors, e.g. "orb" or "tfeat, native avx512 int8, 2 threads" (the
  // precision actually used, after the load-time check).
  std::string descriptor_description() const;

  // Every frame since the last reset that had a pose (each stored relative to its reference
  // keyframe, so later map corrections apply; culled keyframes are chained through their
  // parents), as world_from_cam. Monocular trajectories have the map's arbitrary scale.
  Trajectory FrameTrajectory() const;
  // The map id of every pose of FrameTrajectory(), in its order (poses of one map share a
  // frame; monocular maps also their own scale until merged).
  std::vector<int> FrameTrajectoryMapIds() const;
  // Why there is no map yet (the last initialisation attempt and what it lacked, with the
  // setting to change); "" once a map was made.
  std::string InitializationDiagnosis() const;
  // Keyframe poses only (ORB-SLAM2 SaveKeyFrameTrajectoryTUM).
  Trajectory KeyFrameTrajectory() const;
  // Writes FrameTrajectory() atomically in `format`. Throws FileError (also when `path` exists
  // and !overwrite).
  void SaveTrajectory(const std::string& path, TrajectoryFormat format,
                      bool overwrite = true) const;
  void SaveKeyFrameTrajectory(const std::string& path, TrajectoryFormat format,
                              bool overwrite = true) const;

  // Map persistence (docs/map_format.md). SaveMap writes the map (live keyframes and points,
  // covisibility, spanning tree, loop edges, id counters) atomically. Throws FileError when `path`
  // exists and !overwrite (the file is left unchanged) or on a write failure. After Shutdown() or
  // in deterministic mode the file is an exact snapshot; while the worker threads run, SaveMap
  // holds Map::update_mutex() (no loop correction, BA write-back or tracking step meanwhile) and
  // the file stays self-consistent, but local mapping may cull or add a keyframe during the save.
  void SaveMap(const std::string& path, bool overwrite = false) const;
  // Loads a saved map before the first Track* call (or right after Reset()): the keyframe
  // database is rebuilt from the vocabulary and tracking starts lost, so the next frames
  // relocalize against the loaded map instead of initialising a new one; new keyframes and
  // points continue its ids. Combine with ActivateLocalizationMode() to localise only. Throws
  // FileError (missing, truncated, corrupt), ModelError (other descriptor type or vocabulary)
  // or SettingsError (other camera or sensor) naming the file and the field (the System then
  // stays empty and usable), InvalidArgument when the System already holds a map.
  // Monocular: a loaded map with <= 5 keyframes is reset on the first lost frame, as any map.
  void LoadMap(const std::string& path);

  // A live viewer or another observer (system_observer.h), or nullptr; not owned. Call from the
  // tracking thread between Track* calls. The previous observer gets OnDetach().
  void SetObserver(SystemObserver* observer);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfslam

#endif  // DFSLAM_SYSTEM_SYSTEM_H_
