// A 3-D landmark: position in the world, the keyframes that observe it (keyframe -> keypoint
// index), a reference keyframe, a representative descriptor, mean viewing direction and
// scale-invariance distance range, tracking statistics and a bad / replaced state for culling
// and fusion.
//
// Ownership: the Map owns map points through std::shared_ptr; keyframes and frames hold strong
// references to the points they observe; a point refers to keyframes only weakly (observations,
// reference keyframe), and to its replacement strongly (the replacement chain is acyclic).
//
// Thread safety: every method may be called from any thread. Two mutexes, as ORB-SLAM2:
//   position mutex - position, normal, distance range and predicted-scale data;
//   features mutex - observations, reference keyframe, descriptor, counters, bad / replaced.
// No method holds one of them while calling a keyframe or another point. ORB-SLAM2's static
// global mutex (held by the optimisers while writing positions) is replaced by
// Map::update_mutex(), which callers hold for whole-map changes.
#ifndef DFSLAM_MAP_MAP_POINT_H_
#define DFSLAM_MAP_MAP_POINT_H_

#include <Eigen/Core>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/util/ids.h"

namespace dfslam {

// One observation of a point: the keyframe and the index of its keypoint.
struct Observation {
  std::shared_ptr<KeyFrame> keyframe;
  int index = -1;
};

// Margins on the scale-invariance range used by the projection tests (ORB-SLAM2: 0.8, 1.2).
constexpr double kMinDistanceMargin = 0.8;
constexpr double kMaxDistanceMargin = 1.2;

class MapPoint {
 public:
  // Use Map::NewMapPoint. `reference` is the keyframe that created the point (its first
  // observer); it must not be null.
  MapPoint(MapIdKey, MapPointId id, const Eigen::Vector3d& position_in_world,
           const std::shared_ptr<KeyFrame>& reference);
  // Use Map::RestoreMapPoint (map loading): as above with the saved creator id, which may
  // differ from the reference keyframe's (the creator may have been culled).
  MapPoint(MapIdKey, MapPointId id, KeyFrameId first_keyframe_id,
           const Eigen::Vector3d& position_in_world, const std::shared_ptr<KeyFrame>& reference);
  MapPoint(const MapPoint&) = delete;
  MapPoint& operator=(const MapPoint&) = delete;

  MapPointId id() const { return id_; }
  // Id of the keyframe that created the point (ORB-SLAM2 mnFirstKFid).
  KeyFrameId first_keyframe_id() const { return first_keyframe_id_; }

  // Position (position mutex).
  Eigen::Vector3d position() const;
  void SetPosition(const Eigen::Vector3d& position_in_world);
  // Mean unit viewing direction (point minus camera centres), zero until UpdateNormalAndDepth.
  Eigen::Vector3d normal() const;

  // Observations (features mutex). A stereo/RGB-D observation (keypoint with depth) counts twice
  // in NumObservations, as in ORB-SLAM2.
  void AddObservation(const std::shared_ptr<KeyFrame>& keyframe, int index);
  // Removes keyframe's observation; if the reference keyframe goes, the oldest remaining observer
  // becomes the reference; with <= 2 observations left the point sets itself bad.
  void EraseObservation(const KeyFrame& keyframe);
  std::vector<Observation> Observations() const;  // live observers, ordered by keyframe id
  int NumObservations() const;
  int IndexInKeyFrame(KeyFrameId keyframe) const;  // -1 if not observed there
  bool IsInKeyFrame(KeyFrameId keyframe) const { return IndexInKeyFrame(keyframe) >= 0; }
  std::shared_ptr<KeyFrame> reference_keyframe() const;

  // Representative descriptor: of the observed descriptors, the one with the least median
  // distance (Hamming for ORB, L2 for TFeat; dispatched once per call) to the other observed
  // descriptors (median of n - 1 values, lower one for even counts; ties: the observation of
  // the smallest keyframe id). A single row of the keyframes' descriptor type; empty until the
  // first call with an observation.
  void ComputeDistinctiveDescriptor();
  Descriptors descriptor() const;

  // Recomputes the normal from all observers and the distance range from the reference
  // keyframe: max_distance = d * scale[level], min_distance = max_distance / scale[last level],
  // with d the distance to the reference camera centre and level the reference keypoint's octave.
  void UpdateNormalAndDepth();
  double MinDistance() const;
  double MaxDistance() const;
  double MinDistanceInvariance() const { return kMinDistanceMargin * MinDistance(); }
  double MaxDistanceInvariance() const { return kMaxDistanceMargin * MaxDistance(); }
  // Pyramid level at which the point should appear from `distance`:
  // ceil(log(max_distance / distance) / log(scale_factor)), clamped to [0, levels - 1] (a 1e-9
  // tolerance keeps exact level boundaries on the lower level).
  int PredictScale(double distance) const;

  // Tracking statistics: frames where the point was predicted visible, and actually matched.
  void IncreaseVisible(int n = 1);
  void IncreaseFound(int n = 1);
  int visible() const;
  int found() const;
  double FoundRatio() const;  // found / visible (0 if never visible)

  // Map loading only (map_io.h): sets the saved normal, distance range, descriptor and
  // counters (observations come through AddObservation, the reference through the constructor).
  void RestoreState(const Eigen::Vector3d& normal, double min_distance, double max_distance,
                    Descriptors descriptor, int visible, int found);

  // Culls the point: clears its observations (and the keyframes' matches) and marks it bad.
  // The caller removes it from the Map (Map::EraseMapPoint).
  void SetBadFlag();
  bool IsBad() const;
  // Fusion: moves every observation to `other` (or drops it where `other` is already seen in
  // that keyframe), adds the counters to it, recomputes its descriptor, marks this point bad and
  // replaced by `other`. The caller removes this point from the Map.
  void Replace(const std::shared_ptr<MapPoint>& other);
  std::shared_ptr<MapPoint> replaced_by() const;

 private:
  struct ObservationLink {
    std::weak_ptr<KeyFrame> keyframe;
    int index = -1;
    bool stereo = false;
  };

  const MapPointId id_;
  const KeyFrameId first_keyframe_id_;

  mutable std::mutex mutex_position_;
  Eigen::Vector3d position_;
  Eigen::Vector3d normal_ = Eigen::Vector3d::Zero();
  double min_distance_ = 0.0;
  double max_distance_ = 0.0;
  int num_levels_ = 1;
  double log_scale_factor_ = 0.0;

  mutable std::mutex mutex_features_;
  std::map<KeyFrameId, ObservationLink> observations_;
  int num_observations_ = 0;
  std::weak_ptr<KeyFrame> reference_;
  Descriptors descriptor_;
  int visible_ = 1;
  int found_ = 1;
  bool bad_ = false;
  std::shared_ptr<MapPoint> replaced_by_;
};

// Links keypoint `index` of `keyframe` and `point` both ways (KeyFrame::AddMapPoint +
// MapPoint::AddObservation).
void Associate(const std::shared_ptr<KeyFrame>& keyframe, int index,
               const std::shared_ptr<MapPoint>& point);

}  // namespace dfslam

#endif  // DFSLAM_MAP_MAP_POINT_H_
