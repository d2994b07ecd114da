#include "dfslam/synth/writer.h"

#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <future>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"

namespace dfslam::synth {
namespace {

std::string Format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* fmt, ...) {
  char buffer[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buffer, sizeof(buffer), fmt, args);
  va_end(args);
  return buffer;
}

// A real number as YAML readers expect it: always with a decimal point ("525.0", not "525"), so
// that cv::FileNode::isReal() holds.
std::string Real(double v) {
  std::string s = Format("%.10g", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

void WritePng(const std::string& path, const cv::Mat& image, int compression) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, compression});
  } catch (const cv::Exception& e) {
    throw FileError(DescribeProblem(path, "", std::string("cannot write PNG: ") + e.what()));
  }
  if (!ok) throw FileError(DescribeProblem(path, "", "cannot write PNG"));
}

// Keeps consecutive quaternions in the same hemisphere (q and -q are the same rotation).
Eigen::Quaterniond Continuous(const Eigen::Quaterniond& q, Eigen::Quaterniond* previous) {
  Eigen::Quaterniond r = q.normalized();
  if (previous->coeffs().dot(r.coeffs()) < 0.0) r.coeffs() *= -1.0;
  *previous = r;
  return r;
}

std::string Matrix(const char* name, int rows, int cols, const std::vector<double>& data) {
  std::string s = Format("%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: [",
                         name, rows, cols);
  for (size_t i = 0; i < data.size(); ++i) s += (i == 0 ? "" : ", ") + Real(data[i]);
  return s + "]\n";
}

// Text files of the layouts, filled frame by frame.
struct Listings {
  std::string rgb, depth, associations, groundtruth;  // TUM
  std::string cam0, cam1, depth0, state, timestamps;  // EuRoC
};

std::string Header(const SequenceSpec& spec) {
  return Format("# synthetic sequence '%s' rendered by dfslam_synth, seed %" PRIu64 ", %d frames\n",
                spec.name.c_str(), spec.seed, spec.num_frames);
}

void WriteTumFrame(const SyntheticSequence& seq, const SyntheticFrame& f, const std::string& folder,
                   const WriteOptions& options, Listings& l, Eigen::Quaterniond* previous) {
  const std::string ts = FormatTumTimestamp(f.timestamp_ns);
  const std::string rgb = "rgb/" + ts + ".png", depth = "depth/" + ts + ".png";
  std::thread depth_writer(
      [&] { WritePng(JoinPath(folder, depth), f.depth_tum, options.png_compression); });
  try {
    WritePng(JoinPath(folder, rgb), f.image, options.png_compression);
  } catch (...) {
    depth_writer.join();
    throw;
  }
  depth_writer.join();
  l.rgb += ts + " " + rgb + "\n";
  l.depth += ts + " " + depth + "\n";
  l.associations += ts + " " + rgb + " " + ts + " " + depth + "\n";
  const Eigen::Quaterniond q = Continuous(f.world_from_cam.rotation, previous);
  const Eigen::Vector3d& p = f.world_from_cam.translation;
  l.groundtruth += Format("%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", ts.c_str(), p.x(), p.y(),
                          p.z(), q.x(), q.y(), q.z(), q.w());
}

void WriteEurocFrame(const SyntheticSequence& seq, const SyntheticFrame& f,
                     const std::string& folder, const WriteOptions& options, Listings& l,
                     Eigen::Quaterniond* previous) {
  const SequenceSpec& spec = seq.spec();
  const std::string name = Format("%" PRId64 ".png", f.timestamp_ns);
  std::vector<std::thread> writers;
  std::vector<std::exception_ptr> errors(3);
  auto write = [&](int k, const std::string& path, const cv::Mat& image) {
    writers.emplace_back([&errors, k, path, &image, &options] {
      try {
        WritePng(path, image, options.png_compression);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    });
  };
  write(0, JoinPath(folder, "mav0/cam0/data/" + name), f.image);
  if (spec.stereo) write(1, JoinPath(folder, "mav0/cam1/data/" + name), f.right_image);
  if (spec.write_depth) write(2, JoinPath(folder, "mav0/depth0/data/" + name), f.depth_tum);
  for (std::thread& t : writers) t.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  const std::string line = Format("%" PRId64 ",%s\n", f.timestamp_ns, name.c_str());
  l.cam0 += line;
  if (spec.stereo) l.cam1 += line;
  if (spec.write_depth) l.depth0 += line;
  l.timestamps += Format("%" PRId64 "\n", f.timestamp_ns);
  // Ground truth of the body: world_from_body = world_from_cam0 * cam0_from_body; its velocity by
  // a central difference of the analytic trajectory (error ~1e-9 m/s).
  const Rigid3d cam0_from_body = spec.body_from_cam0.Inverse();
  const double t = spec.FrameTime(f.index), h = 1e-4;
  const Rigid3d world_from_body = f.world_from_cam * cam0_from_body;
  const Eigen::Vector3d v = ((seq.motion().WorldFromCam(t + h) * cam0_from_body).translation -
                             (seq.motion().WorldFromCam(t - h) * cam0_from_body).translation) /
                            (2.0 * h);
  const Eigen::Quaterniond q = Continuous(world_from_body.rotation, previous);
  const Eigen::Vector3d& p = world_from_body.translation;
  l.state +=
      Format("%" PRId64 ",%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,0,0,0,0,0,0\n",
             f.timestamp_ns, p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), v.x(), v.y(), v.z());
}

