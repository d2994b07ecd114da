// Shared driver of the example binaries; see example_common.h.
#include "example_common.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "dfslam/io/map_id_io.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/system/system.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace dfslam::examples {
namespace {

constexpr char kOptionsHelp[] = R"(options:
  --descriptor orb|tfeat|onnx  local descriptor, overrides Descriptor.type of SETTINGS. VOCAB
                           must be a vocabulary of the same descriptor (Vocabulary/orb.dfvoc,
                           Vocabulary/tfeat.dfvoc) and, for tfeat / onnx, of the same model;
                           a mismatch is refused with an error. onnx: a generic patch network
                           described by the Descriptor.* keys of SETTINGS (docs/settings.md)
  --model FILE             TFeat network (ONNX), overrides Descriptor.model of SETTINGS (whose
                           default, when SETTINGS names none, is models/tfeat.onnx relative to
                           the current folder)
  --deterministic          run local mapping inline after every frame, so that two runs on the
                           same input give byte-identical trajectories (default: as
                           System.deterministic of SETTINGS, normally 0 = own thread)
  --no-loop-closing        run without loop closing (ORB-SLAM2's third thread; on by default)
  --output PATH            trajectory file (default: %s, in the current folder).
                           A PATH you name is replaced if it exists; the default name is never
                           replaced: the run is refused before it starts unless --overwrite.
                           Outputs are checked before the run: their folder must be writable,
                           no two outputs may name one file, and no output may name an input
                           (VOCAB, SETTINGS, dataset files, --model, --load-map)
  --overwrite              allow replacing the default output file
  --format tum|euroc|kitti trajectory file format (default: %s, the dataset's own).
                           tum: "t tx ty tz qx qy qz qw" (s); euroc: CSV, ns, quaternion w x y z;
                           kitti: 12 numbers per line, no timestamps
  --keyframes PATH         also write the keyframe trajectory (same format; PATH is replaced)
  --summary PATH           also write the run summary as JSON (PATH is replaced)
  --max-frames N           process only the first N frames (default: all)
  --progress N             a progress line every N frames on stderr (default 100; 0 = none)
  --realtime[=wait|drop]   feed the frames at the dataset's timestamps, as a live camera would:
                           sleep until a frame's time (from the first frame's) before passing
                           it (wait, the default of --realtime), as ORB-SLAM2's examples do.
                           A frame the tracker takes up only after the next frame's time has
                           come is late (it could not keep up); with drop, late frames are
                           dropped without being read, as a live system loses them. Late and
                           dropped frames and the largest lag are printed and in the summary
  --load-map PATH          start from a map saved by --save-map (same vocabulary, descriptor,
                           camera and sensor, else an error): tracking starts lost and
                           relocalizes against it, then maps on from there
  --save-map PATH          save the map at the end (docs/map_format.md); an existing PATH is
                           refused before the run starts unless --overwrite
  --localization           localization-only mode (with --load-map): track against the loaded
                           map without adding keyframes or points, relocalizing when lost
  --on-bad-frame skip|stop a frame whose image cannot be read or used (missing, corrupt, wrong
                           size or type, timestamp out of order): skip it with a warning and go
                           on (default; counted in the summary), or stop the run. Any error that
                           stops a run after its first frame still writes the trajectory,
                           keyframes, map ids and summary up to that frame, marked partial, and
                           the program exits with status 1
  --map-ids PATH           also write the map id of every trajectory pose, one
                           "<timestamp> <map id>" line per pose in the trajectory's order
                           (PATH is replaced): a run that lost track for good continues in a new
                           map, in its own frame (and monocular scale) until it is merged back;
                           dfslam_eval --map-ids aligns each map's segment separately
  -h, --help               this text

Options take their value as the next argument or after '=' (--descriptor=tfeat).

The trajectory holds world_from_cam of every frame that had a pose, each stored relative to its
reference keyframe so that map corrections apply (monocular: the map's arbitrary scale; align
with Sim3). Frames that were not tracked are absent, which KITTI files cannot show (no
timestamps): prefer tum or euroc when frames may be lost. Monocular frames lost against the map
for at most Tracking.rotationOnlySeconds keep a pose from the rotation since the last frame
(camera centre held) and are in the trajectory.

At the end it prints frames, tracked, rotation only, lost, init frame, resets, keyframes, map
points, relocalizations, loops closed and the tracking time per frame (the System's: the whole
Track call, feature extraction included, and in deterministic mode the inline local mapping and
loop closing too).

exit status: 0 on success; 1 on any error (bad option, missing or malformed file, settings,
vocabulary of the other descriptor, ...), with a message on stderr naming the file or option.
)";

std::string Format(const char* fmt, const char* a, const char* b) {
  std::vector<char> buf(8192);
  std::snprintf(buf.data(), buf.size(), fmt, a, b);
  return buf.data();
}

int64_t ParseCount(const std::string& option, const std::string& text) {
  int64_t v = 0;
  if (!ParseInt64(text, &v) || v < 0) {
    throw InvalidArgument(option + ": expected a non-negative integer, got '" + text + "'");
  }
  return v;
}

// A count stored in an int (--progress): refuses values above INT_MAX instead of wrapping them.
int ParseIntCount(const std::string& option, const std::string& text) {
  int v = 0;
  if (!ParseInt(text, &v) || v < 0) {
    throw InvalidArgument(option + ": expected an integer from 0 to " +
                          std::to_string(std::numeric_limits<int>::max()) + ", got '" + text +
                          "'");
  }
  return v;
}

std::string JoinCounts(const std::vector<size_t>& counts) {
  std::string s;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (i > 0) s += i + 1 == counts.size() ? " or " : ", ";
    s += std::to_string(counts[i]);
  }
  return s;
}

