// Synthetic scenes for the match tests: 3-D points with a descriptor and an orientation each,
// seen by cameras with known poses. A view's keypoints are the projections (+ noise) of the
// points in its image, with the point's descriptor slightly perturbed (ORB: a few flipped bits;
// TFeat: Gaussian noise, renormalised) and its angle plus the view's rotation, followed by
// distractor keypoints with random descriptors.
#ifndef DFSLAM_TESTS_MATCH_MATCH_SCENE_H_
#define DFSLAM_TESTS_MATCH_MATCH_SCENE_H_

#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/geometry/camera.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/random.h"

namespace dfslam::match_testing {

inline Camera SceneCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = 500.0;
  c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;  // 8 cm baseline
  return c;
}

inline std::vector<double> SceneScales(int levels = 8, double factor = 1.2) {
  std::vector<double> s(levels);
  for (int l = 0; l < levels; ++l) s[l] = std::pow(factor, l);
  return s;
}

// The thresholds the settings use by default (io/settings.cc DefaultMatcherThresholds).
inline SearchThresholds DefaultThresholds(DescriptorType type) {
  SearchThresholds t;
  t.type = type;
  if (type == DescriptorType::kOrb) {
    t.strict = 50.0;
    t.loose = 100.0;
  } else {
    t.strict = 0.6;
    t.loose = 1.2;
  }
  return t;
}

