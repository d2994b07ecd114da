// The System facade: builds every component from the settings, validates the input of Track*,
// turns images into Frames (the only sensor-specific step) and runs local mapping either in its
// own thread or inline (deterministic mode).
#include "dfslam/system/system.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/onnx_descriptor.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/io/stereo_rectifier.h"
#include "dfslam/loop/loop_closing.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_io.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "system/system_setup.h"
#include "system/trajectory_builder.h"

namespace dfslam {

using system_internal::CheckDepth;
using system_internal::CheckImage;
using system_internal::CheckTimestamp;
using system_internal::ToGray;

namespace {

// Features of one grey image and the pyramid they were detected on (stereo matching refines
// on its level images).
struct ExtractedImage {
  Features features;
  ImagePyramid pyramid;
};

ExtractedImage Extract(FeatureExtractor* extractor, const cv::Mat& gray) {
  ExtractedImage out;
  out.features = extractor->ExtractWithPyramid(gray, &out.pyramid);
  return out;
}

}  // namespace

struct System::Impl {
  explicit Impl(const SystemOptions& options);
  ~Impl() {  // never destroy a joinable std::thread
    Shutdown();
    if (observer != nullptr) observer->OnDetach();
  }

  std::optional<Rigid3d> Monocular(const cv::Mat& image, double timestamp);
  std::optional<Rigid3d> Stereo(const cv::Mat& left, const cv::Mat& right, double timestamp);
  std::optional<Rigid3d> Rgbd(const cv::Mat& image, const cv::Mat& depth, double timestamp);

  // Checks common to every Track* call (not shut down, image, timestamp); nothing changes.
  void BeginFrame(const cv::Mat& image, const std::string& what, double timestamp,
                  const std::string& caller);
  // Tracks the frame, runs inline mapping / a requested reset, records the statistics.
  std::optional<Rigid3d> Finish(Frame frame, const Timer& total, double extraction_ms);
  void ResetAll();
  void RequireRunning(const std::string& caller) const;
  void Shutdown();
  void NotifyObserver(double frame_ms, bool final);  // SetObserver (docs/viewer.md)

  const SystemOptions options;
  const SensorType sensor;
  const Settings settings;  // after the overrides of `options`; immutable
  const bool deterministic;
  Camera camera;  // settings.camera, with the size of the first image when the settings lack it
  std::optional<StereoRectifier> rectifier;

  // Declaration order = construction order; destruction runs backwards (tracker first).
  std::unique_ptr<Vocabulary> vocabulary;
  // FNV-1a 64 of the descriptor model's file (float descriptors; 0 for ORB): checked against the
  // vocabulary's at start and written into / checked against saved maps.
  uint64_t model_hash = 0;
  std::unique_ptr<FeatureExtractor> extractor;        // left / only image
  std::unique_ptr<FeatureExtractor> right_extractor;  // stereo only
  std::unique_ptr<Map> map;
  std::unique_ptr<KeyFrameDatabase> database;
  std::unique_ptr<LocalMapper> mapper;
  std::unique_ptr<Tracker> tracker;
  std::thread mapping_thread;  // threaded mode only
  // Loop closing (null when SystemOptions::loop_closing is false); destroyed before the mapper.
  std::unique_ptr<LoopCloser> loop_closer;
  std::thread loop_thread;  // threaded mode only
  void StartLoopClosing();

  bool shut_down = false;
  std::optional<double> last_timestamp;
  uint64_t next_frame_index = 0;
  std::atomic<TrackingState> state{TrackingState::kNoImagesYet};