const char* YesNo(bool b) { return b ? "yes" : "no"; }

const char* RealtimeModeName(RealtimeMode mode) {
  switch (mode) {
    case RealtimeMode::kOff:
      return "off";
    case RealtimeMode::kWait:
      return "wait";
    case RealtimeMode::kDrop:
      return "drop";
  }
  return "off";
}

// A JSON string literal of `text` (quotes, backslashes and control characters escaped).
std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::optional<Rigid3d> TrackFrame(System& slam, SensorType sensor, const DatasetFrame& frame) {
  switch (sensor) {
    case SensorType::kMonocular:
      return slam.TrackMonocular(frame.image, frame.timestamp);
    case SensorType::kStereo:
      return slam.TrackStereo(frame.image, frame.second, frame.timestamp);
    case SensorType::kRgbd:
      return slam.TrackRGBD(frame.image, frame.second, frame.timestamp);
  }
  return std::nullopt;
}

// Throws FileError unless a file can be created in the folder of `path` (a probe file is created
// and removed at once), so that a run is not lost at its end to a folder it cannot write.
void RequireWritableFolder(const std::string& path, const std::string& option) {
  const size_t slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    throw FileError(DescribeProblem(path, option, "its folder '" + dir + "' does not exist"));
  }
  const std::string probe = JoinPath(dir, ".dfslam_write_probe." + std::to_string(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    throw FileError(DescribeProblem(path, option,
                                    "cannot create a file in its folder '" + dir +
                                        "': " + std::strerror(errno)));
  }
  ::close(fd);
  ::unlink(probe.c_str());
}

// TrackFrame, with the frame's image file(s) named in the message of an error about its images
// (wrong size, wrong type: the System's messages name the field, not the file).
void TrackFrameNamingFiles(System& slam, SensorType sensor, const DatasetFrame& frame) {
  try {
    TrackFrame(slam, sensor, frame);
  } catch (const InvalidArgument& e) {
    std::string files = frame.image_path;
    if (!frame.second_path.empty()) files += " / " + frame.second_path;
    if (files.empty()) throw;
    throw DatasetError(DescribeProblem(files, "frame " + std::to_string(frame.index), e.what()));
  }
}

// Refuses, before anything runs, outputs that could not be written or must not be replaced:
// the default output when it exists (unless --overwrite), a folder, an output in a folder that
// cannot be written, two outputs naming the same file, and an output naming one of the inputs
// (vocabulary, settings, dataset files, model, loaded map): those are never replaced.
void CheckOutputs(const ExampleInfo& info, const ExampleArgs& args) {
  if (!args.output_named && !args.overwrite && PathExists(args.output)) {
    throw FileError(DescribeProblem(
        args.output, "default output",
        "exists and is not replaced; name the output with --output PATH, or pass --overwrite"));
  }
  const std::vector<std::pair<const char*, const std::string*>> outputs = {
      {"--output", &args.output},
      {"--keyframes", &args.keyframe_output},
      {"--summary", &args.summary_output},
      {"--save-map", &args.save_map},
      {"--map-ids", &args.map_ids_output}};
  std::vector<std::pair<std::string, std::string>> inputs;
  for (size_t i = 0; i < args.positional.size(); ++i) {
    inputs.emplace_back(i == 0 ? "VOCAB" : i == 1 ? "SETTINGS" : "dataset argument",
                        args.positional[i]);
  }
  if (!args.model.empty()) inputs.emplace_back("--model", args.model);
  if (!args.load_map.empty()) inputs.emplace_back("--load-map", args.load_map);
  for (size_t i = 0; i < outputs.size(); ++i) {
    const std::string& path = *outputs[i].second;
    const char* option = outputs[i].first;
    if (path.empty()) continue;
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
      throw FileError(DescribeProblem(path, option, "is a folder; name a file"));
    }
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
      throw FileError(DescribeProblem(path, option,
                                      "is not a regular file (a device such as /dev/null, a "
                                      "FIFO); it would be replaced, name a file"));
    }
    for (const auto& [what, in_path] : inputs) {
      if (SameFile(path, in_path)) {
        throw FileError(DescribeProblem(path, option,
                                        "is the " + what + " input of this run; refusing to "
                                        "replace it (name another output file)"));
      }
    }
    for (size_t j = i + 1; j < outputs.size(); ++j) {
      const std::string& other = *outputs[j].second;
      if (!other.empty() && SameFile(other, path)) {
        throw FileError(DescribeProblem(path, option,
                                        std::string("is also named by ") + outputs[j].first +
                                            "; one file cannot hold both"));
      }
    }
    RequireWritableFolder(path, option);
  }
  (void)info;
}

