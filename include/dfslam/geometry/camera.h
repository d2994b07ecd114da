// Pinhole camera with radial-tangential distortion (OpenCV / ORB-SLAM2 coefficient order
// k1 k2 p1 p2 k3), optional rectified stereo (Camera.bf) and RGB-D depth scale.
//
// Conventions: the camera frame has x right, y down, z forward. "Pixel" means a distorted
// image coordinate as the sensor records it; "undistorted pixel" is K * normalized point.
#ifndef DFSLAM_GEOMETRY_CAMERA_H_
#define DFSLAM_GEOMETRY_CAMERA_H_

#include <array>
#include <string>

#include <Eigen/Core>

namespace dfslam {

struct Camera {
  int width = 0;   // image width in pixels
  int height = 0;  // image height in pixels
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // intrinsics in pixels
  // Radial-tangential distortion k1 k2 p1 p2 k3 (all zero: no distortion).
  std::array<double, 5> distortion{{0.0, 0.0, 0.0, 0.0, 0.0}};
  // Stereo baseline times fx (pixels * metres) for rectified stereo and RGB-D; 0 for monocular.
  double bf = 0.0;
  // RGB-D: raw depth value = depth in metres * depth_map_factor (TUM: 5000). 1 for metric float depth.
  double depth_map_factor = 1.0;

  bool HasDistortion() const;
  bool IsStereo() const { return bf > 0.0; }
  // Stereo baseline in metres (0 if monocular).
  double Baseline() const { return fx > 0.0 ? bf / fx : 0.0; }
  Eigen::Matrix3d K() const;

  // Checks intrinsics are positive and finite; writes the reason into *why if not.
  bool Check(std::string* why) const;

  // Undistorted pixel of a point in the camera frame (z must be > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  // Distorted (sensor) pixel of a point in the camera frame.
  Eigen::Vector2d ProjectDistorted(const Eigen::Vector3d& point_in_cam) const;
  // Point in the camera frame at `depth` (its z) behind an undistorted pixel.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& undistorted_pixel, double depth) const;
  // Right-image x coordinate of a point at depth z in a rectified stereo pair: u - bf / z.
  double RightX(double undistorted_u, double depth) const { return undistorted_u - bf / depth; }

  // Applies the distortion model to a normalized image point (x/z, y/z).
  Eigen::Vector2d DistortNormalized(const Eigen::Vector2d& normalized) const;
  // Inverts DistortNormalized by Gauss-Newton; exact to ~1e-12 inside the image.
  Eigen::Vector2d UndistortNormalized(const Eigen::Vector2d& distorted) const;
  // Sensor pixel -> undistorted pixel, and back.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;
  Eigen::Vector2d DistortPixel(const Eigen::Vector2d& undistorted_pixel) const;

  bool InImage(const Eigen::Vector2d& pixel, double border = 0.0) const {
    return pixel.x() >= border && pixel.y() >= border && pixel.x() < width - border &&
           pixel.y() < height - border;
  }
};

}  // namespace dfslam

#endif  // DFSLAM_GEOMETRY_CAMERA_H_
