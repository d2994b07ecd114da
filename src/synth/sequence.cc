#include "dfslam/synth/sequence.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "synth/seed.h"

namespace dfslam::synth {
namespace {

constexpr int64_t kEurocStartNs = 1403715273262142976;  // the start of EuRoC V1_01 (format only)

// Everything a suite entry changes relative to its base (TUM-like or EuRoC-like).
struct SuiteEntry {
  const char* name;
  const char* description;
  SequenceSpec (*make)();
};

SequenceSpec TumBase() {
  SequenceSpec s;
  s.layout = DatasetLayout::kTum;
  s.rate_hz = 30.0;
  s.num_frames = 300;
  s.camera = TumCamera();
  s.stereo = false;
  s.write_depth = true;
  s.scene.type = SceneType::kRoom;
  s.scene.colour = true;
  s.photometric.vignetting = 0.15;
  s.start_timestamp_ns = 1305031102175304000;
  return s;
}

SequenceSpec EurocBase() {
  SequenceSpec s;
  s.layout = DatasetLayout::kEuroc;
  s.rate_hz = 20.0;
  s.num_frames = 400;
  s.camera = EurocCamera();
  s.stereo = true;
  s.write_depth = false;
  s.scene.colour = false;
  s.photometric.vignetting = 0.25;
  s.start_timestamp_ns = kEurocStartNs;
  return s;
}

const std::vector<SuiteEntry>& Suite() {
  static const std::vector<SuiteEntry> suite = {
      {"tum_handheld",
       "TUM-like RGB-D 640x480@30Hz, room, slow hand-held motion with shake, 300 frames",
       [] {
         SequenceSpec s = TumBase();
         s.name = "tum_handheld";
         s.seed = 11;
         s.motion.type = MotionType::kHandheld;
         return s;
       }},
      {"tum_loop",
       "TUM-like RGB-D, room, one ellipse that returns to its start at 90% of 450 frames",
       [] {
         SequenceSpec s = TumBase();
         s.name = "tum_loop";
         s.seed = 12;
         s.num_frames = 450;
         s.motion.type = MotionType::kLoop;
         return s;
       }},
      {"tum_rotation", "TUM-like RGB-D, room, near-pure rotation (1 cm of translation), 300 frames",
       [] {
         SequenceSpec s = TumBase();
         s.name = "tum_rotation";
         s.seed = 13;
         s.motion.type = MotionType::kRotation;
         return s;
       }},
      {"tum_fast",
       "TUM-like RGB-D, room, fast hand-held motion with motion blur (half-frame exposure), 300 "
       "frames",
       [] {
         SequenceSpec s = TumBase();
         s.name = "tum_fast";
         s.seed = 14;
         s.motion.type = MotionType::kFast;
         s.motion.shake_translation = 0.004;
         s.motion.shake_rotation = 0.008;
         s.photometric.motion_blur = 0.5;
         return s;
       }},
      {"tum_illumination",
       "TUM-like RGB-D, room, hand-held, exposure ramps and steps plus a moving gradient",
       [] {
         SequenceSpec s = TumBase();
         s.name = "tum_illumination";
         s.seed = 15;
         s.motion.type = MotionType::kHandheld;
         s.photometric.illumination_strength = 1.0;
         s.photometric.gradient_strength = 0.3;
         s.photometric.gain = 0.85;  // headroom for the brighter steps
         return s;
       }},
      {"euroc_corridor",
       "EuRoC-like stereo 752x480@20Hz, 22 m corridor traversed once forward, 400 frames",
       [] {
         SequenceSpec s = EurocBase();
         s.name = "euroc_corridor";
         s.seed = 21;
         s.scene.type = SceneType::kCorridor;
         s.scene.num_objects = 6;
         s.motion.type = MotionType::kCorridor;
         return s;
       }},
      {"euroc_loop", "EuRoC-like stereo, room, one ellipse that returns to its start, 400 frames",
       [] {
         SequenceSpec s = EurocBase();
         s.name = "euroc_loop";
         s.seed = 22;
         s.scene.type = SceneType::kRoom;
         s.motion.type = MotionType::kLoop;
         return s;
       }},
  };
  return suite;
}

const SuiteEntry* FindEntry(const std::string& name) {
  for (const SuiteEntry& e : Suite()) {
    if (name == e.name) return &e;
  }
  return nullptr;
}

std::string JoinNames() {
  std::string all;
  for (const std::string& n : SuiteSequenceNames()) all += (all.empty() ? "" : ", ") + n;
  return all;
}

}  // namespace

const char* DatasetLayoutName(DatasetLayout layout) {
  return layout == DatasetLayout::kTum ? "tum" : "euroc";
}

Camera TumCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;  // ORB-SLAM2's TUM settings: a virtual 7.6 cm baseline for RGB-D close/far points
  c.depth_map_factor = 5000.0;
  return c;
}