std::string FramesPerMapJson(const RunSummary& s) {
  std::string out;
  for (const auto& [id, count] : s.frames_per_map) {
    if (!out.empty()) out += ", ";
    out += "\"" + std::to_string(id) + "\": " + std::to_string(count);
  }
  return out;
}

std::string SummaryJson(const ExampleInfo& info, const ExampleArgs& args, const System& slam,
                        bool deterministic, TrajectoryFormat format, const RunSummary& s) {
  std::ostringstream o;
  o.precision(6);
  o << "{\n  \"schema\": \"dfslam_example_summary\",\n  \"version\": 1,\n"
    << "  \"program\": \"" << info.program << "\",\n"
    << "  \"sensor\": \"" << SensorTypeName(info.sensor) << "\",\n"
    << "  \"descriptor\": \"" << DescriptorTypeName(slam.descriptor_type()) << "\",\n"
    << "  \"descriptor_executor\": " << JsonString(s.descriptor) << ",\n"
    << "  \"deterministic\": " << (deterministic ? "true" : "false") << ",\n"
    << "  \"frames\": " << s.frames << ",\n  \"frames_tracked\": " << s.frames_tracked << ",\n"
    << "  \"frames_lost\": " << s.frames_lost << ",\n"
    << "  \"frames_rotation_only\": " << s.frames_rotation_only << ",\n"
    << "  \"tracked_ratio\": " << (s.frames > 0 ? double(s.frames_tracked) / s.frames : 0.0)
    << ",\n"
    << "  \"init_frame\": " << s.init_frame << ",\n  \"keyframes\": " << s.keyframes << ",\n"
    << "  \"map_points\": " << s.map_points << ",\n  \"resets\": " << s.resets << ",\n"
    << "  \"relocalizations\": " << s.relocalizations << ",\n"
    << "  \"loop_closing\": " << (args.loop_closing ? "true" : "false") << ",\n"
    << "  \"loops_detected\": " << s.loops_detected << ",\n"
    << "  \"loops_closed\": " << s.loops_closed << ",\n"
    << "  \"trajectory_poses\": " << s.trajectory_poses << ",\n"
    << "  \"frames_skipped\": " << s.frames_skipped << ",\n"
    << "  \"partial\": " << (s.partial ? "true" : "false") << ",\n"
    << "  \"stop_reason\": " << JsonString(s.stop_reason) << ",\n"
    << "  \"maps\": " << s.maps << ",\n  \"map_merges\": " << s.map_merges << ",\n"
    << "  \"frames_per_map\": {" << FramesPerMapJson(s) << "},\n"
    << "  \"no_map_reason\": " << JsonString(s.no_map_reason) << ",\n"
    << "  \"tracking_ms\": {\"median\": " << s.tracking_ms_median
    << ", \"mean\": " << s.tracking_ms_mean << ", \"p90\": " << s.tracking_ms_p90
    << ", \"max\": " << s.tracking_ms_max << "},\n"
    << "  \"extraction_ms\": {\"median\": " << s.extraction_ms_median
    << ", \"mean\": " << s.extraction_ms_mean << "},\n"
    << "  \"keyframe_flow\": {\"inserted\": " << s.keyframes_inserted
    << ", \"refused_busy\": " << s.keyframes_refused_busy
    << ", \"after_wait\": " << s.keyframes_after_wait << ", \"ba_interrupts\": " << s.ba_interrupts
    << ", \"tracker_wait_seconds\": " << s.tracker_wait_seconds
    << ", \"tracker_max_wait_seconds\": " << s.tracker_max_wait_seconds
    << ", \"processed\": " << s.keyframes_processed << ", \"culled\": " << s.keyframes_culled
    << ", \"rushed\": " << s.keyframes_rushed << ", \"local_ba_runs\": " << s.local_ba_runs
    << ", \"local_ba_interrupted\": " << s.local_ba_interrupted
    << ", \"local_ba_seconds\": " << s.local_ba_seconds << ", \"dropped\": " << s.keyframes_dropped
    << ", \"bad_point_links\": " << s.bad_point_links << "},\n"
    << "  \"total_seconds\": " << s.total_seconds << ",\n"
    << "  \"final_state\": \"" << s.final_state << "\",\n"
    << "  \"frames_in_sequence\": " << s.frames_in_sequence << ",\n"
    << "  \"realtime\": \"" << RealtimeModeName(args.realtime) << "\",\n"
    << "  \"frames_late\": " << s.frames_late << ",\n"
    << "  \"frames_dropped\": " << s.frames_dropped << ",\n"
    << "  \"max_lag_ms\": " << s.max_lag_ms << ",\n"
    << "  \"output\": " << JsonString(args.output) << ",\n"
    << "  \"output_format\": \"" << TrajectoryFormatName(format) << "\"\n}\n";
  return o.str();
}

