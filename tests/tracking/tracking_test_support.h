// Synthetic worlds for the tracking tests: 3-D points with a physical size (so the pyramid
// level of a keypoint follows its distance as it does for real detections), a base descriptor
// per point (ORB bits / TFeat unit vector) perturbed per view, clutter keypoints that belong to
// no point, and Frames (monocular or RGB-D with a float depth image) built from a camera pose.
#ifndef DFSLAM_TESTS_TRACKING_TRACKING_TEST_SUPPORT_H_
#define DFSLAM_TESTS_TRACKING_TRACKING_TEST_SUPPORT_H_

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/random.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::tracking_testing {

inline Camera TestCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;  // 8 cm virtual baseline (TUM-like)
  c.depth_map_factor = 1.0;
  return c;
}

inline std::vector<double> TestScales(int levels = 8, double factor = 1.2) {
  std::vector<double> s(levels);
  for (int l = 0; l < levels; ++l) s[l] = std::pow(factor, l);
  return s;
}

inline SearchThresholds Thresholds(DescriptorType type) {
  if (type == DescriptorType::kOrb) return {DescriptorType::kOrb, 50.0, 100.0};
  return {DescriptorType::kTFeat, 0.6, 1.2};  // Settings::Matcher() defaults for TFeat
}

struct WorldOptions {
  DescriptorType type = DescriptorType::kOrb;
  int num_points = 2500;
  // Points on random planes facing the camera's start, x in [min_x, max_x], y in [-2.5, 2.5],
  // z in [min_z, max_z].
  double min_x = -4.5, max_x = 7.5, min_z = 1.5, max_z = 5.5;
  // Physical feature size range (metres); the level is where it appears as a 31-pixel patch.
  double min_size = 0.15, max_size = 0.7;
  uint64_t seed = 1;
};

struct ViewOptions {
  double pixel_noise = 0.4;       // Gaussian sigma at level 0 (times the level scale)
  int bit_flips = 6;              // ORB: bits flipped per view
  double float_noise = 0.015;     // TFeat: per-dimension noise before re-normalising
  double depth_noise = 0.001;     // RGB-D: sigma = depth_noise * z^2 (metres)
  double clutter_fraction = 0.1;  // extra keypoints with random descriptors
  int max_keypoints = 1200;       // keep at most this many point keypoints (random subset)
  double roll_deg = 0.0;          // added to every keypoint angle
};

class SyntheticWorld {
 public:
  explicit SyntheticWorld(const WorldOptions& options)
      : options_(options), camera_(TestCamera()), scales_(TestScales()) {
    Random random(options.seed);
    for (int i = 0; i < options.num_points; ++i) {
      // One draw per declarator, in the order GCC evaluated them as constructor arguments
      // (right to left; clang goes left to right, which made another scene).
      const double z = random.Uniform(options.min_z, options.max_z), y = random.Uniform(-2.5, 2.5),
                   x = random.Uniform(options.min_x, options.max_x);
      points_.emplace_back(x, y, z);
      sizes_.push_back(random.Uniform(options.min_size, options.max_size));
      angles_.push_back(static_cast<float>(random.Uniform(0.0, 360.0)));
    }
    base_ = RandomDescriptors(options.num_points, &random);
  }

  const Camera& camera() const { return camera_; }
  const std::vector<double>& scales() const { return scales_; }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  DescriptorType type() const { return options_.type; }

