// Synthetic maps for the mapping tests: world points with random ORB descriptors, keyframes whose
// keypoints are the exact projections of chosen points (plus distractors), and helpers that link
// them as the tracker would.
#ifndef DFSLAM_TESTS_MAPPING_MAPPING_TEST_SCENE_H_
#define DFSLAM_TESTS_MAPPING_MAPPING_TEST_SCENE_H_

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/geometry/camera.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/random.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::mapping_testing {

inline Camera SceneCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = 500.0;
  c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;  // 8 cm baseline (used by stereo keyframes only)
  return c;
}

inline std::vector<double> SceneScales() {
  std::vector<double> s(8);
  for (int l = 0; l < 8; ++l) s[l] = std::pow(1.2, l);
  return s;
}

// Camera at `center` looking along +z, turned by `yaw` radians about the world y axis.
inline Rigid3d CamFromWorldAt(const Eigen::Vector3d& center, double yaw = 0.0) {
  const Eigen::Quaterniond world_from_cam_rotation(
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()));
  return Rigid3d(world_from_cam_rotation, center).Inverse();
}

struct ScenePoint {
  Eigen::Vector3d position;
  cv::Mat descriptor;  // 1 x 32 CV_8UC1
  int octave = 0;
};

class SyntheticWorld {
 public:
  explicit SyntheticWorld(uint64_t seed) : random_(seed) {}

  int AddPoint(const Eigen::Vector3d& position, int octave = 0) {
    points_.push_back({position, RandomDescriptor(), octave});
    return static_cast<int>(points_.size()) - 1;
  }
  // `n` points uniform in the box [lo, hi).
  std::vector<int> AddPoints(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                             int octave = 0) {
    std::vector<int> ids;
    for (int i = 0; i < n; ++i) {
      // One draw per declarator, in the order GCC evaluated them as constructor arguments
      // (right to left; clang goes left to right, which made another scene).
      const double z = random_.Uniform(lo.z(), hi.z()), y = random_.Uniform(lo.y(), hi.y()),
                   x = random_.Uniform(lo.x(), hi.x());
      ids.push_back(AddPoint(Eigen::Vector3d(x, y, z), octave));
    }
    return ids;
  }
  cv::Mat RandomDescriptor() {
    cv::Mat d(1, kOrbDescriptorBytes, CV_8UC1);
    for (int b = 0; b < kOrbDescriptorBytes; ++b) d.at<uint8_t>(0, b) = random_.UniformInt(0, 255);
    return d;
  }
  const ScenePoint& point(int id) const { return points_[id]; }
  int size() const { return static_cast<int>(points_.size()); }
  Random& random() { return random_; }

  // A vocabulary trained on the world's descriptors (shallow: every feature vector node is the
  // root, so BoW-guided searches compare all keypoints).
  std::unique_ptr<Vocabulary> TrainVocabulary() const {
    Descriptors all;
    all.type = DescriptorType::kOrb;
    for (const auto& p : points_) all.data.push_back(p.descriptor);
    VocabularyTrainingOptions options;
    options.branching = 4;
    options.depth = 2;
    options.num_threads = 1;
    return Vocabulary::Train(DescriptorType::kOrb, {all}, options);
  }

 private:
  Random random_;
  std::vector<ScenePoint> points_;
};

struct ViewSpec {
  Rigid3d cam_from_world;
  std::vector<int> points;                       // world points to put as keypoints (if visible)
  int num_distractors = 0;                       // extra keypoints with random descriptors
  bool stereo = false;                           // keypoints get right x and depth
  std::map<int, Eigen::Vector2d> pixel_offsets;  // world id -> pixel error added to its keypoint
  int flipped_bits = 0;                          // descriptor bits flipped per keypoint (noise)
};

inline ViewSpec View(const Rigid3d& cam_from_world, std::vector<int> points,
                     int num_distractors = 0, bool stereo = false, int flipped_bits = 0) {
  ViewSpec spec;
  spec.cam_from_world = cam_from_world;
  spec.points = std::move(points);
  spec.num_distractors = num_distractors;
  spec.stereo = stereo;
  spec.flipped_bits = flipped_bits;
  return spec;
}