void PrintSummary(const ExampleInfo& info, const ExampleArgs& args, TrajectoryFormat format,
                  const RunSummary& s) {
  std::printf("%s: done.\n", info.program);
  std::printf(
      "  frames %d, tracked %d (%.1f%%), rotation only %d, lost %d, init frame %d, resets %d\n",
      s.frames, s.frames_tracked, s.frames > 0 ? 100.0 * s.frames_tracked / s.frames : 0.0,
      s.frames_rotation_only, s.frames_lost, s.init_frame, s.resets);
  std::printf("  keyframes %d, map points %d, relocalizations %d, loops closed %d (detected %d)\n",
              s.keyframes, s.map_points, s.relocalizations, s.loops_closed, s.loops_detected);
  std::printf(
      "  keyframe flow: inserted %d, refused (mapper busy) %d, after wait %d, tracker waited "
      "%.2f s (max %.3f s); mapper processed %d, culled %d, rushed %d, local BA %d (%d cut "
      "short), dropped %d, bad point links %d\n",
      s.keyframes_inserted, s.keyframes_refused_busy, s.keyframes_after_wait,
      s.tracker_wait_seconds, s.tracker_max_wait_seconds, s.keyframes_processed, s.keyframes_culled,
      s.keyframes_rushed, s.local_ba_runs, s.local_ba_interrupted, s.keyframes_dropped,
      s.bad_point_links);
  std::printf("  maps %d, merges %d, poses per map:", s.maps, s.map_merges);
  for (const auto& [id, count] : s.frames_per_map) std::printf(" %d:%d", id, count);
  std::printf("\n");
  if (s.frames_skipped > 0) std::printf("  bad frames skipped: %d\n", s.frames_skipped);
  if (s.partial) std::printf("  PARTIAL RUN: stopped early: %s\n", s.stop_reason.c_str());
  if (s.init_frame < 0) {
    std::printf("  NO MAP: the system never initialised: %s\n",
                s.no_map_reason.empty() ? "no frame reached the initialiser"
                                        : s.no_map_reason.c_str());
  }
  std::printf(
      "  tracking time per frame [ms]: median %.2f, mean %.2f, max %.2f (feature extraction: "
      "median %.2f)\n",
      s.tracking_ms_median, s.tracking_ms_mean, s.tracking_ms_max, s.extraction_ms_median);
  std::printf("  frame loop %.1f s (image reading included)\n", s.total_seconds);
  if (args.realtime != RealtimeMode::kOff) {
    std::printf(
        "  real time (%s): %d of %d frames late (the tracker could not keep up), %d dropped, "
        "max lag %.1f ms\n",
        RealtimeModeName(args.realtime), s.frames_late, s.frames_in_sequence, s.frames_dropped,
        s.max_lag_ms);
  }
  std::printf("  descriptor: %s\n", s.descriptor.c_str());
  std::printf("  trajectory: %d poses, %s format, written to %s\n", s.trajectory_poses,
              TrajectoryFormatName(format), args.output.c_str());
  if (format == TrajectoryFormat::kKitti && s.trajectory_poses < s.frames) {
    std::printf(
        "  NOTE: %d frames have no pose; the KITTI file cannot say which (use --format tum)\n",
        s.frames - s.trajectory_poses);
  }
}

// True for the errors of one frame's input (unreadable, corrupt or missing image, wrong size or
// type, timestamp out of order), which --on-bad-frame skip passes over.
bool IsBadFrameError(const Error& e) {
  return dynamic_cast<const DatasetError*>(&e) != nullptr ||
         dynamic_cast<const FileError*>(&e) != nullptr;
}