Camera EurocCamera() {
  Camera c;
  c.width = 752;
  c.height = 480;
  c.fx = c.fy = 458.0;
  c.cx = 367.5;
  c.cy = 248.5;
  c.bf = 458.0 * 0.11;
  c.depth_map_factor = 5000.0;
  return c;
}

std::vector<std::string> SuiteSequenceNames() {
  std::vector<std::string> names;
  for (const SuiteEntry& e : Suite()) names.emplace_back(e.name);
  return names;
}

std::string SuiteSequenceDescription(const std::string& name) {
  const SuiteEntry* e = FindEntry(name);
  if (e == nullptr)
    throw InvalidArgument("unknown synthetic sequence '" + name + "' (known: " + JoinNames() + ")");
  return e->description;
}

SequenceSpec GetSuiteSequence(const std::string& name) {
  const SuiteEntry* e = FindEntry(name);
  if (e == nullptr)
    throw InvalidArgument("unknown synthetic sequence '" + name + "' (known: " + JoinNames() + ")");
  SequenceSpec spec = e->make();
  spec.motion_duration = spec.Duration();  // fewer frames: a prefix at the same speed
  return spec;
}

bool SequenceSpec::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  std::string sub;
  if (!camera.Check(&sub)) return fail("camera: " + sub);
  if (camera.HasDistortion())
    return fail("camera: the renderer supports undistorted pinhole cameras only");
  if (num_frames < 1 || num_frames > 1000000) return fail("num_frames must be in [1, 1000000]");
  if (!(rate_hz > 0.0 && rate_hz <= 1000.0)) return fail("rate_hz must be in (0, 1000]");
  if (stereo && !(camera.bf > 0.0)) return fail("stereo needs camera.bf > 0 (baseline * fx)");
  if (start_timestamp_ns < 0) return fail("start_timestamp_ns must be >= 0");
  if (!(motion_duration >= 0.0)) return fail("motion_duration must be >= 0");
  if (!scene.Check(&sub)) return fail("scene: " + sub);
  if (!motion.Check(&sub)) return fail("motion: " + sub);
  if (!photometric.Check(&sub)) return fail("photometric: " + sub);
  if (!render.Check(&sub)) return fail("render: " + sub);
  if (motion.type == MotionType::kCorridor && scene.type != SceneType::kCorridor) {
    return fail("motion 'corridor' needs a corridor scene");
  }
  return true;
}

int64_t SequenceSpec::FramePeriodNs() const {
  return static_cast<int64_t>(std::llround(1e9 / rate_hz));
}

SyntheticSequence::SyntheticSequence(const SequenceSpec& spec) : spec_(spec) {
  std::string why;
  if (!spec.Check(&why)) throw InvalidArgument("synthetic sequence '" + spec.name + "': " + why);
  scene_ = std::make_unique<Scene>(BuildScene(spec.scene, spec.seed, spec.render.num_threads));
  motion_ = std::make_unique<CameraMotion>(spec.motion, scene_->free_space, spec.MotionDuration(),
                                           spec.seed);
  photometric_ = std::make_unique<PhotometricModel>(
      spec.photometric, spec.Duration(),
      internal::MixSeed(spec.seed, internal::kStreamIllumination));
  renderer_ = std::make_unique<Renderer>(*scene_, spec.render);
}

