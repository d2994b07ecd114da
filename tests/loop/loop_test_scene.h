// A synthetic loop for the loop-closing tests: stereo keyframes on a circle (radius 4 m, looking
// outwards at points on a cylinder of radius 8 m), built as a drifting tracker would build them.
//
// Keyframe k's estimated pose has drifted from the truth: world_from_cam_est = E_k *
// world_from_cam_true, with E_k accumulated from the same small bias (yaw and translation, in the
// camera frame) after every step, as a slightly biased odometry would.
// A world point is a map point created by the first keyframe that sees it (at E_c * p, its position
// in the drifted map) and re-observed by keyframes within `association_window` of its creator;
// further keyframes (the second pass over the start of the circle) create duplicates. Keypoints are
// the exact projections of the map points with the keyframes' estimated poses, so the map is
// self-consistent everywhere except across the loop, where the duplicates sit `E_k E_0^-1` apart
// from the originals: exactly what loop closing must find and remove. Octaves follow the viewing
// distance (as a real pyramid would), descriptors are one random ORB string per world point with a
// few bits flipped per observation.
#ifndef DFSLAM_TESTS_LOOP_LOOP_TEST_SCENE_H_
#define DFSLAM_TESTS_LOOP_LOOP_TEST_SCENE_H_

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/random.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::loop_testing {

struct LoopSceneOptions {
  int num_keyframes = 44;             // keyframes; the circle is closed after keyframes_per_turn
  int keyframes_per_turn = 36;        // 10 degrees apart
  int num_points = 1800;              // on the cylinder
  int association_window = 8;         // keyframes re-observing a point after its creator
  double drift_yaw_per_keyframe = 0.0015;  // radians per step, about the camera y axis
  // Translation bias per step (camera frame, metres). Vertical: a constant in-plane bias on a
  // circle only changes its radius, which no loop closure can observe.
  Eigen::Vector3d drift_per_keyframe{0.0, 0.003, 0.0};
  int flipped_bits = 4;  // descriptor noise per observation
  uint64_t seed = 5;
};

inline Camera LoopSceneCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;
  return c;
}

inline std::vector<double> LoopSceneScales() {
  std::vector<double> s(8);
  for (int l = 0; l < 8; ++l) s[l] = std::pow(1.2, l);
  return s;
}

class LoopScene {
 public:
  explicit LoopScene(const LoopSceneOptions& options = {}) : options_(options), random_(options.seed) {
    for (int j = 0; j < options_.num_points; ++j) {
      const double a = random_.Uniform(0.0, 2.0 * M_PI);
      points_.emplace_back(8.0 * std::cos(a), random_.Uniform(-1.5, 1.5), 8.0 * std::sin(a));
      cv::Mat d(1, kOrbDescriptorBytes, CV_8UC1);
      for (int b = 0; b < kOrbDescriptorBytes; ++b) d.at<uint8_t>(0, b) = random_.UniformInt(0, 255);
      descriptors_.push_back(d);
    }
    // 36 "images" of 50 descriptors, so that the words get non-zero IDF weights.
    std::vector<Descriptors> images(36);
    for (size_t j = 0; j < descriptors_.size(); ++j) {
      Descriptors& image = images[j % images.size()];
      image.type = DescriptorType::kOrb;
      image.data.push_back(descriptors_[j]);
    }
    VocabularyTrainingOptions training;
    training.branching = 8;
    training.depth = 3;
    training.num_threads = 1;
    vocabulary_ = Vocabulary::Train(DescriptorType::kOrb, images, training);
    database_ = std::make_unique<KeyFrameDatabase>(vocabulary_->size());
  }

  const LoopSceneOptions& options() const { return options_; }
  Map* map() { return &map_; }
  KeyFrameDatabase* database() { return database_.get(); }
  const Vocabulary& vocabulary() const { return *vocabulary_; }

  // True pose of keyframe k: at angle 10 k degrees on the circle, looking outwards.
  Rigid3d TrueWorldFromCam(int k) const {
    const double a = 2.0 * M_PI * k / options_.keyframes_per_turn;
    const Eigen::Vector3d outward(std::cos(a), 0.0, std::sin(a));
    // Camera z along `outward`, y down (world -y... keep world y as camera y), x = y cross z.
    const Eigen::Vector3d z = outward, y = Eigen::Vector3d::UnitY(), x = y.cross(z);
    Eigen::Matrix3d r;
    r.col(0) = x;
    r.col(1) = y;
    r.col(2) = z;
    return Rigid3d(Eigen::Quaterniond(r), 4.0 * outward);
  }
  // Estimated pose: the true relative motion of every step followed by the same small bias in
  // the camera frame (what a slightly biased odometry accumulates):
  //   est(0) = true(0), est(k) = est(k-1) * true(k-1)^-1 * true(k) * bias.
  // Drift(k) = est(k) * true(k)^-1 maps true world points into the drifted map.
  Rigid3d Drift(int k) const {
    const Rigid3d bias(Eigen::Quaterniond(Eigen::AngleAxisd(options_.drift_yaw_per_keyframe,
                                                            Eigen::Vector3d::UnitY())),
                       options_.drift_per_keyframe);
    Rigid3d est = TrueWorldFromCam(0);
    for (int i = 1; i <= k; ++i) {
      est = est * (TrueWorldFromCam(i - 1).Inverse() * TrueWorldFromCam(i)) * bias;
    }
    return est * TrueWorldFromCam(k).Inverse();
  }
  Rigid3d EstimatedWorldFromCam(int k) const { return Drift(k) * TrueWorldFromCam(k); }