void PrintProgress(size_t i, size_t n, const System& slam, int skipped) {
  const SystemStats st = slam.stats();
  std::fprintf(stderr,
               "  frame %zu / %zu: %s, tracked %d, rotation only %d, lost %d, keyframes %d, "
               "map points %d, maps %d, skipped %d, median %.1f ms\n",
               i + 1, n, TrackingStateName(slam.state()), st.frames_tracked,
               st.frames_rotation_only, st.frames_lost,
               st.num_keyframes, st.num_map_points, st.maps_created, skipped,
               st.tracking_ms.median);
}

// --realtime: a live camera's clock over the dataset's timestamps. Frame i is due at
// start + (t_i - t_0), start being the moment frame 0 is taken up. A frame is late when the
// tracker takes it up after the next frame was due (for the last frame: one period after its
// own time), i.e. a live camera would already have delivered a newer frame.
class FramePacer {
 public:
  FramePacer(RealtimeMode mode, const DatasetReader& reader, size_t n)
      : mode_(mode), reader_(reader), n_(n) {}

  // Before reading frame i: counts it late if it is; true when it is to be dropped.
  bool TakeUp(size_t i, RunSummary* s) {
    if (mode_ == RealtimeMode::kOff) return false;
    if (i == 0) {
      start_ = Clock::now();
      t0_ = reader_.timestamp(0);
      return false;
    }
    const double next_due = i + 1 < n_ ? reader_.timestamp(i + 1) - t0_
                                       : 2 * reader_.timestamp(i) - reader_.timestamp(i - 1) - t0_;
    if (SecondsSinceStart() <= next_due) return false;
    ++s->frames_late;
    if (mode_ != RealtimeMode::kDrop) return false;
    ++s->frames_dropped;
    return true;
  }

  // After reading frame i, before tracking it: sleeps until its time; records the lag.
  void WaitUntilDue(size_t i, RunSummary* s) {
    if (mode_ == RealtimeMode::kOff) return;
    const double due = reader_.timestamp(i) - t0_;
    const double early = due - SecondsSinceStart();
    if (early > 0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(early));
    } else {
      s->max_lag_ms = std::max(s->max_lag_ms, -1e3 * early);
    }
  }

 private:
  using Clock = std::chrono::steady_clock;
  double SecondsSinceStart() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }

  RealtimeMode mode_;
  const DatasetReader& reader_;
  size_t n_;
  Clock::time_point start_;
  double t0_ = 0.0;
};

// The frame loop. A bad frame is skipped with a warning (or rethrown with --on-bad-frame stop).
// A sequence whose every frame is bad is an error (naming the first), not an empty run.
void RunFrames(const ExampleInfo& info, const ExampleArgs& args, const DatasetReader& reader,
               size_t n, System& slam, RunSummary* s) {
  std::string first_bad;
  FramePacer pacer(args.realtime, reader, n);
  for (size_t i = 0; i < n; ++i) {
    try {
      if (pacer.TakeUp(i, s)) continue;
      const DatasetFrame frame = reader.Read(i);
      pacer.WaitUntilDue(i, s);
      TrackFrameNamingFiles(slam, info.sensor, frame);
    } catch (const Error& e) {
      if (args.stop_on_bad_frame || !IsBadFrameError(e)) throw;
      ++s->frames_skipped;
      if (first_bad.empty()) first_bad = e.what();
      std::fprintf(stderr, "%s: warning: frame %zu skipped: %s\n", info.program, i, e.what());
      if (static_cast<size_t>(s->frames_skipped) == n) {
        throw DatasetError("every frame (" + std::to_string(n) + ") was skipped as bad; the first: " +
                           first_bad);
      }
    }
    if (s->init_frame < 0 && slam.state() == TrackingState::kOk) {
      s->init_frame = static_cast<int>(i);
    }
    if (args.progress_every > 0 && ((i + 1) % args.progress_every == 0 || i + 1 == n)) {
      PrintProgress(i, n, slam, s->frames_skipped);
    }
  }
}

