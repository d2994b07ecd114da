// One image (or stereo pair / RGB-D pair) as the tracker sees it.
//
//   Frame f = Frame::Rgbd(index, timestamp, features, camera, level_scales, depth_image);
//   f.SetPose(cam_from_world);
//   auto near = f.features().FeaturesInArea(u, v, radius);
//
// Sensors differ only in the factories: Monocular (no depth), Rgbd (depth read from the depth
// image at the detected keypoint, virtual right coordinate u - bf / z) and Stereo (right
// coordinates and depths from the caller: stereo matching lives in the match module). After
// that, one representation (FrameFeatures) serves every sensor.
//
// Ownership: a Frame owns its pose, its keypoint -> map point associations (shared_ptr, null for
// none), outlier flags and BoW vectors, and shares the immutable FrameFeatures with the keyframe
// made from it. Frame ids are plain sequence numbers given by the caller (the tracker); the Map
// issues only keyframe and map point ids.
//
// Thread safety: none. A Frame belongs to the thread that builds it (tracking); copy it to hand
// it elsewhere. Reading MapPoints through it is safe (MapPoint locks itself).
#ifndef DFSLAM_MAP_FRAME_H_
#define DFSLAM_MAP_FRAME_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame_features.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/bow_vector.h"

namespace dfslam {

class MapPoint;
class KeyFrame;
class Vocabulary;

// Where a map point falls in a frame, for the search by projection (ORB-SLAM2 isInFrustum's
// mTrackProjX / mTrackProjXR / mTrackProjY / mnTrackScaleLevel / mTrackViewCos).
struct FrustumProjection {
  double u = 0.0;            // undistorted pixel x
  double v = 0.0;            // undistorted pixel y
  double right_u = -1.0;     // right-image x: u - bf / z for stereo and RGB-D, -1 for monocular
  double depth = 0.0;        // z in the camera frame
  double distance = 0.0;     // distance from the camera centre
  double viewing_cos = 0.0;  // cos of the angle between the viewing ray and the mean normal
  int predicted_level = 0;   // MapPoint::PredictScale(distance)
};

// Default number of levels above the leaves for feature vectors. ORB-SLAM2 uses 4 on its L = 6
// tree, i.e. nodes at depth 2; our shipped vocabularies have L = 4, so 2 levels up gives the same
// depth (4 would be the root: BoW-guided search would degrade to brute force).
constexpr int kDefaultFeatureVectorLevelsUp = 2;

class Frame {
 public:
  // Monocular: right_x = depth = -1 for every keypoint.
  static Frame Monocular(uint64_t index, double timestamp, const Features& features,
                         const Camera& camera, const std::vector<double>& level_scales,
                         const FrameOptions& options = {});
  // RGB-D: `depth_image` registered to the colour image, CV_16UC1 or CV_32FC1, raw values divided
  // by camera.depth_map_factor give metres; read at the (rounded) detected keypoint. camera.bf
  // must be > 0 (virtual baseline). Throws InvalidArgument for a wrong size or type.
  static Frame Rgbd(uint64_t index, double timestamp, const Features& features,
                    const Camera& camera, const std::vector<double>& level_scales,
                    const cv::Mat& depth_image, const FrameOptions& options = {});
  // Stereo: right_x and depth per keypoint (<= 0 for no match), as found by the stereo matcher.
  static Frame Stereo(uint64_t index, double timestamp, const Features& features,
                      const Camera& camera, const std::vector<double>& level_scales,
                      std::vector<double> right_x, std::vector<double> depth,
                      const FrameOptions& options = {});

  uint64_t index() const { return index_; }
  double timestamp() const { return timestamp_; }
  SensorType sensor() const { return sensor_; }
  const FrameFeatures& features() const { return *features_; }
  const std::shared_ptr<const FrameFeatures>& shared_features() const { return features_; }
  int size() const { return features_->size(); }

  // Pose (optional until set).
  bool HasPose() const { return cam_from_world_.has_value(); }
  void SetPose(const Rigid3d& cam_from_world);
  const Rigid3d& cam_from_world() const;  // CHECK-fails without a pose
  Rigid3d world_from_cam() const { return cam_from_world().Inverse(); }
  Eigen::Vector3d CameraCenter() const;  // camera centre in world coordinates

  // Keypoint -> map point associations (null: none) and outlier flags, one per keypoint.
  const std::shared_ptr<MapPoint>& map_point(int i) const { return map_points_[i]; }
  const std::vector<std::shared_ptr<MapPoint>>& map_points() const { return map_points_; }
  void SetMapPoint(int i, std::shared_ptr<MapPoint> point);
  void ClearMapPoint(int i);
  bool IsOutlier(int i) const { return outliers_[i]; }
  void SetOutlier(int i, bool outlier) { outliers_[i] = outlier; }
  // Number of non-null associations that are not outliers.
  int NumTrackedPoints() const;

  // Reference keyframe chosen by the tracker (may be null).
  const std::shared_ptr<KeyFrame>& reference_keyframe() const { return reference_keyframe_; }
  void SetReferenceKeyFrame(std::shared_ptr<KeyFrame> keyframe);

  // BoW and feature vectors, computed on demand (a no-op if already computed).
  void ComputeBow(const Vocabulary& vocabulary, int levels_up = kDefaultFeatureVectorLevelsUp);
  bool HasBow() const { return has_bow_; }
  const BowVector& bow() const { return bow_; }
  const FeatureVector& feature_vector() const { return feature_vector_; }

  // World point behind keypoint i at its depth; nullopt without depth. Needs a pose.
  std::optional<Eigen::Vector3d> UnprojectStereo(int i) const;

  // Projection of a (non-bad) map point for the search by projection, or nullopt when it is
  // behind the camera, outside the undistorted bounds, outside the point's scale-invariance
  // range [MinDistanceInvariance, MaxDistanceInvariance] or seen at a viewing angle whose cos is
  // below viewing_cos_limit (ORB-SLAM2 uses 0.5). Needs a pose.
  std::optional<FrustumProjection> ProjectInFrustum(const MapPoint& point,
                                                    double viewing_cos_limit) const;

 private:
  Frame(uint64_t index, double timestamp, SensorType sensor,
        std::shared_ptr<const FrameFeatures> features);

  uint64_t index_ = 0;
  double timestamp_ = 0.0;
  SensorType sensor_ = SensorType::kMonocular;
  std::shared_ptr<const FrameFeatures> features_;
  std::optional<Rigid3d> cam_from_world_;
  Eigen::Vector3d camera_center_ = Eigen::Vector3d::Zero();
  std::vector<std::shared_ptr<MapPoint>> map_points_;
  std::vector<bool> outliers_;
  std::shared_ptr<KeyFrame> reference_keyframe_;
  bool has_bow_ = false;
  BowVector bow_;
  FeatureVector feature_vector_;
};

}  // namespace dfslam

#endif  // DFSLAM_MAP_FRAME_H_