  mutable std::mutex stats_mutex;  // guards the fields below (stats() may run in any thread)
  std::vector<double> tracking_ms, extraction_ms;
  int frames = 0, frames_tracked = 0, frames_lost = 0, frames_rotation_only = 0, num_resets = 0;
  int relocalizations = 0;                    // frames the tracker relocalized (issue 7)
  std::atomic<bool> localization_mode{false};  // ActivateLocalizationMode (issue 7)
  SystemObserver* observer = nullptr;  // tracking thread only
  cv::Mat observed_image;              // the image of the current Track* call, for the observer
};

System::Impl::Impl(const SystemOptions& opts)
    : options(opts),
      sensor(opts.sensor),
      settings(system_internal::LoadEffectiveSettings(opts)),
      deterministic(settings.deterministic),
      camera(settings.camera) {
  const std::string vocabulary_path = system_internal::ResolveVocabularyPath(options, settings);
  vocabulary = Vocabulary::Load(vocabulary_path, settings.descriptor);
  if (!IsBinaryDescriptor(settings.descriptor)) {
    model_hash = ModelFileHash(settings.descriptor_model);
    CheckVocabularyModel(*vocabulary, vocabulary_path, model_hash, settings.descriptor_model);
  }

  const FeatureExtractorOptions extractor_options =
      system_internal::ExtractorOptionsFromSettings(settings);
  extractor = FeatureExtractor::Create(extractor_options);
  if (sensor == SensorType::kStereo) {
    right_extractor = FeatureExtractor::Create(extractor_options);
    if (settings.rectification) {
      rectifier.emplace(*settings.rectification);
      camera.distortion = {0.0, 0.0, 0.0, 0.0, 0.0};  // rectified images are undistorted
    }
  }

  map = std::make_unique<Map>();
  database = std::make_unique<KeyFrameDatabase>(vocabulary->size());
  mapper = std::make_unique<LocalMapper>(
      map.get(), vocabulary.get(), database.get(),
      system_internal::LocalMappingOptionsFromSettings(settings, sensor));
  tracker =
      std::make_unique<Tracker>(map.get(), vocabulary.get(), database.get(), mapper.get(),
                                system_internal::TrackerOptionsFromSettings(settings, sensor));
  StartLoopClosing();  // before the mapping thread: its callback feeds the loop closer
  if (!deterministic) mapping_thread = std::thread([this] { mapper->Run(); });

  const std::string descriptor_warning = extractor->DescriptorWarning();
  if (!descriptor_warning.empty()) {
    LOG(WARNING) << DescribeProblem(settings.source_path, "Descriptor.precision",
                                    descriptor_warning);
  }
  LOG(INFO) << "System: " << SensorTypeName(sensor) << ", descriptor "
            << extractor->DescribeDescriptor() << ", vocabulary " << vocabulary_path << " ("
            << vocabulary->size() << " words), "
            << (deterministic ? "deterministic (local mapping inline)"
                              : "local mapping in its own thread");
}

// Loop closing (issue 7): options from the settings, local mapping's keyframe hand-over, and the
// thread in threaded mode (deterministic mode runs it inline from Finish()).
void System::Impl::StartLoopClosing() {
  if (!options.loop_closing) return;
  LoopClosingOptions loop_options;
  loop_options.sensor = sensor;
  loop_options.thresholds = system_internal::SearchThresholdsFromSettings(settings);
  loop_closer = std::make_unique<LoopCloser>(map.get(), database.get(), vocabulary.get(),
                                             mapper.get(), loop_options);
  mapper->SetKeyFrameDoneCallback(
      [closer = loop_closer.get()](const std::shared_ptr<KeyFrame>& kf) { closer->InsertKeyFrame(kf); });
  if (!deterministic) loop_thread = std::thread([this] { loop_closer->Run(); });
}

void System::Impl::RequireRunning(const std::string& caller) const {
  if (shut_down) {
    throw InvalidArgument(DescribeProblem("", caller, "called after Shutdown()"));
  }
}

void System::Impl::BeginFrame(const cv::Mat& image, const std::string& what, double timestamp,
                              const std::string& caller) {
  RequireRunning(caller);
  CheckImage(image, what, cv::Size(camera.width, camera.height),
             settings.camera.width > 0 ? "Camera.width x Camera.height of the settings"
                                       : "the size of the first image; the settings give none");
  CheckTimestamp(last_timestamp, timestamp, caller);
  if (observer != nullptr) observed_image = image;  // a header, no copy
}

std::optional<Rigid3d> System::Impl::Monocular(const cv::Mat& image, double timestamp) {
  const Timer total;
  BeginFrame(image, "TrackMonocular: image", timestamp, "TrackMonocular");
  const cv::Mat gray = ToGray(image, settings.rgb);
  if (camera.width <= 0) camera.width = gray.cols, camera.height = gray.rows;
  last_timestamp = timestamp;

  const Timer extraction;
  const Features features = extractor->Extract(gray);
  const double extraction_ms = extraction.ElapsedMs();
  Frame frame =
      Frame::Monocular(next_frame_index++, timestamp, features, camera, extractor->level_scales());
  return Finish(std::move(frame), total, extraction_ms);
}

std::optional<Rigid3d> System::Impl::Rgbd(const cv::Mat& image, const cv::Mat& depth,
                                          double timestamp) {
  const Timer total;
  BeginFrame(image, "TrackRGBD: image", timestamp, "TrackRGBD");
  CheckDepth(depth, "TrackRGBD: depth", image.size());
  const cv::Mat gray = ToGray(image, settings.rgb);
  if (camera.width <= 0) camera.width = gray.cols, camera.height = gray.rows;
  last_timestamp = timestamp;

  const Timer extraction;
  const Features features = extractor->Extract(gray);
  const double extraction_ms = extraction.ElapsedMs();
  Frame frame = Frame::Rgbd(next_frame_index++, timestamp, features, camera,
                            extractor->level_scales(), depth);
  return Finish(std::move(frame), total, extraction_ms);
}

std::optional<Rigid3d> System::Impl::Stereo(const cv::Mat& left_in, const cv::Mat& right_in,
                                            double timestamp) {
  const Timer total;
  RequireRunning("TrackStereo");
  cv::Mat left = left_in, right = right_in;
  if (rectifier) {
    CheckImage(left_in, "TrackStereo: left image", rectifier->left_size(),
               "LEFT.width x LEFT.height of the settings");
    CheckImage(right_in, "TrackStereo: right image", rectifier->right_size(),
               "RIGHT.width x RIGHT.height of the settings");
    rectifier->Rectify(left_in, right_in, &left, &right);
  }
  BeginFrame(left, "TrackStereo: left image", timestamp, "TrackStereo");
  CheckImage(right, "TrackStereo: right image", left.size(), "the size of the left image");
  if (right.type() != left.type()) {
    throw InvalidArgument(
        DescribeProblem("", "TrackStereo: right image", "must have the type of the left image"));
  }
  const cv::Mat left_gray = ToGray(left, settings.rgb);
  const cv::Mat right_gray = ToGray(right, settings.rgb);
  if (camera.width <= 0) camera.width = left_gray.cols, camera.height = left_gray.rows;
  last_timestamp = timestamp;

  const Timer extraction;
  ExtractedImage left_result, right_result;
  if (deterministic) {
    left_result = Extract(extractor.get(), left_gray);
    right_result = Extract(right_extractor.get(), right_gray);
  } else {
    // The two extractors are independent objects; the right one runs on a second thread.
    std::future<ExtractedImage> right_future = std::async(
        std::launch::async, Extract, right_extractor.get(), right_gray);
    left_result = Extract(extractor.get(), left_gray);
    right_result = right_future.get();
  }
  const double extraction_ms = extraction.ElapsedMs();

  StereoMatches matches = ComputeStereoMatches(
      left_result.features, left_result.pyramid, right_result.features, right_result.pyramid,
      camera, system_internal::SearchThresholdsFromSettings(settings));
  VLOG(1) << "stereo matches: " << matches.num_matches << " of "
          << left_result.features.keypoints.size();
  Frame frame = Frame::Stereo(next_frame_index++, timestamp, left_result.features, camera,
                              extractor->level_scales(), std::move(matches.right_x),
                              std::move(matches.depth));
  return Finish(std::move(frame), total, extraction_ms);
}

std::optional<Rigid3d> System::Impl::Finish(Frame frame, const Timer& total,
                                            double frame_extraction_ms) {
  std::optional<Rigid3d> cam_from_world = tracker->Track(std::move(frame));
  const TrackingState tracked_state = tracker->state();
  const bool reset = tracker->reset_requested();
  if (reset) {
    LOG(WARNING) << "System: the tracker asked for a reset (map unusable); resetting";
    ResetAll();
  } else if (deterministic) {
    mapper->ProcessQueue();
    if (loop_closer != nullptr) loop_closer->ProcessQueue();
  }
  state.store(tracker->state());

  const double frame_ms = total.ElapsedMs();
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++frames;
    if (tracked_state == TrackingState::kOk) ++frames_tracked;
    if (tracked_state == TrackingState::kLost) ++frames_lost;
    if (tracked_state == TrackingState::kRotationOnly) ++frames_rotation_only;
    if (reset) ++num_resets;
    if (!reset && tracker->relocalized()) ++relocalizations;
    extraction_ms.push_back(frame_extraction_ms);
    tracking_ms.push_back(frame_ms);
  }
  if (observer != nullptr) NotifyObserver(frame_ms, false);
  return cam_from_world;
}