void FillSummary(const System& slam, RunSummary* s) {
  const SystemStats st = slam.stats();
  s->frames = st.frames;
  s->frames_tracked = st.frames_tracked;
  s->frames_lost = st.frames_lost;
  s->frames_rotation_only = st.frames_rotation_only;
  s->keyframes = st.num_keyframes;
  s->map_points = st.num_map_points;
  s->resets = st.num_resets;
  s->relocalizations = st.relocalizations;
  s->loops_detected = st.loops_detected;
  s->loops_closed = st.loops_closed;
  s->maps = st.maps_created;
  s->map_merges = st.map_merges;
  s->tracking_ms_median = st.tracking_ms.median;
  s->tracking_ms_mean = st.tracking_ms.mean;
  s->tracking_ms_max = st.tracking_ms.max;
  s->tracking_ms_p90 = st.tracking_ms.p90;
  s->extraction_ms_median = st.extraction_ms.median;
  s->extraction_ms_mean = st.extraction_ms.mean;
  s->keyframes_inserted = st.keyframes_inserted;
  s->keyframes_refused_busy = st.keyframes_refused_busy;
  s->keyframes_after_wait = st.keyframes_after_wait;
  s->ba_interrupts = st.ba_interrupts;
  s->tracker_wait_seconds = st.tracker_wait_seconds;
  s->tracker_max_wait_seconds = st.tracker_max_wait_seconds;
  s->keyframes_processed = st.keyframes_processed;
  s->keyframes_culled = st.keyframes_culled;
  s->keyframes_rushed = st.keyframes_rushed;
  s->local_ba_runs = st.local_ba_runs;
  s->local_ba_interrupted = st.local_ba_interrupted;
  s->local_ba_seconds = st.local_ba_seconds;
  s->keyframes_dropped = st.keyframes_dropped;
  s->bad_point_links = st.bad_point_links;
  s->descriptor = slam.descriptor_description();
  s->final_state = TrackingStateName(slam.state());
  const std::vector<int> map_ids = slam.FrameTrajectoryMapIds();
  s->trajectory_poses = static_cast<int>(map_ids.size());
  std::map<int, int> per_map;
  for (int id : map_ids) ++per_map[id];
  s->frames_per_map.assign(per_map.begin(), per_map.end());
  if (s->init_frame < 0) s->no_map_reason = slam.InitializationDiagnosis();
}

void WriteOutputs(const ExampleInfo& info, const ExampleArgs& args, TrajectoryFormat format,
                  const System& slam, bool deterministic, const RunSummary& s) {
  // The default name was checked before the run; named files may be replaced.
  slam.SaveTrajectory(args.output, format, /*overwrite=*/true);
  if (!args.keyframe_output.empty())
    slam.SaveKeyFrameTrajectory(args.keyframe_output, format, true);
  if (!args.map_ids_output.empty()) {
    WriteMapIds(args.map_ids_output, slam.FrameTrajectory(), slam.FrameTrajectoryMapIds());
  }
  if (!args.save_map.empty()) {
    slam.SaveMap(args.save_map, args.overwrite);  // after Shutdown(): an exact snapshot
    std::printf("  map saved to %s\n", args.save_map.c_str());
  }
  PrintSummary(info, args, format, s);
  if (!args.summary_output.empty()) {
    WriteFileAtomically(args.summary_output,
                        SummaryJson(info, args, slam, deterministic, format, s));
    std::printf("  summary written to %s\n", args.summary_output.c_str());
  }
}

}  // namespace

bool PathExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

std::string UsageText(const ExampleInfo& info) {
  std::string text = std::string("usage: ") + info.program + " " + info.synopsis + " [options]\n\n";
  text += info.description;
  text += "\npositional arguments:\n";
  text += info.positional_help;
  text += "\n";
  std::string options =
      Format(kOptionsHelp, info.default_output, TrajectoryFormatName(info.default_format));
  options.insert(options.find("  -h, --help"), kViewerOptionsHelp);
  return text + options;
}