  // Builds keyframe k (k = number built so far) as tracking + local mapping would leave it:
  // associations, connections, spanning tree, BoW, in the map and the database.
  std::shared_ptr<KeyFrame> AddNextKeyFrame() {
    const int k = static_cast<int>(keyframes_.size());
    const Rigid3d true_cam_from_world = TrueWorldFromCam(k).Inverse();
    const Rigid3d est_cam_from_world = EstimatedWorldFromCam(k).Inverse();
    const Rigid3d drift = Drift(k);
    const Camera camera = LoopSceneCamera();
    Features features;
    features.descriptors.type = DescriptorType::kOrb;
    std::vector<double> right_x, depth;
    std::vector<std::shared_ptr<MapPoint>> to_associate;  // per keypoint
    std::vector<int> world_ids;
    for (int j = 0; j < static_cast<int>(points_.size()); ++j) {
      const Eigen::Vector3d true_in_cam = true_cam_from_world * points_[j];
      if (true_in_cam.z() < 0.5) continue;
      if (!camera.InImage(camera.Project(true_in_cam), 10.0)) continue;
      // The point's map position: the existing map point if its creator is close, else new.
      std::shared_ptr<MapPoint> point;
      const auto it = point_of_.find(j);
      if (it != point_of_.end() && k - creator_of_[j] <= options_.association_window) {
        point = it->second;
      }
      // The image measures the true scene; the map holds the drifted estimate.
      const Eigen::Vector3d& in_cam = true_in_cam;
      const Eigen::Vector2d pixel = camera.Project(in_cam);
      if (!camera.InImage(pixel, 4.0)) continue;
      const int octave =
          std::clamp(static_cast<int>(std::floor(std::log(9.0 / in_cam.norm()) / std::log(1.2))), 0, 7);
      cv::Mat d = descriptors_[j].clone();
      for (int b = 0; b < options_.flipped_bits; ++b) {
        const int bit = random_.UniformInt(0, 255);
        d.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
      }
      features.keypoints.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()),
                                      31.0f, 0.0f, 1.0f, octave);
      features.descriptors.data.push_back(d);
      right_x.push_back(camera.RightX(pixel.x(), in_cam.z()));
      depth.push_back(in_cam.z());
      to_associate.push_back(point);
      world_ids.push_back(j);
    }
    Frame frame = Frame::Stereo(static_cast<uint64_t>(k), 0.1 * k, features, camera,
                                LoopSceneScales(), right_x, depth);
    frame.SetPose(est_cam_from_world);
    std::shared_ptr<KeyFrame> kf = map_.NewKeyFrame(frame);
    map_.AddKeyFrame(kf);
    if (k == 0) map_.AddKeyFrameOrigin(kf);
    std::vector<std::shared_ptr<MapPoint>> touched;
    for (int i = 0; i < static_cast<int>(to_associate.size()); ++i) {
      std::shared_ptr<MapPoint> point = to_associate[i];
      if (point == nullptr) {
        point = map_.NewMapPoint(drift * points_[world_ids[i]], kf);
        map_.AddMapPoint(point);
        point_of_[world_ids[i]] = point;
        creator_of_[world_ids[i]] = k;
      }
      Associate(kf, i, point);
      touched.push_back(point);
    }
    for (const auto& p : touched) {
      p->ComputeDistinctiveDescriptor();
      p->UpdateNormalAndDepth();
    }
    kf->UpdateConnections();
    kf->ComputeBow(*vocabulary_);
    database_->Add(kf->id(), kf->bow());
    keyframes_.push_back(kf);
    return kf;
  }

  const std::vector<std::shared_ptr<KeyFrame>>& keyframes() const { return keyframes_; }

  // RMS distance between estimated and true camera centres over the keyframes built so far.
  double CentreRmse() const {
    double sum = 0.0;
    for (int k = 0; k < static_cast<int>(keyframes_.size()); ++k) {
      const Eigen::Vector3d truth = TrueWorldFromCam(k).translation;
      sum += (keyframes_[k]->CameraCenter() - truth).squaredNorm();
    }
    return keyframes_.empty() ? 0.0 : std::sqrt(sum / keyframes_.size());
  }

 private:
  LoopSceneOptions options_;
  Random random_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<cv::Mat> descriptors_;
  std::unique_ptr<Vocabulary> vocabulary_;
  std::unique_ptr<KeyFrameDatabase> database_;
  Map map_;
  std::vector<std::shared_ptr<KeyFrame>> keyframes_;
  std::map<int, std::shared_ptr<MapPoint>> point_of_;
  std::map<int, int> creator_of_;
};

}  // namespace dfslam::loop_testing

#endif  // DFSLAM_TESTS_LOOP_LOOP_TEST_SCENE_H_