void System::Impl::NotifyObserver(double frame_ms, bool final) {
  TrackedFrame view;
  const std::optional<Frame>& frame = tracker->last_frame();
  if (!final) {
    view.image = &observed_image;
    view.frame = frame ? &*frame : nullptr;
    const TrackingState now = tracker->state();
    if (frame && frame->HasPose() &&
        (now == TrackingState::kOk || now == TrackingState::kRotationOnly))
      view.cam_from_world = frame->cam_from_world();
  }
  view.state = tracker->state();
  view.map = map.get();
  view.tracking_ms = frame_ms;
  view.final = final;
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    view.frames = frames;
    view.frames_tracked = frames_tracked;
    view.resets = num_resets;
    view.relocalizations = relocalizations;
  }
  if (loop_closer != nullptr) view.loops_closed = loop_closer->stats().loops_closed;
  observer->OnFrame(view);
  observed_image.release();
}

void System::Impl::ResetAll() {
  // ORB-SLAM2 Tracking::Reset order: local mapping first (in threaded mode RequestReset waits
  // until the thread has emptied its queue), then the database, the map and the tracker.
  mapper->RequestReset();
  if (loop_closer != nullptr) loop_closer->RequestReset();  // before the map is cleared
  database->Clear();
  map->Clear();
  tracker->Reset();
}