std::optional<ExampleArgs> ParseExampleArgs(const ExampleInfo& info, int argc, char** argv) {
  ExampleArgs args;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    std::optional<std::string> inline_value;
    if (a.rfind("--", 0) == 0 && a.find('=') != std::string::npos) {
      inline_value = a.substr(a.find('=') + 1);
      a = a.substr(0, a.find('='));
    }
    auto value = [&]() -> std::string {
      if (inline_value) return *inline_value;
      if (i + 1 >= argc) throw InvalidArgument(a + " needs a value (try --help)");
      return argv[++i];
    };
    auto flag = [&]() {
      if (inline_value) throw InvalidArgument(a + " takes no value");
    };
    if (a == "-h" || a == "--help") {
      std::fputs(UsageText(info).c_str(), stdout);
      return std::nullopt;
    } else if (a == "--descriptor") {
      const std::string v = value();
      args.descriptor = ParseDescriptorType(v);
      if (!args.descriptor)
        throw InvalidArgument("--descriptor: expected orb, tfeat or onnx, got '" + v + "'");
    } else if (a == "--model") {
      args.model = value();
    } else if (a == "--deterministic") {
      flag();
      args.deterministic = true;
    } else if (a == "--no-loop-closing") {
      flag();
      args.loop_closing = false;
    } else if (a == "--output") {
      args.output = value();
      args.output_named = true;
      if (args.output.empty()) throw InvalidArgument("--output: empty path");
    } else if (a == "--overwrite") {
      flag();
      args.overwrite = true;
    } else if (a == "--format") {
      const std::string v = value();
      args.format = ParseTrajectoryFormat(v);
      if (!args.format)
        throw InvalidArgument("--format: expected tum, euroc or kitti, got '" + v + "'");
    } else if (a == "--keyframes") {
      args.keyframe_output = value();
    } else if (a == "--summary") {
      args.summary_output = value();
    } else if (a == "--max-frames") {
      args.max_frames = ParseCount(a, value());
    } else if (a == "--progress") {
      args.progress_every = ParseIntCount(a, value());
    } else if (a == "--load-map") {
      args.load_map = value();
      if (args.load_map.empty()) throw InvalidArgument("--load-map: empty path");
    } else if (a == "--save-map") {
      args.save_map = value();
      if (args.save_map.empty()) throw InvalidArgument("--save-map: empty path");
    } else if (a == "--localization") {
      flag();
      args.localization = true;
    } else if (a == "--on-bad-frame") {
      const std::string v = value();
      if (v != "skip" && v != "stop")
        throw InvalidArgument("--on-bad-frame: expected skip or stop, got '" + v + "'");
      args.stop_on_bad_frame = v == "stop";
    } else if (a == "--realtime") {
      const std::string v = inline_value.value_or("wait");
      if (v != "wait" && v != "drop")
        throw InvalidArgument(
            "--realtime: expected --realtime, --realtime=wait or --realtime=drop, got '" + v + "'");
      args.realtime = v == "drop" ? RealtimeMode::kDrop : RealtimeMode::kWait;
    } else if (a == "--map-ids") {
      args.map_ids_output = value();
      if (args.map_ids_output.empty()) throw InvalidArgument("--map-ids: empty path");
    } else if (ParseViewerOption(argc, argv, &i, &args.viewer)) {
    } else if (a.size() > 1 && a[0] == '-') {
      throw InvalidArgument("unknown option '" + a + "' (try --help)");
    } else {
      args.positional.push_back(a);
    }
  }
  bool count_ok = false;
  for (size_t n : info.positional_counts) count_ok = count_ok || args.positional.size() == n;
  if (!count_ok) {
    throw InvalidArgument("expected " + JoinCounts(info.positional_counts) +
                          " positional arguments (" + info.synopsis + "), got " +
                          std::to_string(args.positional.size()) + " (try --help)");
  }
  for (size_t i = 0; i < args.positional.size(); ++i) {
    if (args.positional[i].empty()) {
      throw InvalidArgument("positional argument " + std::to_string(i + 1) + " (" +
                            info.synopsis + ") is empty (try --help)");
    }
  }
  args.vocabulary = args.positional[0];
  args.settings = args.positional[1];
  if (!args.output_named) args.output = info.default_output;
  return args;
}

RunSummary RunExample(const ExampleInfo& info, const ExampleArgs& args,
                      const DatasetReader& reader) {
  CheckOutputs(info, args);
  const TrajectoryFormat format = args.format.value_or(info.default_format);
  SystemOptions options;
  options.settings_path = args.settings;
  options.vocabulary_path = args.vocabulary;
  options.sensor = info.sensor;
  options.descriptor = args.descriptor;
  options.descriptor_model = args.model;
  if (args.deterministic) options.deterministic = true;
  options.loop_closing = args.loop_closing;
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument(why);

  const size_t n =
      args.max_frames > 0 ? std::min<size_t>(reader.size(), args.max_frames) : reader.size();
  if (n == 0) {
    throw DatasetError(DescribeProblem(args.positional.back(), "",
                                       "the sequence has no frames (empty frame list)"));
  }
  // Map files (docs/map_format.md): an existing --save-map file is refused before the run.
  if (!args.save_map.empty() && !args.overwrite && PathExists(args.save_map)) {
    throw FileError(DescribeProblem(args.save_map, "--save-map",
                                    "exists and is not replaced; pass --overwrite to replace it"));
  }
  const std::unique_ptr<viewer::Viewer> live = StartViewer(args.viewer);  // before the System
  System slam(options);
  if (live != nullptr) slam.SetObserver(live.get());
  if (!args.load_map.empty()) slam.LoadMap(args.load_map);
  if (args.localization) slam.ActivateLocalizationMode();
  if (!args.model.empty() && IsBinaryDescriptor(slam.descriptor_type())) {
    std::fprintf(stderr, "%s: warning: --model %s is not used: the descriptor is %s\n",
                 info.program, args.model.c_str(), DescriptorTypeName(slam.descriptor_type()));
  }
  const bool deterministic = args.deterministic || slam.settings().deterministic;
  std::printf("%s: %zu frames (of %zu), %s, descriptor %s, vocabulary %s, deterministic %s%s%s\n",
              info.program, n, reader.size(), SensorTypeName(info.sensor),
              slam.descriptor_description().c_str(), args.vocabulary.c_str(), YesNo(deterministic),
              args.localization ? ", localization only" : "",
              args.realtime == RealtimeMode::kOff    ? ""
              : args.realtime == RealtimeMode::kWait ? ", real time"
                                                     : ", real time (drop)");
  std::fflush(stdout);

  RunSummary s;
  s.frames_in_sequence = static_cast<int>(n);
  Timer total;
  try {
    RunFrames(info, args, reader, n, slam, &s);
  } catch (const Error& e) {
    if (slam.stats().frames == 0) throw;  // nothing processed: nothing to save
    s.partial = true;
    s.stop_reason = e.what();
  }
  slam.Shutdown();
  s.total_seconds = total.ElapsedSeconds();
  FillSummary(slam, &s);
  WriteOutputs(info, args, format, slam, deterministic, s);
  if (s.partial) {
    throw DatasetError("stopped after " + std::to_string(s.frames) + " frames: " + s.stop_reason +
                       "; the outputs hold the frames before it (partial run)");
  }
  WaitWithViewer(args.viewer, live.get());
  return s;
}

