// rgbd_odometry_tum: a frame-to-frame RGB-D visual odometry baseline on TUM-layout sequences.
//
// No map, no keyframes, no bundle adjustment: each frame is matched to the previous one with the
// configured descriptor (ORB or TFeat, same FAST keypoints), the previous frame's keypoints are
// lifted to 3D with its depth image, and the relative pose comes from PnP inside RANSAC. It is the
// stand-in estimator of the quick start until the SLAM core lands, and a lower bound that the
// SLAM must beat. Drift accumulates without bound by design.
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/matcher.h"
#include "dfslam/io/datasets.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/settings.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/system/settings_options.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace dfslam {
namespace {

constexpr char kUsage[] = R"(usage: rgbd_odometry_tum SETTINGS SEQUENCE_DIR ASSOCIATIONS [options]

Frame-to-frame RGB-D odometry baseline (no map, no BA) on a TUM-layout sequence.

  SETTINGS       ORB-SLAM2-style settings YAML (Examples/RGB-D/TUM1.yaml, or the settings.yaml
                 that dfslam_synth writes next to a rendered sequence)
  SEQUENCE_DIR   folder with rgb/, depth/ and the association file
  ASSOCIATIONS   association file ("t_rgb rgb/x.png t_depth depth/x.png" per line)

options:
  --descriptor orb|tfeat|onnx   override Descriptor.type of the settings
  --model FILE             override Descriptor.model (TFeat ONNX)
  --out FILE               trajectory output, TUM format (default: CameraTrajectory.txt);
                           an existing file is not overwritten unless --overwrite is given
  --overwrite              allow replacing --out
  --max-frames N           stop after N frames (default: all)
  -h, --help               this text

Every image must have the size of Camera.width x Camera.height (when 0: the first image's) and
each depth image the size of its colour image. Frames whose motion cannot be estimated (too few
PnP inliers, e.g. black images or no depth) keep the previous motion (constant velocity) and are
counted as failures. --out may not name SETTINGS or ASSOCIATIONS, and its folder must exist.

Prints per-frame tracking statistics and the median time per frame. Exit status 1 on error.
)";

struct Args {
  std::string settings, sequence, associations, out = "CameraTrajectory.txt", descriptor, model;
  bool overwrite = false;
  long max_frames = -1;
};

Args ParseArgs(int argc, char** argv) {
  Args args;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) throw InvalidArgument(std::string(name) + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--descriptor") {
      args.descriptor = value("--descriptor");
    } else if (a == "--model") {
      args.model = value("--model");
    } else if (a == "--out") {
      args.out = value("--out");
    } else if (a == "--overwrite") {
      args.overwrite = true;
    } else if (a == "--max-frames") {
      const std::string text = value("--max-frames");
      int64_t max_frames = 0;
      if (!dfslam::ParseInt64(text, &max_frames) || max_frames < 1) {
        throw InvalidArgument("--max-frames: expected a positive integer, got '" + text + "'");
      }
      args.max_frames = static_cast<long>(max_frames);
    } else if (!a.empty() && a[0] == '-') {
      throw InvalidArgument("unknown option " + a + " (try --help)");
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 3) throw InvalidArgument("expected SETTINGS SEQUENCE_DIR ASSOCIATIONS (try --help)");
  args.settings = positional[0];
  args.sequence = positional[1];
  args.associations = positional[2];
  return args;
}

// The settings' extractor, as the System builds it (any Descriptor.type, onnx included).
FeatureExtractorOptions ExtractorOptionsFrom(const Settings& s) {
  return ExtractorOptionsFromSettings(s);
}

// One processed frame: features with undistorted pixels and (where depth is valid) 3D points.
struct OdometryFrame {
  Features features;
  std::vector<cv::Point2f> undistorted;
  std::vector<cv::Point3f> point_in_cam;  // z <= 0 when the depth is missing
};