void WriteListings(const SequenceSpec& spec, const std::string& folder, const Listings& l) {
  const std::string header = Header(spec);
  if (spec.layout == DatasetLayout::kTum) {
    WriteFileAtomically(JoinPath(folder, "rgb.txt"),
                        "# color images\n" + header + "# timestamp filename\n" + l.rgb);
    WriteFileAtomically(JoinPath(folder, "depth.txt"),
                        "# depth maps\n" + header + "# timestamp filename\n" + l.depth);
    WriteFileAtomically(JoinPath(folder, "associations.txt"), l.associations);
    WriteFileAtomically(JoinPath(folder, "groundtruth.txt"),
                        "# ground truth trajectory\n" + header +
                            "# timestamp tx ty tz qx qy qz qw\n" + l.groundtruth);
    return;
  }
  const std::string csv_header = "#timestamp [ns],filename\n";
  WriteFileAtomically(JoinPath(folder, "mav0/cam0/data.csv"), csv_header + l.cam0);
  if (spec.stereo) WriteFileAtomically(JoinPath(folder, "mav0/cam1/data.csv"), csv_header + l.cam1);
  if (spec.write_depth)
    WriteFileAtomically(JoinPath(folder, "mav0/depth0/data.csv"), csv_header + l.depth0);
  WriteFileAtomically(JoinPath(folder, "timestamps.txt"), l.timestamps);
  WriteFileAtomically(
      JoinPath(folder, "mav0/state_groundtruth_estimate0/data.csv"),
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
      "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
      "b_a_RS_S_z [m s^-2]\n" +
          l.state);
  const std::string comment =
      "synthetic " + spec.name + " (dfslam_synth, rectified, no distortion)";
  WriteFileAtomically(
      JoinPath(folder, "mav0/cam0/sensor.yaml"),
      MakeEurocSensorYaml(spec.camera, spec.body_from_cam0, spec.rate_hz, comment + ", left"));
  if (spec.stereo) {
    const Rigid3d cam0_from_cam1(Eigen::Quaterniond::Identity(),
                                 Eigen::Vector3d(spec.camera.Baseline(), 0, 0));
    WriteFileAtomically(JoinPath(folder, "mav0/cam1/sensor.yaml"),
                        MakeEurocSensorYaml(spec.camera, spec.body_from_cam0 * cam0_from_cam1,
                                            spec.rate_hz, comment + ", right"));
  }
}

}  // namespace

bool WriteOptions::Check(std::string* why) const {
  if (png_compression < 0 || png_compression > 9) {
    if (why != nullptr) *why = "png_compression must be in [0, 9]";
    return false;
  }
  return true;
}

std::string FormatTumTimestamp(int64_t timestamp_ns) {
  const int64_t micros = (timestamp_ns + 500) / 1000;
  return Format("%" PRId64 ".%06" PRId64, micros / 1000000, micros % 1000000);
}

std::string MakeEurocSensorYaml(const Camera& camera, const Rigid3d& body_from_sensor,
                                double rate_hz, const std::string& comment) {
  const Eigen::Matrix4d t = body_from_sensor.ToMatrix();
  std::string s =
      "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: " + comment +
      "\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      s += Real(t(r, c)) + (r == 3 && c == 3 ? "]\n" : (c == 3 ? ",\n         " : ", "));
    }
  }
  s += Format(
      "\n# Camera specific definitions.\nrate_hz: %g\nresolution: [%d, %d]\ncamera_model: "
      "pinhole\n",
      rate_hz, camera.width, camera.height);
  s += "intrinsics: [" + Real(camera.fx) + ", " + Real(camera.fy) + ", " + Real(camera.cx) + ", " +
       Real(camera.cy) + "] #fu, fv, cu, cv\n";
  s += "distortion_model: radial-tangential\ndistortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n";
  return s;
}

