// Shared driver of the example binaries (mono_tum, rgbd_tum, mono_euroc, stereo_euroc,
// mono_kitti, stereo_kitti): command-line parsing with the ORB-SLAM2 positional arguments plus our
// options, --help, the frame loop over a dfslam::DatasetReader into dfslam::System, progress and
// timing report, trajectory output that never replaces a file the user did not name, and the
// error handling of main() (a dfslam::Error is printed and the program exits with status 1).
//
// Each example is then a table (ExampleInfo) and a function that opens its dataset reader:
//
//   int main(int argc, char** argv) {
//     return dfslam::examples::ExampleMain(kInfo, argc, argv, [](const ExampleArgs& args) {
//       return
//       std::make_unique<dfslam::TumReader>(dfslam::TumReader::Monocular(args.positional[2]));
//     });
//   }
//
// docs/examples.md documents every option and output.
#ifndef DFSLAM_EXAMPLES_EXAMPLE_COMMON_H_
#define DFSLAM_EXAMPLES_EXAMPLE_COMMON_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/io/datasets.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/util/types.h"
#include "example_viewer.h"

namespace dfslam::examples {

// What one example binary is. Static tables, one per binary.
struct ExampleInfo {
  const char* program = "";  // binary name, prefix of every message
  SensorType sensor = SensorType::kMonocular;
  const char* synopsis = "";  // positional part of the usage line, e.g. "VOCAB SETTINGS SEQUENCE"
  const char* description = "";      // one paragraph: what the example runs on
  const char* positional_help = "";  // one line per positional argument (VOCAB, SETTINGS included)
  // Accepted numbers of positional arguments (VOCAB and SETTINGS included), e.g. {3} or {3, 4}.
  std::vector<size_t> positional_counts;
  TrajectoryFormat default_format = TrajectoryFormat::kTum;  // trajectory format of the dataset
  const char* default_output = "CameraTrajectory.txt";       // file name when --output is absent
};

// --realtime: how frames are fed to the System.
enum class RealtimeMode {
  kOff,   // as fast as the System takes them (default)
  kWait,  // at the dataset's timestamps: sleep until a frame's time; late frames still run
  kDrop,  // the same, and a frame whose successor's time has already come is dropped
};

// The parsed command line.
struct ExampleArgs {
  std::vector<std::string> positional;       // all positional arguments, VOCAB first
  std::string vocabulary;                    // positional[0]
  std::string settings;                      // positional[1]
  std::optional<DescriptorType> descriptor;  // --descriptor (overrides Descriptor.type)
  std::string model;                         // --model (overrides Descriptor.model; "" = keep)
  bool deterministic = false;                // --deterministic (else System.deterministic decides)
  bool loop_closing = true;                  // false with --no-loop-closing
  std::string output;                        // --output, or the default name
  bool output_named = false;                 // --output was given
  std::optional<TrajectoryFormat> format;    // --format (else the dataset's format)
  std::string keyframe_output;               // --keyframes ("" = not written)
  std::string summary_output;                // --summary JSON ("" = not written)
  bool overwrite = false;                    // --overwrite: the default output may be replaced
  int64_t max_frames = 0;                    // --max-frames (0 = all)
  int progress_every = 100;                  // --progress N (0 = none)
  std::string load_map;                      // --load-map: start from a saved map ("" = none)
  std::string save_map;                      // --save-map: save the map at the end ("" = none)
  bool localization = false;                 // --localization: localization-only mode
  // --on-bad-frame skip|stop: a frame whose image cannot be read or is unusable (corrupt,
  // missing, wrong size or type, timestamp out of order) is skipped with a warning (default), or
  // ends the run (stop; the outputs up to that frame are still written, marked partial).
  bool stop_on_bad_frame = false;
  std::string map_ids_output;  // --map-ids: the map id of every trajectory pose ("" = not written)
  RealtimeMode realtime = RealtimeMode::kOff;  // --realtime[=wait|drop]
  ViewerArgs viewer;                           // --viewer, --viewer-bind, --viewer-wait
};

// The --help text of an example (every option documented).
std::string UsageText(const ExampleInfo& info);

// Parses argv. Returns nullopt after printing the usage for -h / --help. Throws InvalidArgument
// naming the option for anything malformed or a wrong number of positional arguments.
std::optional<ExampleArgs> ParseExampleArgs(const ExampleInfo& info, int argc, char** argv);

// What a run did (also written as JSON by --summary).
struct RunSummary {
  int frames = 0;            // frames passed to the System
  int frames_tracked = 0;    // frames that ended in TrackingState::kOk
  int frames_lost = 0;       // frames that ended in kLost
  int frames_rotation_only = 0;  // monocular frames that ended in kRotationOnly (with a pose)
  int init_frame = -1;       // index of the first frame that ended in kOk (-1: never)
  int keyframes = 0;         // at the end of the run
  int map_points = 0;        // at the end of the run
  int resets = 0;            // resets carried out by the System
  int relocalizations = 0;   // frames relocalized after tracking was lost
  int loops_detected = 0;    // verified loops (accepted Sim3)
  int loops_closed = 0;      // loop corrections carried out
  int trajectory_poses = 0;  // poses written to the trajectory file
  int frames_skipped = 0;    // bad frames skipped (--on-bad-frame skip)
  bool partial = false;      // the run stopped early on an error; outputs hold the frames before it
  std::string stop_reason;   // the error that stopped a partial run
  int maps = 0;              // maps made during the run (the first included; merged ones too)
  int map_merges = 0;        // maps merged into another one on recognising a place
  std::vector<std::pair<int, int>> frames_per_map;  // (map id, trajectory poses) at the end
  std::string no_map_reason;                        // why no map was made, when init_frame is -1
  // SystemStats::tracking_ms: the whole Track* call (extraction, tracking and, in deterministic
  // mode, the inline local mapping).
  double tracking_ms_median = 0.0, tracking_ms_mean = 0.0, tracking_ms_max = 0.0;
  double tracking_ms_p90 = 0.0;
  double extraction_ms_median = 0.0, extraction_ms_mean = 0.0;  // feature extraction part
  // TrackingStateName of the state after the last frame ("ok": still tracking at the end).
  std::string final_state;
  int frames_in_sequence = 0;  // frames of the dataset considered (up to --max-frames)
  // --realtime: frames the tracker could not keep up with (taken up only after the next frame's
  // time had come), frames of those dropped (--realtime=drop), and the largest delay between a
  // frame's time and the moment it was passed to the System.
  int frames_late = 0;
  int frames_dropped = 0;
  double max_lag_ms = 0.0;
  double total_seconds = 0.0;  // whole frame loop, image reading included
  std::string descriptor;      // System::descriptor_description() (executor, precision)
  // SystemStats' keyframe flow (tracker: inserted / refused busy / after wait / BA interrupts /
  // wait seconds; mapper: processed / culled / rushed / BA runs / BA interrupted / dropped).
  int keyframes_inserted = 0, keyframes_refused_busy = 0, keyframes_after_wait = 0;
  int ba_interrupts = 0;
  double tracker_wait_seconds = 0.0, tracker_max_wait_seconds = 0.0;
  int keyframes_processed = 0, keyframes_culled = 0, keyframes_rushed = 0;
  int local_ba_runs = 0, local_ba_interrupted = 0, keyframes_dropped = 0, bad_point_links = 0;
  double local_ba_seconds = 0.0;
};

// Runs the System of `args` over the frames of `reader` (up to --max-frames), prints progress
// every --progress frames and the summary at the end, writes the trajectory (and the keyframe
// trajectory / summary JSON when asked). Bad frames are skipped or stop the run as
// --on-bad-frame says. Throws dfslam::Error subclasses; an error after the first frame still
// writes every output for the frames before it (the summary says partial) and is then rethrown
// with a message saying so.
RunSummary RunExample(const ExampleInfo& info, const ExampleArgs& args,
                      const DatasetReader& reader);

// Opens the dataset of an example from its parsed arguments.
using ReaderFactory = std::function<std::unique_ptr<DatasetReader>(const ExampleArgs&)>;

// The whole main(): logging, parsing, reader, RunExample; prints "<program>: error: <message>"
// and returns 1 on any error, 0 on success (and for --help).
int ExampleMain(const ExampleInfo& info, int argc, char** argv, const ReaderFactory& make_reader);

// ORB-SLAM2's EuRoC invocation: image folder(s) holding <ns>.png and a timestamps file with one
// integer nanosecond timestamp per line ('#' comments and blank lines ignored; strictly
// increasing), such as the timestamps.txt that dfslam_synth writes or ORB-SLAM2's
// EuRoC_TimeStamps/*.txt. Stereo when `right_folder` is not empty. Images are read on demand.
class TimesFileReader final : public DatasetReader {
 public:
  // Throws FileError for a missing folder or file, DatasetError for a malformed line (naming the
  // file and the line number).
  TimesFileReader(const std::string& left_folder, const std::string& right_folder,
                  const std::string& times_file);

  SensorType sensor() const override {
    return right_folder_.empty() ? SensorType::kMonocular : SensorType::kStereo;
  }
  size_t size() const override { return timestamps_ns_.size(); }
  double timestamp(size_t i) const override;
  DatasetFrame Read(size_t i) const override;

 private:
  std::string left_folder_, right_folder_;
  std::vector<int64_t> timestamps_ns_;
};

// True when `path` names an existing file or folder.
bool PathExists(const std::string& path);

}  // namespace dfslam::examples

#endif  // DFSLAM_EXAMPLES_EXAMPLE_COMMON_H_