void System::Impl::Shutdown() {
  if (shut_down) return;
  shut_down = true;
  if (deterministic) mapper->ProcessQueue();  // normally empty already
  if (deterministic && loop_closer != nullptr) loop_closer->ProcessQueue();
  // Loop closing first: it waits for a running global BA, which may need local mapping to stop
  // (a finished local mapper counts as stopped).
  if (loop_closer != nullptr) loop_closer->RequestFinish();
  mapper->RequestFinish();
  if (loop_thread.joinable()) loop_thread.join();
  if (mapping_thread.joinable()) mapping_thread.join();
  if (observer != nullptr) NotifyObserver(0.0, true);
  LOG(INFO) << "System: shut down after " << frames << " frames";
}

// ---------------------------------------------------------------------------------------------

System::System(const SystemOptions& options) : impl_(std::make_unique<Impl>(options)) {}

System::~System() { Shutdown(); }

std::optional<Rigid3d> System::TrackMonocular(const cv::Mat& image, double timestamp) {
  return impl_->Monocular(image, timestamp);
}

std::optional<Rigid3d> System::TrackStereo(const cv::Mat& left, const cv::Mat& right,
                                           double timestamp) {
  return impl_->Stereo(left, right, timestamp);
}

std::optional<Rigid3d> System::TrackRGBD(const cv::Mat& image, const cv::Mat& depth,
                                         double timestamp) {
  return impl_->Rgbd(image, depth, timestamp);
}

void System::Reset() {
  impl_->RequireRunning("Reset");
  impl_->ResetAll();
  impl_->last_timestamp.reset();
  impl_->state.store(impl_->tracker->state());
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  ++impl_->num_resets;
}