std::string MakeOrbSlamSettings(const SequenceSpec& spec) {
  const Camera& c = spec.camera;
  const bool stereo = spec.stereo;
  std::string s =
      "%YAML:1.0\n\n" + Header(spec) +
      "# ORB-SLAM2 settings for the rendered camera (rectified pinhole, no distortion).\n\n";
  s += "Camera.fx: " + Real(c.fx) + "\nCamera.fy: " + Real(c.fy) + "\nCamera.cx: " + Real(c.cx) +
       "\nCamera.cy: " + Real(c.cy) + "\n\n";
  s += "Camera.k1: 0.0\nCamera.k2: 0.0\nCamera.p1: 0.0\nCamera.p2: 0.0\nCamera.k3: 0.0\n\n";
  s += Format("Camera.width: %d\nCamera.height: %d\n\n", c.width, c.height);
  s += "# Camera frames per second\nCamera.fps: " + Real(spec.rate_hz) + "\n\n";
  s += "# stereo baseline times fx\nCamera.bf: " + Real(c.bf) + "\n\n";
  s += "# Color order of the images (0: BGR, 1: RGB. It is ignored if images are "
       "grayscale)\nCamera.RGB: 1\n\n";
  s += Format("# Close/Far threshold. Baseline times.\nThDepth: %.1f\n\n", stereo ? 35.0 : 40.0);
  if (spec.layout == DatasetLayout::kTum || spec.write_depth) {
    s += Format("# Depth map values factor\nDepthMapFactor: %.1f\n\n", c.depth_map_factor);
  }
  if (stereo) {
    const std::vector<double> k = {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1};
    const std::vector<double> r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const std::vector<double> d = {0, 0, 0, 0, 0};
    s += "# Stereo rectification: the rendered images are already rectified (identity).\n";
    for (const char* side : {"LEFT", "RIGHT"}) {
      const std::string p = side;
      s += Format("%s.height: %d\n%s.width: %d\n", side, c.height, side, c.width);
      s += Matrix((p + ".D").c_str(), 1, 5, d) + Matrix((p + ".K").c_str(), 3, 3, k) +
           Matrix((p + ".R").c_str(), 3, 3, r);
      const double tx = p == "LEFT" ? 0.0 : -c.bf;
      s += Matrix((p + ".P").c_str(), 3, 4, {c.fx, 0, c.cx, tx, 0, c.fy, c.cy, 0, 0, 0, 1, 0});
    }
    s += "\n";
  }
  s +=
      Format("ORBextractor.nFeatures: %d\nORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 8\n",
             stereo ? 1200 : 1000);
  s += "ORBextractor.iniThFAST: 20\nORBextractor.minThFAST: 7\n\n";
  s += "Viewer.KeyFrameSize: 0.05\nViewer.KeyFrameLineWidth: 1\nViewer.GraphLineWidth: "
       "0.9\nViewer.PointSize: 2\n"
       "Viewer.CameraSize: 0.08\nViewer.CameraLineWidth: 3\nViewer.ViewpointX: "
       "0\nViewer.ViewpointY: -0.7\n"
       "Viewer.ViewpointZ: -1.8\nViewer.ViewpointF: 500\n";
  return s;
}

void RenderSequenceToFolder(const SequenceSpec& spec, const std::string& folder,
                            const WriteOptions& options, const ProgressCallback& progress) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("WriteOptions: " + why);
  if (!spec.Check(&why)) throw InvalidArgument("synthetic sequence '" + spec.name + "': " + why);
  PrepareOutputFolder(folder, options.overwrite,
                      "choose a new folder, or allow it with --overwrite / WriteOptions::overwrite");
  const SyntheticSequence sequence(spec);
  const bool tum = spec.layout == DatasetLayout::kTum;
  if (tum) {
    MakeDirectories(JoinPath(folder, "rgb"));
    MakeDirectories(JoinPath(folder, "depth"));
  } else {
    MakeDirectories(JoinPath(folder, "mav0/cam0/data"));
    if (spec.stereo) MakeDirectories(JoinPath(folder, "mav0/cam1/data"));
    if (spec.write_depth) MakeDirectories(JoinPath(folder, "mav0/depth0/data"));
    MakeDirectories(JoinPath(folder, "mav0/state_groundtruth_estimate0"));
  }
  Listings listings;
  Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
  // Frame i is written (PNG encoding) while frame i + 1 renders; at most one write is pending,
  // so the listings are still appended in frame order.
  std::future<void> pending;
  for (int i = 0; i < spec.num_frames; ++i) {
    auto frame = std::make_shared<const SyntheticFrame>(sequence.RenderFrame(i));
    if (pending.valid()) {
      pending.get();  // rethrows a write error
      if (progress) progress(i, spec.num_frames);
    }
    pending = std::async(std::launch::async, [&, frame] {
      if (tum) {
        WriteTumFrame(sequence, *frame, folder, options, listings, &previous);
      } else {
        WriteEurocFrame(sequence, *frame, folder, options, listings, &previous);
      }
    });
  }
  if (pending.valid()) {
    pending.get();
    if (progress) progress(spec.num_frames, spec.num_frames);
  }
  WriteListings(spec, folder, listings);
  WriteFileAtomically(JoinPath(folder, "settings.yaml"), MakeOrbSlamSettings(spec));
}

}  // namespace dfslam::synth
