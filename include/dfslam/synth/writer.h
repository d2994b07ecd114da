// Writes rendered sequences in the folder layouts of the real datasets (TUM RGB-D and EuRoC MAV),
// so that the same readers and example programs run on rendered and on real data, plus an
// ORB-SLAM2-format settings file for the rendered camera. The formats are described in
// docs/synth.md.
#ifndef DFSLAM_SYNTH_WRITER_H_
#define DFSLAM_SYNTH_WRITER_H_

#include <cstdint>
#include <functional>
#include <string>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/synth/sequence.h"

namespace dfslam::synth {

// Called after each written frame with (frames done, total frames).
using ProgressCallback = std::function<void(int done, int total)>;

struct WriteOptions {
  // Allow writing into an existing non-empty folder: files of the same name are replaced, nothing
  // is deleted. Without it such a folder is refused (never destroy user data).
  bool overwrite = false;
  int png_compression = 1;  // zlib level of the PNGs, 0 (fastest, largest) .. 9
  bool Check(std::string* why) const;
};

// Renders all frames of `spec` and writes them in spec.layout under `folder` (created if needed),
// with `settings.yaml` next to them. Throws FileError if the folder exists and is not empty (unless
// options.overwrite) or on any write failure, InvalidArgument for an invalid spec or options.
void RenderSequenceToFolder(const SequenceSpec& spec, const std::string& folder,
                            const WriteOptions& options,
                            const ProgressCallback& progress = nullptr);

// ORB-SLAM2-format settings (%YAML:1.0) for the spec's camera: Camera.*, ThDepth, DepthMapFactor
// (when depth is written), ORBextractor.* and Viewer.* with ORB-SLAM2's defaults, and identity
// LEFT/RIGHT rectification for stereo.
std::string MakeOrbSlamSettings(const SequenceSpec& spec);

// EuRoC sensor.yaml of a rectified pinhole camera (distortion coefficients all zero).
std::string MakeEurocSensorYaml(const Camera& camera, const Rigid3d& body_from_sensor,
                                double rate_hz, const std::string& comment);

// TUM timestamp text of a nanosecond time: seconds with 6 decimals ("1305031102.175304").
std::string FormatTumTimestamp(int64_t timestamp_ns);

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_WRITER_H_