OdometryFrame ProcessFrame(FeatureExtractor& extractor, const Settings& s, const DatasetFrame& frame) {
  cv::Mat gray;
  if (frame.image.channels() == 3) {
    cv::cvtColor(frame.image, gray, s.rgb ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  } else {
    gray = frame.image;
  }
  OdometryFrame out;
  out.features = extractor.Extract(gray);
  const Camera& cam = s.camera;
  for (const cv::KeyPoint& kp : out.features.keypoints) {
    const Eigen::Vector2d u = cam.UndistortPixel(Eigen::Vector2d(kp.pt.x, kp.pt.y));
    out.undistorted.emplace_back(static_cast<float>(u.x()), static_cast<float>(u.y()));
    const int x = cvRound(kp.pt.x), y = cvRound(kp.pt.y);
    double z = 0.0;
    if (x >= 0 && y >= 0 && x < frame.second.cols && y < frame.second.rows) {
      z = frame.second.at<uint16_t>(y, x) / cam.depth_map_factor;
    }
    const Eigen::Vector3d p = cam.Unproject(u, z);
    out.point_in_cam.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(z));
  }
  return out;
}

// Relative pose cur_from_prev by PnP RANSAC on matches prev(3D) -> cur(2D). False if too few inliers.
bool EstimateMotion(const OdometryFrame& prev, const OdometryFrame& cur, const Settings& s,
                    Rigid3d* cur_from_prev, int* inliers_out) {
  MatcherOptions mo;
  mo.ratio = static_cast<float>(s.Matcher().ratio);
  mo.mutual = true;
  mo.max_distance = static_cast<float>(s.Matcher().loose);
  const std::vector<cv::DMatch> matches = MatchDescriptors(prev.features.descriptors, cur.features.descriptors, mo);
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (const cv::DMatch& m : matches) {
    const cv::Point3f& p = prev.point_in_cam[m.queryIdx];
    if (p.z <= 0.1f || p.z > 10.0f) continue;
    object.push_back(p);
    image.push_back(cur.undistorted[m.trainIdx]);
  }
  *inliers_out = 0;
  if (object.size() < 12) return false;
  cv::Mat K;
  cv::eigen2cv(s.camera.K(), K);
  cv::Mat rvec, tvec, inliers;
  const bool ok = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 200, 2.0f, 0.999,
                                     inliers, cv::SOLVEPNP_EPNP);
  *inliers_out = inliers.rows;
  if (!ok || inliers.rows < 12) return false;
  // Refine on the inliers only.
  std::vector<cv::Point3f> in_obj;
  std::vector<cv::Point2f> in_img;
  for (int i = 0; i < inliers.rows; ++i) {
    in_obj.push_back(object[inliers.at<int>(i)]);
    in_img.push_back(image[inliers.at<int>(i)]);
  }
  cv::solvePnPRefineLM(in_obj, in_img, K, cv::noArray(), rvec, tvec);
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rot;
  Eigen::Vector3d t;
  cv::cv2eigen(r, rot);
  cv::cv2eigen(tvec, t);
  *cur_from_prev = Rigid3d(Eigen::Quaterniond(rot), t);
  return true;
}

// The output must not replace an input or an existing file (without --overwrite), nor be a
// folder, and its folder must exist: checked before the run.
void CheckOutput(const Args& args) {
  struct stat out {};
  const bool exists = ::stat(args.out.c_str(), &out) == 0;
  if (exists && S_ISDIR(out.st_mode)) {
    throw FileError(DescribeProblem(args.out, "--out", "is a folder; name a file"));
  }
  if (exists && !S_ISREG(out.st_mode)) {
    throw FileError(DescribeProblem(args.out, "--out", "is not a regular file (a device, a FIFO)"));
  }
  for (const std::string* input : {&args.settings, &args.associations}) {
    struct stat in {};
    if (*input == args.out || (exists && ::stat(input->c_str(), &in) == 0 &&
                               in.st_dev == out.st_dev && in.st_ino == out.st_ino)) {
      throw FileError(DescribeProblem(args.out, "--out", "is an input of this run; refusing to "
                                                         "replace it"));
    }
  }
  if (exists && !args.overwrite) {
    throw FileError(DescribeProblem(args.out, "--out", "exists; pass --overwrite to replace it"));
  }
  const size_t slash = args.out.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : args.out.substr(0, slash));
  struct stat d {};
  if (::stat(dir.c_str(), &d) != 0 || !S_ISDIR(d.st_mode)) {
    throw FileError(DescribeProblem(args.out, "--out", "its folder '" + dir + "' does not exist"));
  }
}