Rigid3d SyntheticSequence::LeftFromRight() const {
  return Rigid3d(Eigen::Quaterniond::Identity(),
                 Eigen::Vector3d(spec_.camera.Baseline(), 0.0, 0.0));
}

Trajectory SyntheticSequence::GroundTruth() const {
  Trajectory trajectory;
  for (int i = 0; i < spec_.num_frames; ++i) {
    trajectory.push_back({1e-9 * static_cast<double>(spec_.TimestampNs(i)), WorldFromCam(i)});
  }
  return trajectory;
}

cv::Mat SyntheticSequence::RenderImage(int i, const Rigid3d& left_from_sensor,
                                       cv::Mat* depth) const {
  const double t = spec_.FrameTime(i);
  const double exposure = spec_.photometric.motion_blur / spec_.rate_hz;
  int samples = 1;
  if (exposure > 0.0) {
    // Enough sub-frames that consecutive ones move the image by under ~0.7 px (odd, so the middle
    // one is the frame time and gives the depth).
    const Rigid3d a = motion_->WorldFromCam(t - 0.5 * exposure),
                  b = motion_->WorldFromCam(t + 0.5 * exposure);
    const double pixels = spec_.camera.fx * (RotationAngle(a.rotation.conjugate() * b.rotation) +
                                             (a.translation - b.translation).norm() / 1.0);
    samples = std::clamp(static_cast<int>(std::ceil(pixels / 0.7)), 1,
                         spec_.photometric.max_blur_samples);
    if (samples % 2 == 0) samples += samples < spec_.photometric.max_blur_samples ? 1 : -1;
  }
  cv::Mat radiance;
  for (int k = 0; k < samples; ++k) {
    const double tk = samples == 1 ? t : t + exposure * ((k + 0.5) / samples - 0.5);
    const bool centre = 2 * k + 1 == samples;
    RenderedView view = renderer_->Render(
        spec_.camera, motion_->WorldFromCam(tk) * left_from_sensor, centre && depth != nullptr);
    if (centre && depth != nullptr) *depth = view.depth;
    if (k == 0) {
      radiance = view.radiance;
    } else {
      radiance += view.radiance;
    }
  }
  if (samples > 1) radiance *= 1.0 / samples;
  return radiance;
}

SyntheticFrame SyntheticSequence::RenderFrame(int i) const {
  CHECK_GE(i, 0);
  CHECK_LT(i, spec_.num_frames);
  SyntheticFrame f;
  f.index = i;
  f.timestamp_ns = spec_.TimestampNs(i);
  f.timestamp = 1e-9 * static_cast<double>(f.timestamp_ns);
  f.world_from_cam = WorldFromCam(i);
  const double t = spec_.FrameTime(i);
  const uint64_t noise_seed = internal::MixSeed(spec_.seed, internal::kStreamNoise);
  const int threads = spec_.render.num_threads;
  auto finish = [&](const cv::Mat& radiance, uint64_t stream) {
    cv::Mat image = photometric_->Apply(radiance, t, spec_.camera.cx, spec_.camera.cy,
                                        internal::MixSeed(noise_seed, stream), threads);
    if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
    return image;
  };
  f.image = finish(RenderImage(i, Rigid3d(), &f.depth), 2 * static_cast<uint64_t>(i));
  if (spec_.stereo)
    f.right_image =
        finish(RenderImage(i, LeftFromRight(), nullptr), 2 * static_cast<uint64_t>(i) + 1);
  // 16-bit depth: values that do not fit (beyond 65535 / factor metres) become 0 = no depth.
  const double factor = spec_.camera.depth_map_factor;
  f.depth_tum.create(f.depth.size(), CV_16UC1);
  for (int y = 0; y < f.depth.rows; ++y) {
    const float* d = f.depth.ptr<float>(y);
    uint16_t* o = f.depth_tum.ptr<uint16_t>(y);
    for (int x = 0; x < f.depth.cols; ++x) {
      const double v = std::round(d[x] * factor);
      o[x] = (v > 0.0 && v <= 65535.0) ? static_cast<uint16_t>(v) : 0;
    }
  }
  return f;
}

}  // namespace dfslam::synth