// A pose looking down +z from `center` after rotating by `yaw_deg` about y.
inline Rigid3d PoseAt(const Eigen::Vector3d& center, double yaw_deg = 0.0) {
  const Eigen::Quaterniond world_from_cam_rotation(
      Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  return Rigid3d(world_from_cam_rotation, center).Inverse();
}

struct SceneOptions {
  DescriptorType type = DescriptorType::kOrb;
  int num_points = 400;
  int num_distractors = 150;
  double pixel_noise = 0.3;    // keypoint position noise (std, level-0 pixels)
  int flipped_bits = 6;        // ORB: bits flipped per view
  double float_noise = 0.015;  // TFeat: noise std per component before renormalising
  double angle_noise = 2.0;    // keypoint angle noise (std, degrees)
  int max_octave = 3;          // point octaves uniform in 0..max_octave
  uint64_t seed = 7;
};

// One image of the scene.
struct View {
  Rigid3d cam_from_world;
  Features features;
  std::vector<int> point_of_keypoint;  // scene point index, -1 for a distractor
  std::vector<int> keypoint_of_point;  // keypoint index, -1 where the point is not seen
  std::vector<double> depth;           // true depth per keypoint (-1 for distractors)
  std::vector<double> right_x;         // true right x per keypoint (-1 for distractors)
};

class Scene {
 public:
  explicit Scene(const SceneOptions& options)
      : options_(options), camera_(SceneCamera()), scales_(SceneScales()), rng_(options.seed) {
    for (int i = 0; i < options.num_points; ++i) {
      // One draw per declarator, in the order GCC evaluated them as constructor arguments
      // (right to left; clang goes left to right, which made another scene).
      const double z = rng_.Uniform(5.0, 9.0), y = rng_.Uniform(-3.0, 3.0),
                   x = rng_.Uniform(-4.0, 4.0);
      points_.emplace_back(x, y, z);
      octaves_.push_back(rng_.UniformInt(0, options.max_octave));
      angles_.push_back(rng_.Uniform(0.0, 360.0));
      descriptors_.push_back(RandomDescriptor());
    }
  }

  const Camera& camera() const { return camera_; }
  const std::vector<double>& scales() const { return scales_; }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  DescriptorType type() const { return options_.type; }
  Random& rng() { return rng_; }

  // Keypoints of the points inside the image (margin 20 px), then the distractors.
  // `rotation_deg` is added to every point keypoint's angle.
  View Render(const Rigid3d& cam_from_world, double rotation_deg = 0.0) {
    View view;
    view.cam_from_world = cam_from_world;
    view.keypoint_of_point.assign(points_.size(), -1);
    std::vector<cv::Mat> rows;
    for (size_t p = 0; p < points_.size(); ++p) {
      const Eigen::Vector3d in_cam = cam_from_world * points_[p];
      if (in_cam.z() <= 0.5) continue;
      const Eigen::Vector2d uv = camera_.Project(in_cam);
      if (!camera_.InImage(uv, 20.0)) continue;
      const float x = static_cast<float>(uv.x() + rng_.Gaussian(0.0, options_.pixel_noise));
      const float y = static_cast<float>(uv.y() + rng_.Gaussian(0.0, options_.pixel_noise));
      float angle = static_cast<float>(std::fmod(
          angles_[p] + rotation_deg + rng_.Gaussian(0.0, options_.angle_noise) + 720.0, 360.0));
      view.keypoint_of_point[p] = static_cast<int>(view.features.keypoints.size());
      view.features.keypoints.emplace_back(x, y, 31.0f * static_cast<float>(scales_[octaves_[p]]),
                                           angle, 50.0f, octaves_[p]);
      view.point_of_keypoint.push_back(static_cast<int>(p));
      view.depth.push_back(in_cam.z());
      view.right_x.push_back(camera_.RightX(uv.x(), in_cam.z()));
      rows.push_back(Perturb(descriptors_[p]));
    }
    for (int d = 0; d < options_.num_distractors; ++d) {
      const int octave = rng_.UniformInt(0, options_.max_octave);
      const double angle = rng_.Uniform(0.0, 360.0), y = rng_.Uniform(20.0, camera_.height - 20.0),
                   x = rng_.Uniform(20.0, camera_.width - 20.0);
      view.features.keypoints.emplace_back(static_cast<float>(x), static_cast<float>(y), 31.0f,
                                           static_cast<float>(angle), 30.0f, octave);
      view.point_of_keypoint.push_back(-1);
      view.depth.push_back(-1.0);
      view.right_x.push_back(-1.0);
      rows.push_back(RandomDescriptor());
    }
    view.features.descriptors.type = options_.type;
    cv::vconcat(rows, view.features.descriptors.data);
    return view;
  }

  Frame MonocularFrame(const View& view, uint64_t index) const {
    Frame f = Frame::Monocular(index, 0.1 * index, view.features, camera_, scales_);
    f.SetPose(view.cam_from_world);
    return f;
  }
  // Stereo frame with the true right x / depth for the scene points, none for distractors.
  Frame StereoFrame(const View& view, uint64_t index) const {
    Frame f = Frame::Stereo(index, 0.1 * index, view.features, camera_, scales_, view.right_x,
                            view.depth);
    f.SetPose(view.cam_from_world);
    return f;
  }

  // A random descriptor of the scene's type (a unit vector for TFeat).
  cv::Mat RandomDescriptor() {
    if (options_.type == DescriptorType::kOrb) {
      cv::Mat d(1, kOrbDescriptorBytes, CV_8UC1);
      for (int b = 0; b < kOrbDescriptorBytes; ++b) d.at<uint8_t>(0, b) = rng_.UniformInt(0, 255);
      return d;
    }
    cv::Mat d(1, kTFeatDescriptorDims, CV_32FC1);
    for (int k = 0; k < kTFeatDescriptorDims; ++k) d.at<float>(0, k) = rng_.Gaussian();
    return d / cv::norm(d);
  }

  // `base` with the scene's per-view perturbation.
  cv::Mat Perturb(const cv::Mat& base) {
    cv::Mat d = base.clone();
    if (options_.type == DescriptorType::kOrb) {
      for (int k = 0; k < options_.flipped_bits; ++k) {
        const int bit = rng_.UniformInt(0, 255);
        d.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
      }
      return d;
    }
    for (int k = 0; k < kTFeatDescriptorDims; ++k) {
      d.at<float>(0, k) += static_cast<float>(rng_.Gaussian(0.0, options_.float_noise));
    }
    return d / cv::norm(d);
  }

  const cv::Mat& point_descriptor(int p) const { return descriptors_[p]; }

 private:
  SceneOptions options_;
  Camera camera_;
  std::vector<double> scales_;
  Random rng_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<int> octaves_;
  std::vector<double> angles_;
  std::vector<cv::Mat> descriptors_;
};

// Keyframes over views and one map point per scene point seen by at least one of them, observed
// by every keyframe that sees it, with descriptor, normal and depth range computed.
struct SceneMap {
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  std::vector<std::shared_ptr<MapPoint>> point_of_scene;  // null where no keyframe sees it
};

inline std::shared_ptr<KeyFrame> AddKeyFrame(const Scene& scene, const View& view, uint64_t index,
                                             Map* map, bool stereo = false) {
  const Frame frame = stereo ? scene.StereoFrame(view, index) : scene.MonocularFrame(view, index);
  std::shared_ptr<KeyFrame> kf = map->NewKeyFrame(frame);
  map->AddKeyFrame(kf);
  return kf;
}

inline void BuildSceneMap(const Scene& scene, const std::vector<const View*>& views, SceneMap* out,
                          bool stereo = false) {
  for (size_t k = 0; k < views.size(); ++k) {
    out->keyframes.push_back(AddKeyFrame(scene, *views[k], k, &out->map, stereo));
  }
  out->point_of_scene.assign(scene.points().size(), nullptr);
  for (size_t p = 0; p < scene.points().size(); ++p) {
    for (size_t k = 0; k < views.size(); ++k) {
      const int i = views[k]->keypoint_of_point[p];
      if (i < 0) continue;
      if (out->point_of_scene[p] == nullptr) {
        out->point_of_scene[p] = out->map.NewMapPoint(scene.points()[p], out->keyframes[k]);
        out->map.AddMapPoint(out->point_of_scene[p]);
      }
      Associate(out->keyframes[k], i, out->point_of_scene[p]);
    }
    if (out->point_of_scene[p] != nullptr) {
      out->point_of_scene[p]->ComputeDistinctiveDescriptor();
      out->point_of_scene[p]->UpdateNormalAndDepth();
    }
  }
}

// Scene point index of a map point made by BuildSceneMap (-1 if it is not one of them).
inline int ScenePointOf(const SceneMap& m, const MapPoint* point) {
  for (size_t p = 0; p < m.point_of_scene.size(); ++p) {
    if (m.point_of_scene[p].get() == point) return static_cast<int>(p);
  }
  return -1;
}

}  // namespace dfslam::match_testing

#endif  // DFSLAM_TESTS_MATCH_MATCH_SCENE_H_