// Image size against the settings (Camera.width / height 0: taken from the first image) and the
// depth size against the image; a mismatch would silently give wrong depths / intrinsics.
void CheckFrameSizes(const DatasetFrame& frame, Settings* settings) {
  Camera& cam = settings->camera;
  if (cam.width == 0 && cam.height == 0) {
    cam.width = frame.image.cols;
    cam.height = frame.image.rows;
  }
  if (frame.image.cols != cam.width || frame.image.rows != cam.height) {
    throw DatasetError(DescribeProblem(
        frame.image_path, "image size",
        "is " + std::to_string(frame.image.cols) + "x" + std::to_string(frame.image.rows) +
            ", expected " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
            " (Camera.width x Camera.height of SETTINGS; when 0, the first image's size)"));
  }
  if (frame.second.size() != frame.image.size()) {
    throw DatasetError(DescribeProblem(
        frame.second_path, "depth size",
        "is " + std::to_string(frame.second.cols) + "x" + std::to_string(frame.second.rows) +
            ", expected the colour image's " + std::to_string(frame.image.cols) + "x" +
            std::to_string(frame.image.rows)));
  }
}

int Run(const Args& args) {
  Settings settings = LoadSettings(args.settings, SensorType::kRgbd);
  if (!args.descriptor.empty()) {
    const auto type = ParseDescriptorType(args.descriptor);
    if (!type) throw InvalidArgument("--descriptor: expected orb, tfeat or onnx, got '" + args.descriptor + "'");
    settings.descriptor = *type;
  }
  if (!args.model.empty()) settings.descriptor_model = args.model;
  CheckOutput(args);
  const TumReader reader = TumReader::Rgbd(args.sequence, args.associations);
  if (reader.size() == 0) {
    throw DatasetError(DescribeProblem(args.associations, "", "no frames (empty association file)"));
  }
  auto extractor = FeatureExtractor::Create(ExtractorOptionsFrom(settings));
  std::printf("rgbd_odometry_tum: %zu frames, descriptor %s, %d features\n", reader.size(),
              DescriptorTypeName(settings.descriptor), settings.extractor.num_features);

  Trajectory trajectory;
  Rigid3d world_from_cam;
  Rigid3d last_motion;  // cur_from_prev of the previous step (constant-velocity fallback)
  OdometryFrame prev;
  std::vector<double> frame_ms;
  int failures = 0;
  const size_t n = args.max_frames > 0 ? std::min<size_t>(reader.size(), args.max_frames) : reader.size();
  for (size_t i = 0; i < n; ++i) {
    const DatasetFrame frame = reader.Read(i);
    CheckFrameSizes(frame, &settings);
    Timer timer;
    OdometryFrame cur = ProcessFrame(*extractor, settings, frame);
    if (i > 0) {
      Rigid3d cur_from_prev;
      int inliers = 0;
      if (EstimateMotion(prev, cur, settings, &cur_from_prev, &inliers)) {
        last_motion = cur_from_prev;
      } else {
        ++failures;
        cur_from_prev = last_motion;
      }
      world_from_cam = world_from_cam * cur_from_prev.Inverse();
    }
    frame_ms.push_back(timer.ElapsedMs());
    trajectory.push_back({frame.timestamp, world_from_cam});
    prev = std::move(cur);
    if ((i + 1) % 50 == 0 || i + 1 == n) {
      std::fprintf(stderr, "\r  frame %zu / %zu", i + 1, n);
      std::fflush(stderr);
    }
  }
  std::fprintf(stderr, "\n");
  WriteTrajectory(args.out, trajectory, TrajectoryFormat::kTum);
  const SampleStats stats = Summarize(frame_ms);
  std::printf("frames %zu, motion-estimation failures %d (constant velocity used)\n", n, failures);
  std::printf("time per frame: median %.1f ms, mean %.1f ms, max %.1f ms\n", stats.median, stats.mean, stats.max);
  std::printf("trajectory written to %s\n", args.out.c_str());
  return 0;
}

}  // namespace
}  // namespace dfslam

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    return dfslam::Run(dfslam::ParseArgs(argc, argv));
  } catch (const dfslam::Error& e) {
    std::fprintf(stderr, "rgbd_odometry_tum: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rgbd_odometry_tum: unexpected error: %s\n", e.what());
    return 1;
  }
}