int ExampleMain(const ExampleInfo& info, int argc, char** argv, const ReaderFactory& make_reader) {
  InitLogging(argv[0]);
  try {
    const std::optional<ExampleArgs> args = ParseExampleArgs(info, argc, argv);
    if (!args) return 0;
    const std::unique_ptr<DatasetReader> reader = make_reader(*args);
    RunExample(info, *args, *reader);
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", info.program, e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: unexpected error: %s\n", info.program, e.what());
    return 1;
  }
}

TimesFileReader::TimesFileReader(const std::string& left_folder, const std::string& right_folder,
                                 const std::string& times_file)
    : left_folder_(left_folder), right_folder_(right_folder) {
  RequireDirectory(left_folder_, right_folder_.empty() ? "image folder" : "left image folder");
  if (!right_folder_.empty()) RequireDirectory(right_folder_, "right image folder");
  RequireFile(times_file, "timestamps file");
  std::ifstream in(times_file);
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const size_t last = line.find_last_not_of(" \t\r");
    const std::string token = line.substr(first, last - first + 1);
    int64_t ns = 0;
    if (!ParseInt64(token, &ns) || ns < 0) {
      throw DatasetError(
          DescribeProblem(times_file, "line " + std::to_string(line_number),
                          "expected one integer nanosecond timestamp, got '" + token + "'"));
    }
    if (!timestamps_ns_.empty() && ns <= timestamps_ns_.back()) {
      throw DatasetError(DescribeProblem(times_file, "line " + std::to_string(line_number),
                                         "timestamps must strictly increase"));
    }
    timestamps_ns_.push_back(ns);
  }
  if (timestamps_ns_.empty()) throw DatasetError(DescribeProblem(times_file, "", "no timestamps"));
  // Every listed image must exist: checked now (a stat per frame) rather than at the frame, so
  // that a long run does not fail near its end.
  for (size_t i = 0; i < timestamps_ns_.size(); ++i) {
    const std::string name = std::to_string(timestamps_ns_[i]) + ".png";
    for (const std::string* folder : {&left_folder_, &right_folder_}) {
      if (folder->empty()) continue;
      const std::string path = JoinPath(*folder, name);
      if (!PathExists(path)) {
        throw DatasetError(DescribeProblem(
            path, "", "does not exist (listed by " + times_file + ", frame " + std::to_string(i) +
                          ")"));
      }
    }
  }
}

double TimesFileReader::timestamp(size_t i) const {
  CheckIndex(i, "TimesFileReader::timestamp");
  return NanosecondsToSeconds(timestamps_ns_[i]);
}

DatasetFrame TimesFileReader::Read(size_t i) const {
  CheckIndex(i, "TimesFileReader::Read");
  DatasetFrame frame;
  frame.index = i;
  frame.timestamp = NanosecondsToSeconds(timestamps_ns_[i]);
  const std::string name = std::to_string(timestamps_ns_[i]) + ".png";
  frame.image_path = JoinPath(left_folder_, name);
  frame.image = ReadDatasetImage(frame.image_path, right_folder_.empty() ? "image" : "left image");
  if (!right_folder_.empty()) {
    frame.second_path = JoinPath(right_folder_, name);
    frame.second = ReadDatasetImage(frame.second_path, "right image");
  }
  return frame;
}

}  // namespace dfslam::examples