void System::Shutdown() {
  if (impl_ != nullptr) impl_->Shutdown();
}

void System::SetObserver(SystemObserver* observer) {
  if (impl_->observer != nullptr && impl_->observer != observer) impl_->observer->OnDetach();
  impl_->observer = observer;
}

TrackingState System::state() const { return impl_->state.load(); }

SystemStats System::stats() const {
  SystemStats stats;
  {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    stats.tracking_ms = Summarize(impl_->tracking_ms);
    stats.extraction_ms = Summarize(impl_->extraction_ms);
    stats.frames = impl_->frames;
    stats.frames_tracked = impl_->frames_tracked;
    stats.frames_lost = impl_->frames_lost;
    stats.frames_rotation_only = impl_->frames_rotation_only;
    stats.num_resets = impl_->num_resets;
    stats.relocalizations = impl_->relocalizations;
  }
  stats.num_keyframes = static_cast<int>(impl_->map->NumKeyFrames());
  stats.maps_created = impl_->map->NumKeyFrames() > 0 ? impl_->map->num_maps_created() : 0;
  stats.map_merges = impl_->map->num_merges();
  stats.active_map = impl_->map->active_map_id();
  stats.num_map_points = static_cast<int>(impl_->map->NumMapPoints());
  const KeyFrameCounters counters = impl_->tracker->keyframe_counters();
  stats.keyframes_inserted = counters.inserted;
  stats.keyframes_refused_busy = counters.refused_busy;
  stats.keyframes_after_wait = counters.inserted_after_wait;
  stats.ba_interrupts = counters.ba_interrupts;
  stats.tracker_wait_seconds = counters.wait_seconds;
  stats.tracker_max_wait_seconds = counters.max_wait_seconds;
  const LocalMapper::Stats mapping = impl_->mapper->stats();
  stats.keyframes_processed = mapping.keyframes_processed;
  stats.keyframes_culled = mapping.keyframes_culled;
  stats.keyframes_rushed = mapping.keyframes_rushed;
  stats.local_ba_runs = mapping.local_ba_runs;
  stats.local_ba_interrupted = mapping.local_ba_interrupted;
  stats.local_ba_seconds = mapping.local_ba_seconds;
  stats.keyframes_dropped = mapping.keyframes_dropped;
  stats.bad_point_links = mapping.bad_point_links;
  if (impl_->loop_closer != nullptr) {
    const LoopCloser::Stats loop = impl_->loop_closer->stats();
    stats.loops_detected = loop.loops_detected;
    stats.loops_closed = loop.loops_closed;
    stats.global_ba_completed = loop.global_ba_completed;
    stats.global_ba_aborted = loop.global_ba_aborted;
  }
  return stats;
}

const Settings& System::settings() const { return impl_->settings; }

DescriptorType System::descriptor_type() const { return impl_->settings.descriptor; }

std::string System::descriptor_description() const {
  return impl_->extractor->DescribeDescriptor();
}

Trajectory System::FrameTrajectory() const {
  return system_internal::TrajectoryFromRecords(impl_->tracker->frame_records());
}

std::vector<int> System::FrameTrajectoryMapIds() const {
  return system_internal::MapIdsFromRecords(impl_->tracker->frame_records());
}

std::string System::InitializationDiagnosis() const {
  return impl_->tracker->InitializationDiagnosis();
}

Trajectory System::KeyFrameTrajectory() const {
  return system_internal::KeyFrameTrajectoryOf(*impl_->map);
}

namespace {

void SaveChecked(const std::string& path, const Trajectory& trajectory, TrajectoryFormat format,
                 bool overwrite) {
  std::error_code error;
  if (!overwrite && std::filesystem::exists(path, error)) {
    throw FileError(DescribeProblem(path, "", "exists; pass overwrite = true to replace it"));
  }
  WriteTrajectory(path, trajectory, format);
}

}  // namespace

void System::SaveTrajectory(const std::string& path, TrajectoryFormat format,
                            bool overwrite) const {
  SaveChecked(path, FrameTrajectory(), format, overwrite);
}

