// A map, vocabulary, local mapper (deterministic mode: ProcessQueue after every frame) and
// tracker over a SyntheticWorld, for the tracking tests.
#ifndef DFSLAM_TESTS_TRACKING_TRACKING_RIG_H_
#define DFSLAM_TESTS_TRACKING_TRACKING_RIG_H_

#include <memory>
#include <optional>
#include <vector>

#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/mapping/local_mapping.h"
#include "dfslam/tracking/tracker.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "tracking/tracking_test_support.h"

namespace dfslam::tracking_testing {

inline TrackerOptions RigTrackerOptions(SensorType sensor, DescriptorType type) {
  TrackerOptions options;
  options.sensor = sensor;
  options.thresholds = Thresholds(type);
  options.fps = 30.0;
  options.close_point_depth = sensor == SensorType::kMonocular ? 0.0 : 3.2;  // 40 baselines
  return options;
}

class TrackingRig {
 public:
  TrackingRig(const WorldOptions& world_options, SensorType sensor,
              const TrackerOptions* tracker_options = nullptr)
      : world_(world_options), sensor_(sensor) {
    vocabulary_ = world_.TrainVocabulary();
    database_ = std::make_unique<KeyFrameDatabase>(vocabulary_->size());
    LocalMappingOptions mapping;
    mapping.sensor = sensor;
    mapping.thresholds = Thresholds(world_options.type);
    mapping.close_point_depth = sensor == SensorType::kMonocular ? 0.0 : 3.2;
    mapper_ = std::make_unique<LocalMapper>(&map_, vocabulary_.get(), database_.get(), mapping);
    const TrackerOptions options = tracker_options != nullptr
                                       ? *tracker_options
                                       : RigTrackerOptions(sensor, world_options.type);
    tracker_ = std::make_unique<Tracker>(&map_, vocabulary_.get(), database_.get(), mapper_.get(),
                                         options);
  }

  Frame MakeFrame(uint64_t index, const Rigid3d& cam_from_world, const ViewOptions& view = {},
                  bool with_depth = true) const {
    const uint64_t seed = 1000 + index;
    if (sensor_ == SensorType::kMonocular) {
      return world_.MonocularFrame(index, cam_from_world, view, seed);
    }
    if (sensor_ == SensorType::kStereo)
      return world_.StereoFrame(index, cam_from_world, view, seed);
    return world_.RgbdFrame(index, cam_from_world, view, seed, with_depth);
  }

  // A frame of the rig's sensor that sees nothing of the world: 600 clutter keypoints.
  Frame ClutterFrame(uint64_t index) const {
    if (sensor_ == SensorType::kMonocular) {
      return Frame::Monocular(index, 0.1 * index, world_.Clutter(600, 5000 + index),
                              world_.camera(), world_.scales());
    }
    return world_.ClutterRgbdFrame(index, 600, 5000 + index);
  }

  // Tracks one frame and lets local mapping process what the tracker queued.
  std::optional<Rigid3d> Step(Frame frame) {
    std::optional<Rigid3d> pose = tracker_->Track(std::move(frame));
    mapper_->ProcessQueue();
    return pose;
  }

  const SyntheticWorld& world() const { return world_; }
  Map& map() { return map_; }
  Tracker& tracker() { return *tracker_; }
  LocalMapper& mapper() { return *mapper_; }
  KeyFrameDatabase& database() { return *database_; }
  const Vocabulary& vocabulary() const { return *vocabulary_; }

 private:
  SyntheticWorld world_;
  SensorType sensor_;
  std::unique_ptr<Vocabulary> vocabulary_;
  std::unique_ptr<KeyFrameDatabase> database_;
  Map map_;
  std::unique_ptr<LocalMapper> mapper_;
  std::unique_ptr<Tracker> tracker_;
};

// Everything the tracker could change in a map, for "untouched" checks.
struct MapSnapshot {
  std::vector<KeyFrameId> keyframe_ids;
  std::vector<Rigid3d> keyframe_poses;
  std::vector<MapPointId> point_ids;
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> visible, found, observations;

  static MapSnapshot Of(const Map& map) {
    MapSnapshot s;
    for (const auto& kf : map.KeyFrames()) {
      s.keyframe_ids.push_back(kf->id());
      s.keyframe_poses.push_back(kf->cam_from_world());
    }
    for (const auto& p : map.MapPoints()) {
      s.point_ids.push_back(p->id());
      s.positions.push_back(p->position());
      s.visible.push_back(p->visible());
      s.found.push_back(p->found());
      s.observations.push_back(p->NumObservations());
    }
    return s;
  }

  bool operator==(const MapSnapshot& o) const {
    if (keyframe_ids != o.keyframe_ids || point_ids != o.point_ids || visible != o.visible ||
        found != o.found || observations != o.observations) {
      return false;
    }
    for (size_t i = 0; i < keyframe_poses.size(); ++i) {
      if (keyframe_poses[i].translation != o.keyframe_poses[i].translation ||
          keyframe_poses[i].rotation.coeffs() != o.keyframe_poses[i].rotation.coeffs()) {
        return false;
      }
    }
    return positions == o.positions;
  }
};

// World position of the camera centre of a cam_from_world pose.
inline Eigen::Vector3d Center(const Rigid3d& cam_from_world) {
  return cam_from_world.Inverse().translation;
}

}  // namespace dfslam::tracking_testing

#endif  // DFSLAM_TESTS_TRACKING_TRACKING_RIG_H_