struct BuiltKeyFrame {
  std::shared_ptr<KeyFrame> keyframe;
  std::map<int, int> index_of;  // world id -> keypoint index (visible points only)
  std::map<int, int> world_of;  // keypoint index -> world id
};

// Keypoints at the exact projections of the visible spec.points (in that order), then
// distractors; the frame's pose is spec.cam_from_world. Adds the keyframe to the map.
inline BuiltKeyFrame MakeSceneKeyFrame(Map* map, SyntheticWorld* world, const ViewSpec& spec,
                                       uint64_t frame_index, bool add_to_map = true) {
  const Camera camera = SceneCamera();
  Features features;
  features.descriptors.type = DescriptorType::kOrb;
  std::vector<double> right_x, depth;
  BuiltKeyFrame built;
  for (int id : spec.points) {
    const ScenePoint& p = world->point(id);
    const Eigen::Vector3d in_cam = spec.cam_from_world * p.position;
    if (in_cam.z() < 0.1) continue;
    Eigen::Vector2d pixel = camera.Project(in_cam);
    if (!camera.InImage(pixel, 4.0)) continue;
    const auto offset = spec.pixel_offsets.find(id);
    if (offset != spec.pixel_offsets.end()) pixel += offset->second;
    const int index = static_cast<int>(features.keypoints.size());
    built.index_of[id] = index;
    built.world_of[index] = id;
    features.keypoints.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()),
                                    31.0f, 0.0f, 1.0f, p.octave);
    cv::Mat d = p.descriptor.clone();
    for (int b = 0; b < spec.flipped_bits; ++b) {
      const int bit = world->random().UniformInt(0, 255);
      d.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
    }
    features.descriptors.data.push_back(d);
    right_x.push_back(spec.stereo ? camera.RightX(pixel.x(), in_cam.z()) : -1.0);
    depth.push_back(spec.stereo ? in_cam.z() : -1.0);
  }
  for (int i = 0; i < spec.num_distractors; ++i) {
    Random& r = world->random();
    const double y = r.Uniform(5, camera.height - 5), x = r.Uniform(5, camera.width - 5);
    features.keypoints.emplace_back(static_cast<float>(x), static_cast<float>(y), 31.0f, 0.0f, 1.0f,
                                    0);
    features.descriptors.data.push_back(world->RandomDescriptor());
    right_x.push_back(-1.0);
    depth.push_back(-1.0);
  }
  const double t = 0.1 * static_cast<double>(frame_index);
  Frame frame = spec.stereo
                    ? Frame::Stereo(frame_index, t, features, camera, SceneScales(), right_x, depth)
                    : Frame::Monocular(frame_index, t, features, camera, SceneScales());
  frame.SetPose(spec.cam_from_world);
  built.keyframe = map->NewKeyFrame(frame);
  if (add_to_map) map->AddKeyFrame(built.keyframe);
  return built;
}

// A map point at the world position of `id`, observed by each keyframe where it is visible.
inline std::shared_ptr<MapPoint> AddObservedPoint(Map* map, const SyntheticWorld& world, int id,
                                                  const std::vector<const BuiltKeyFrame*>& views,
                                                  const Eigen::Vector3d* position = nullptr) {
  std::shared_ptr<MapPoint> point;
  for (const BuiltKeyFrame* view : views) {
    const auto it = view->index_of.find(id);
    if (it == view->index_of.end()) continue;
    if (point == nullptr) {
      point = map->NewMapPoint(position != nullptr ? *position : world.point(id).position,
                               view->keyframe);
    }
    Associate(view->keyframe, it->second, point);
  }
  if (point == nullptr) return nullptr;
  point->ComputeDistinctiveDescriptor();
  point->UpdateNormalAndDepth();
  map->AddMapPoint(point);
  return point;
}

}  // namespace dfslam::mapping_testing

#endif  // DFSLAM_TESTS_MAPPING_MAPPING_TEST_SCENE_H_