void System::SaveKeyFrameTrajectory(const std::string& path, TrajectoryFormat format,
                                    bool overwrite) const {
  SaveChecked(path, KeyFrameTrajectory(), format, overwrite);
}

// ---- Map persistence (issue 7) ----------------------------------------------------------------

namespace {

MapFileContext MapContextOf(const Settings& settings, SensorType sensor, const Camera& camera,
                            const Vocabulary* vocabulary, uint64_t model_hash) {
  MapFileContext context;
  context.model_hash = model_hash;
  context.model_path = model_hash != 0 ? settings.descriptor_model : "";
  context.descriptor = settings.descriptor;
  context.sensor = sensor;
  context.camera = camera;
  context.vocabulary = vocabulary;
  return context;
}

}  // namespace

void System::SaveMap(const std::string& path, bool overwrite) const {
  const Impl& s = *impl_;
  // No loop correction, global / local BA write-back or tracking step while the map is read.
  std::lock_guard<std::mutex> lock(s.map->update_mutex());
  SaveMapFile(*s.map,
              MapContextOf(s.settings, s.sensor, s.camera, s.vocabulary.get(), s.model_hash), path,
              overwrite);
}

void System::LoadMap(const std::string& path) {
  Impl& s = *impl_;
  s.RequireRunning("LoadMap");
  if (s.map->NumKeyFrames() > 0 || s.map->NumMapPoints() > 0) {
    throw InvalidArgument(DescribeProblem(path, "LoadMap",
                                          "the System already holds a map (call Reset() first)"));
  }
  // The map is empty, so local mapping and loop closing have nothing to work on meanwhile.
  const MapFileSummary summary = LoadMapFile(
      path, MapContextOf(s.settings, s.sensor, s.camera, s.vocabulary.get(), s.model_hash),
      s.map.get(), s.database.get());
  if (s.camera.width <= 0) {  // settings without an image size: the map's camera gives it
    s.camera.width = summary.camera.width;
    s.camera.height = summary.camera.height;
  }
  // Frame indices continue after the loaded keyframes' (the tracker's keyframe spacing uses them).
  for (const auto& keyframe : s.map->KeyFrames()) {
    s.next_frame_index = std::max(s.next_frame_index, keyframe->frame_index() + 1);
  }
  s.tracker->StartLostOnLoadedMap();
  s.state.store(s.tracker->state());
  LOG(INFO) << "System: loaded map " << path << " (" << summary.num_keyframes << " keyframes, "
            << summary.num_map_points << " points); tracking starts lost (relocalization)";
}

// ---- Localization-only mode (issue 7) ---------------------------------------------------------

void System::ActivateLocalizationMode() {
  Impl& s = *impl_;
  s.RequireRunning("ActivateLocalizationMode");
  if (s.localization_mode.load()) return;
  // ORB-SLAM2: local mapping stops first (it may be inside a keyframe), then the tracker
  // switches; in deterministic mode the stop takes effect at once. Unlike ORB-SLAM2 the queued
  // keyframes are processed first (a stop, and the Release after it, would drop them although
  // they are already in the database and may be the tracker's reference).
  while (s.mapper->KeyFramesInQueue() > 0 && !s.mapper->IsStopped()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  s.mapper->RequestStop(LocalMapper::StopOwner::kLocalizationMode);
  while (!s.mapper->IsStopped()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  s.tracker->SetLocalizationMode(true);
  s.localization_mode.store(true);
  LOG(INFO) << "System: localization-only mode on";
}

void System::DeactivateLocalizationMode() {
  Impl& s = *impl_;
  s.RequireRunning("DeactivateLocalizationMode");
  if (!s.localization_mode.load()) return;
  s.tracker->SetLocalizationMode(false);
  s.mapper->Release(LocalMapper::StopOwner::kLocalizationMode);
  s.localization_mode.store(false);
  LOG(INFO) << "System: localization-only mode off";
}

bool System::localization_mode() const { return impl_->localization_mode.load(); }

}  // namespace dfslam