  // Keypoints of the points visible from `cam_from_world` (plus clutter). *point_of_keypoint
  // (optional) gets the point index of each keypoint (-1: clutter); *depth the camera z.
  Features View(const Rigid3d& cam_from_world, const ViewOptions& view, uint64_t seed,
                std::vector<int>* point_of_keypoint, std::vector<double>* depth) const {
    Random random(seed);
    std::vector<int> ids;
    std::vector<double> z;
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat occupied(camera_.height, camera_.width, CV_8UC1, cv::Scalar(0));
    std::vector<int> order(points_.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::shuffle(order.begin(), order.end(), random.engine());
    for (int i : order) {
      if (static_cast<int>(keypoints.size()) >= view.max_keypoints) break;
      const Eigen::Vector3d in_cam = cam_from_world * points_[i];
      if (in_cam.z() < 0.3) continue;
      const double apparent = camera_.fx * sizes_[i] / in_cam.z();
      const int level =
          std::clamp(static_cast<int>(std::lround(std::log(apparent / 31.0) / std::log(1.2))), 0,
                     static_cast<int>(scales_.size()) - 1);
      const double sigma = view.pixel_noise * scales_[level];
      const double noise_y = random.Gaussian(0, sigma), noise_x = random.Gaussian(0, sigma);
      const Eigen::Vector2d uv = camera_.Project(in_cam) + Eigen::Vector2d(noise_x, noise_y);
      if (!Inside(uv, occupied)) continue;
      keypoints.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()),
                             static_cast<float>(31.0 * scales_[level]),
                             Wrap(angles_[i] + view.roll_deg + random.Gaussian(0, 2.0)), 50.0f,
                             level);
      ids.push_back(i);
      z.push_back(in_cam.z() + random.Gaussian(0, view.depth_noise * in_cam.z() * in_cam.z()));
    }
    const int clutter = static_cast<int>(view.clutter_fraction * keypoints.size());
    for (int c = 0; c < clutter; ++c) {
      const Eigen::Vector2d uv(random.Uniform(20, camera_.width - 20),
                               random.Uniform(20, camera_.height - 20));
      if (!Inside(uv, occupied)) continue;
      keypoints.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()), 31.0f,
                             static_cast<float>(random.Uniform(0, 360)), 20.0f,
                             random.UniformInt(0, 3));
      ids.push_back(-1);
      z.push_back(random.Uniform(1.0, 6.0));
    }
    Features features;
    features.keypoints = keypoints;
    features.descriptors = PerturbedDescriptors(ids, view, &random);
    if (point_of_keypoint != nullptr) *point_of_keypoint = ids;
    if (depth != nullptr) *depth = z;
    return features;
  }

  Frame MonocularFrame(uint64_t index, const Rigid3d& cam_from_world, const ViewOptions& view,
                       uint64_t seed) const {
    const Features f = View(cam_from_world, view, seed, nullptr, nullptr);
    return Frame::Monocular(index, 0.1 * index, f, camera_, scales_);
  }

  // RGB-D frame; `with_depth` = false gives a frame whose depth image is empty (all zero).
  // *point_of_keypoint (optional) as for View.
  Frame RgbdFrame(uint64_t index, const Rigid3d& cam_from_world, const ViewOptions& view,
                  uint64_t seed, bool with_depth = true,
                  std::vector<int>* point_of_keypoint = nullptr) const {
    std::vector<double> z;
    const Features f = View(cam_from_world, view, seed, point_of_keypoint, &z);
    cv::Mat depth(camera_.height, camera_.width, CV_32FC1, cv::Scalar(0.0f));
    for (size_t k = 0; with_depth && k < f.keypoints.size(); ++k) {
      const int u = static_cast<int>(std::lround(f.keypoints[k].pt.x));
      const int v = static_cast<int>(std::lround(f.keypoints[k].pt.y));
      depth.at<float>(v, u) = static_cast<float>(z[k]);
    }
    return Frame::Rgbd(index, 0.1 * index, f, camera_, scales_, depth);
  }

  // Rectified stereo frame: right x = u - bf / z from the noisy depth of each keypoint.
  Frame StereoFrame(uint64_t index, const Rigid3d& cam_from_world, const ViewOptions& view,
                    uint64_t seed) const {
    std::vector<double> z;
    const Features f = View(cam_from_world, view, seed, nullptr, &z);
    std::vector<double> right_x(f.keypoints.size());
    for (size_t k = 0; k < f.keypoints.size(); ++k) {
      right_x[k] = camera_.RightX(f.keypoints[k].pt.x, z[k]);
    }
    return Frame::Stereo(index, 0.1 * index, f, camera_, scales_, right_x, z);
  }

  // `n` keypoints that belong to no point (random positions, levels 0-3, random descriptors).
  Features Clutter(int n, uint64_t seed) const {
    Random random(seed);
    Features features;
    for (int i = 0; i < n; ++i) {
      features.keypoints.emplace_back(static_cast<float>(random.Uniform(20, camera_.width - 20)),
                                      static_cast<float>(random.Uniform(20, camera_.height - 20)),
                                      31.0f, static_cast<float>(random.Uniform(0, 360)), 20.0f,
                                      random.UniformInt(0, 3));
    }
    features.descriptors = RandomDescriptors(n, &random);
    return features;
  }

  // An RGB-D frame of clutter only, every keypoint with a depth in [1, 5] m.
  Frame ClutterRgbdFrame(uint64_t index, int n, uint64_t seed) const {
    const Features f = Clutter(n, seed);
    Random random(seed + 1);
    cv::Mat depth(camera_.height, camera_.width, CV_32FC1, cv::Scalar(0.0f));
    for (const cv::KeyPoint& kp : f.keypoints) {
      depth.at<float>(static_cast<int>(std::lround(kp.pt.y)),
                      static_cast<int>(std::lround(kp.pt.x))) =
          static_cast<float>(random.Uniform(1.0, 5.0));
    }
    return Frame::Rgbd(index, 0.1 * index, f, camera_, scales_, depth);
  }

  // A small vocabulary trained on noisy copies of the point descriptors.
  std::unique_ptr<Vocabulary> TrainVocabulary() const {
    Random random(options_.seed + 100);
    std::vector<Descriptors> images;
    ViewOptions view;
    for (int image = 0; image < 10; ++image) {
      std::vector<int> ids;
      for (int i = image; i < options_.num_points; i += 10) ids.push_back(i);
      images.push_back(PerturbedDescriptors(ids, view, &random));
    }
    VocabularyTrainingOptions training;
    training.branching = 8;
    training.depth = 3;
    training.num_threads = 1;
    return Vocabulary::Train(options_.type, images, training);
  }

 private:
  static float Wrap(double angle) {
    double a = std::fmod(angle, 360.0);
    if (a < 0) a += 360.0;
    return static_cast<float>(a);
  }

  // Inside the image margin and on a pixel no other keypoint rounds to (the depth image holds
  // one value per pixel).
  bool Inside(const Eigen::Vector2d& uv, cv::Mat& occupied) const {
    if (!(uv.x() >= 16 && uv.y() >= 16 && uv.x() < camera_.width - 16 &&
          uv.y() < camera_.height - 16)) {
      return false;
    }
    uint8_t& cell = occupied.at<uint8_t>(static_cast<int>(std::lround(uv.y())),
                                         static_cast<int>(std::lround(uv.x())));
    if (cell) return false;
    cell = 1;
    return true;
  }

  Descriptors RandomDescriptors(int n, Random* random) const {
    Descriptors d;
    d.type = options_.type;
    if (options_.type == DescriptorType::kOrb) {
      d.data.create(n, kOrbDescriptorBytes, CV_8UC1);
      for (int i = 0; i < n; ++i)
        for (int b = 0; b < kOrbDescriptorBytes; ++b)
          d.data.at<uint8_t>(i, b) = static_cast<uint8_t>(random->UniformInt(0, 255));
    } else {
      d.data.create(n, kTFeatDescriptorDims, CV_32FC1);
      for (int i = 0; i < n; ++i) {
        cv::Mat row = d.data.row(i);
        for (int k = 0; k < kTFeatDescriptorDims; ++k)
          row.at<float>(0, k) = static_cast<float>(random->Gaussian());
        cv::normalize(row, row);
      }
    }
    return d;
  }

  // Row k: point ids[k]'s base descriptor with per-view noise, or random for ids[k] < 0.
  Descriptors PerturbedDescriptors(const std::vector<int>& ids, const ViewOptions& view,
                                   Random* random) const {
    Descriptors d = RandomDescriptors(static_cast<int>(ids.size()), random);
    for (size_t k = 0; k < ids.size(); ++k) {
      if (ids[k] < 0) continue;
      cv::Mat row = d.data.row(static_cast<int>(k));
      base_.data.row(ids[k]).copyTo(row);
      if (options_.type == DescriptorType::kOrb) {
        for (int f = 0; f < view.bit_flips; ++f) {
          const int bit = random->UniformInt(0, 255);
          row.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
        }
      } else {
        for (int j = 0; j < kTFeatDescriptorDims; ++j)
          row.at<float>(0, j) += static_cast<float>(random->Gaussian(0, view.float_noise));
        cv::normalize(row, row);
      }
    }
    return d;
  }

  WorldOptions options_;
  Camera camera_;
  std::vector<double> scales_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> sizes_;
  std::vector<float> angles_;
  Descriptors base_;
};

// cam_from_world of a camera at `center` (world) with yaw (about y) and pitch (about x) degrees.
inline Rigid3d CameraPose(const Eigen::Vector3d& center, double yaw_deg, double pitch_deg = 0.0) {
  const double d2r = M_PI / 180.0;
  const Eigen::Quaterniond world_from_cam_rotation =
      Eigen::AngleAxisd(yaw_deg * d2r, Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(pitch_deg * d2r, Eigen::Vector3d::UnitX());
  const Rigid3d world_from_cam(world_from_cam_rotation, center);
  return world_from_cam.Inverse();
}

}  // namespace dfslam::tracking_testing

#endif  // DFSLAM_TESTS_TRACKING_TRACKING_TEST_SUPPORT_H_
