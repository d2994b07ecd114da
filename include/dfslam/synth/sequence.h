// Rendered sequences with exact ground truth: a SequenceSpec fully defines one (scene, camera,
// trajectory, photometric effects, frame count and rate, seed); SyntheticSequence renders its
// frames on demand; the named suite provides the sequences used by tests and benchmarks.
//
//   SequenceSpec spec = GetSuiteSequence("tum_handheld");
//   spec.num_frames = 60;                        // any field may be changed before building
//   SyntheticSequence sequence(spec);            // builds the scene (textures) and the trajectory
//   SyntheticFrame f = sequence.RenderFrame(0);  // image, depth, pose, timestamp
//
// Everything is deterministic in the spec (seed included): the same spec gives the same bytes,
// whatever the number of threads.
#ifndef DFSLAM_SYNTH_SEQUENCE_H_
#define DFSLAM_SYNTH_SEQUENCE_H_

#include <algorithm>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"
#include "dfslam/synth/motion.h"
#include "dfslam/synth/photometric.h"
#include "dfslam/synth/renderer.h"
#include "dfslam/synth/scene.h"

namespace dfslam::synth {

// The folder layout a sequence is written in.
enum class DatasetLayout {
  kTum,    // rgb/, depth/, rgb.txt, depth.txt, associations.txt, groundtruth.txt
  kEuroc,  // mav0/cam0, mav0/cam1 (stereo), mav0/state_groundtruth_estimate0
};

const char* DatasetLayoutName(DatasetLayout layout);  // "tum" / "euroc"

struct SequenceSpec {
  std::string name = "custom";  // written into the headers of the output files
  uint64_t seed = 1;            // decides scene, textures, trajectory, exposure and noise
  DatasetLayout layout = DatasetLayout::kTum;
  int num_frames = 300;
  double rate_hz = 30.0;  // frames per second
  // The rendered (left) camera: undistorted pinhole. bf > 0 with stereo = true renders a right
  // camera shifted by the baseline bf / fx along the camera x axis; for RGB-D bf is the virtual
  // baseline written to the settings (ORB-SLAM2's Camera.bf), and depth_map_factor the depth scale.
  Camera camera;
  bool stereo = false;      // render the right image too
  bool write_depth = true;  // write depth images (always in the TUM layout)
  SceneOptions scene;
  MotionOptions motion;
  PhotometricOptions photometric;
  RenderOptions render;
  int64_t start_timestamp_ns = 1305031102175304000;  // timestamp of frame 0 in nanoseconds
  // Length in seconds the trajectory is laid out for (the loop closes at loop_fraction of it, the
  // corridor is traversed in it). 0: the sequence's own duration. The suite sets it to its nominal
  // length, so rendering fewer frames gives a prefix at the same speed; more frames stretch it.
  double motion_duration = 0.0;
  // EuRoC layout: pose of cam0 in the body frame (sensor.yaml T_BS). Identity: body = cam0, so the
  // ground truth is the camera's trajectory.
  Rigid3d body_from_cam0;

  bool Check(std::string* why) const;
  // Nanoseconds between frames (rounded), and the timestamps of frame i.
  int64_t FramePeriodNs() const;
  int64_t TimestampNs(int i) const { return start_timestamp_ns + i * FramePeriodNs(); }
  // Time of frame i in seconds since frame 0 (the trajectory's time).
  double FrameTime(int i) const { return 1e-9 * static_cast<double>(i * FramePeriodNs()); }
  // Time span covered by the trajectory (frame count over the rate).
  double Duration() const { return num_frames / rate_hz; }
  // The trajectory's time span: max(motion_duration, Duration()).
  double MotionDuration() const { return std::max(motion_duration, Duration()); }
};

// The camera models of the suite (exact values in docs/synth.md).
Camera TumCamera();  // 640 x 480, fx = fy = 525, cx = 319.5, cy = 239.5, bf = 40, depth factor 5000
Camera EurocCamera();  // 752 x 480, fx = fy = 458, cx = 367.5, cy = 248.5, bf = 458 * 0.11

// Names of the suite: tum_handheld, tum_loop, tum_rotation, tum_fast, tum_illumination,
// euroc_corridor, euroc_loop (each fully defined by its name and seed).
std::vector<std::string> SuiteSequenceNames();
// One-line description of a suite sequence.
std::string SuiteSequenceDescription(const std::string& name);
// The spec of a suite sequence. Throws InvalidArgument listing the valid names for unknown ones.
SequenceSpec GetSuiteSequence(const std::string& name);

// One rendered frame.
struct SyntheticFrame {
  int index = 0;
  int64_t timestamp_ns = 0;
  double timestamp = 0.0;  // seconds (timestamp_ns / 1e9)
  Rigid3d world_from_cam;  // exact pose of the (left) camera at the frame time (mid-exposure)
  cv::Mat image;           // CV_8UC1, or CV_8UC3 in BGR order (as cv::imread returns real data)
  cv::Mat right_image;     // stereo only: the right camera's image, same type
  cv::Mat depth;           // CV_32FC1 metres (z of the left camera), 0 where nothing is hit
  cv::Mat depth_tum;       // CV_16UC1 round(depth * depth_map_factor), 0 = no depth
};

// Renders the frames of one spec. Building it generates the textures (about a second for the
// suite's scenes). Immutable after construction; RenderFrame is safe to call from several threads.
class SyntheticSequence {
 public:
  // Throws InvalidArgument for an invalid spec, FileError for unreadable texture images.
  explicit SyntheticSequence(const SequenceSpec& spec);

  const SequenceSpec& spec() const { return spec_; }
  int num_frames() const { return spec_.num_frames; }
  const Scene& scene() const { return *scene_; }
  const CameraMotion& motion() const { return *motion_; }
  const PhotometricModel& photometric() const { return *photometric_; }
  const Renderer& renderer() const { return *renderer_; }

  // Right camera of a stereo spec in the left camera's frame: translation (baseline, 0, 0).
  Rigid3d LeftFromRight() const;
  // Exact pose of the left camera at frame i and at any time t (seconds since frame 0).
  Rigid3d WorldFromCam(int i) const { return motion_->WorldFromCam(spec_.FrameTime(i)); }
  // Ground truth of the left camera at all frame times (timestamps in seconds).
  Trajectory GroundTruth() const;

  SyntheticFrame RenderFrame(int i) const;

 private:
  cv::Mat RenderImage(int i, const Rigid3d& cam_from_left, cv::Mat* depth) const;

  SequenceSpec spec_;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<CameraMotion> motion_;
  std::unique_ptr<PhotometricModel> photometric_;
  std::unique_ptr<Renderer> renderer_;
};

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_SEQUENCE_H_
