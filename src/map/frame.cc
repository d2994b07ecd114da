#include "dfslam/map/frame.h"

#include <cmath>
#include <utility>

#include "dfslam/map/keyframe.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

namespace {

// Depth in metres at (x, y) of a CV_16UC1 / CV_32FC1 depth image; -1 when missing.
double DepthAt(const cv::Mat& depth_image, float x, float y, double depth_map_factor) {
  const int u = static_cast<int>(std::lround(x));
  const int v = static_cast<int>(std::lround(y));
  if (u < 0 || v < 0 || u >= depth_image.cols || v >= depth_image.rows) return -1.0;
  const double raw = depth_image.type() == CV_16UC1
                         ? static_cast<double>(depth_image.at<uint16_t>(v, u))
                         : static_cast<double>(depth_image.at<float>(v, u));
  const double z = raw / depth_map_factor;
  return (z > 0.0 && std::isfinite(z)) ? z : -1.0;
}

}  // namespace

Frame::Frame(uint64_t index, double timestamp, SensorType sensor,
             std::shared_ptr<const FrameFeatures> features)
    : index_(index), timestamp_(timestamp), sensor_(sensor), features_(std::move(features)) {
  map_points_.assign(features_->size(), nullptr);
  outliers_.assign(features_->size(), false);
}

Frame Frame::Monocular(uint64_t index, double timestamp, const Features& features,
                       const Camera& camera, const std::vector<double>& level_scales,
                       const FrameOptions& options) {
  return Frame(
      index, timestamp, SensorType::kMonocular,
      std::make_shared<const FrameFeatures>(features, camera, level_scales, std::vector<double>(),
                                            std::vector<double>(), options));
}

Frame Frame::Rgbd(uint64_t index, double timestamp, const Features& features, const Camera& camera,
                  const std::vector<double>& level_scales, const cv::Mat& depth_image,
                  const FrameOptions& options) {
  if (depth_image.type() != CV_16UC1 && depth_image.type() != CV_32FC1) {
    throw InvalidArgument(DescribeProblem("", "depth image", "must be CV_16UC1 or CV_32FC1"));
  }
  if (depth_image.cols != camera.width || depth_image.rows != camera.height) {
    throw InvalidArgument(DescribeProblem(
        "", "depth image",
        "is " + std::to_string(depth_image.cols) + "x" + std::to_string(depth_image.rows) +
            ", the camera " + std::to_string(camera.width) + "x" + std::to_string(camera.height)));
  }
  if (!(camera.bf > 0.0) || !(camera.depth_map_factor > 0.0)) {
    throw InvalidArgument(
        DescribeProblem("", "Camera", "RGB-D needs bf > 0 and depth_map_factor > 0"));
  }
  const size_t n = features.keypoints.size();
  std::vector<double> depth(n, -1.0);
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2f& p = features.keypoints[i].pt;  // depth is registered to the raw image
    depth[i] = DepthAt(depth_image, p.x, p.y, camera.depth_map_factor);
  }
  // Right coordinates need the undistorted u: build once without them, then fill them in.
  FrameFeatures without_right(features, camera, level_scales, {}, depth, options);
  std::vector<double> right_x(n, -1.0);
  for (size_t i = 0; i < n; ++i) {
    if (depth[i] > 0.0) right_x[i] = camera.RightX(without_right.undistorted(i).pt.x, depth[i]);
  }
  return Frame(index, timestamp, SensorType::kRgbd,
               std::make_shared<const FrameFeatures>(
                   features, camera, level_scales, std::move(right_x), std::move(depth), options));
}

Frame Frame::Stereo(uint64_t index, double timestamp, const Features& features,
                    const Camera& camera, const std::vector<double>& level_scales,
                    std::vector<double> right_x, std::vector<double> depth,
                    const FrameOptions& options) {
  if (!(camera.bf > 0.0)) {
    throw InvalidArgument(DescribeProblem("", "Camera", "stereo needs bf > 0"));
  }
  if (right_x.size() != depth.size()) {
    throw InvalidArgument(DescribeProblem("", "right_x / depth", "differ in size"));
  }
  for (size_t i = 0; i < depth.size(); ++i) {
    if (!(depth[i] > 0.0) || !(right_x[i] >= 0.0)) depth[i] = right_x[i] = -1.0;
  }
  return Frame(index, timestamp, SensorType::kStereo,
               std::make_shared<const FrameFeatures>(
                   features, camera, level_scales, std::move(right_x), std::move(depth), options));
}

void Frame::SetPose(const Rigid3d& cam_from_world) {
  cam_from_world_ = cam_from_world;
  camera_center_ = cam_from_world.Inverse().translation;
}

const Rigid3d& Frame::cam_from_world() const {
  CHECK(cam_from_world_.has_value()) << "Frame " << index_ << " has no pose";
  return *cam_from_world_;
}

Eigen::Vector3d Frame::CameraCenter() const {
  CHECK(cam_from_world_.has_value()) << "Frame " << index_ << " has no pose";
  return camera_center_;
}

void Frame::SetMapPoint(int i, std::shared_ptr<MapPoint> point) {
  map_points_[i] = std::move(point);
  outliers_[i] = false;
}

void Frame::ClearMapPoint(int i) {
  map_points_[i] = nullptr;
  outliers_[i] = false;
}

int Frame::NumTrackedPoints() const {
  int n = 0;
  for (size_t i = 0; i < map_points_.size(); ++i) {
    if (map_points_[i] != nullptr && !outliers_[i]) ++n;
  }
  return n;
}

void Frame::SetReferenceKeyFrame(std::shared_ptr<KeyFrame> keyframe) {
  reference_keyframe_ = std::move(keyframe);
}

void Frame::ComputeBow(const Vocabulary& vocabulary, int levels_up) {
  if (has_bow_) return;
  vocabulary.Transform(features_->descriptors(), &bow_, &feature_vector_, levels_up);
  has_bow_ = true;
}

std::optional<Eigen::Vector3d> Frame::UnprojectStereo(int i) const {
  const std::optional<Eigen::Vector3d> in_cam = features_->UnprojectToCamera(i);
  if (!in_cam) return std::nullopt;
  return cam_from_world().Inverse() * *in_cam;
}

std::optional<FrustumProjection> Frame::ProjectInFrustum(const MapPoint& point,
                                                         double viewing_cos_limit) const {
  const Eigen::Vector3d in_world = point.position();
  const Eigen::Vector3d in_cam = cam_from_world() * in_world;
  if (!(in_cam.z() > 0.0)) return std::nullopt;
  const Camera& camera = features_->camera();
  const Eigen::Vector2d uv = camera.Project(in_cam);
  if (!features_->bounds().Contains(uv.x(), uv.y())) return std::nullopt;
  const Eigen::Vector3d ray = in_world - camera_center_;
  const double distance = ray.norm();
  if (distance < point.MinDistanceInvariance() || distance > point.MaxDistanceInvariance()) {
    return std::nullopt;
  }
  const double viewing_cos = ray.dot(point.normal()) / distance;
  if (viewing_cos < viewing_cos_limit) return std::nullopt;
  FrustumProjection p;
  p.u = uv.x();
  p.v = uv.y();
  p.right_u = sensor_ == SensorType::kMonocular ? -1.0 : camera.RightX(uv.x(), in_cam.z());
  p.depth = in_cam.z();
  p.distance = distance;
  p.viewing_cos = viewing_cos;
  p.predicted_level = point.PredictScale(distance);
  return p;
}

}  // namespace dfslam
