#include "dfslam/geometry/camera.h"

#include <cmath>

#include <Eigen/Dense>

namespace dfslam {
namespace {

// Distortion of a normalized point and its 2x2 Jacobian.
Eigen::Vector2d DistortWithJacobian(const std::array<double, 5>& d, const Eigen::Vector2d& p,
                                    Eigen::Matrix2d* jacobian) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  if (jacobian != nullptr) {
    // d radial / d r2
    const double dradial = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
    const double drx = 2.0 * x * dradial, dry = 2.0 * y * dradial;
    (*jacobian)(0, 0) = radial + x * drx + 2.0 * p1 * y + 6.0 * p2 * x;
    (*jacobian)(0, 1) = x * dry + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 0) = y * drx + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 1) = radial + y * dry + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return {xd, yd};
}

}  // namespace

bool Camera::HasDistortion() const {
  for (double c : distortion) {
    if (c != 0.0) return true;
  }
  return false;
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

bool Camera::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (width <= 0 || height <= 0) return fail("image width and height must be positive");
  if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    return fail("focal lengths fx, fy must be positive and finite");
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) return fail("principal point must be finite");
  for (double c : distortion) {
    if (!std::isfinite(c)) return fail("distortion coefficients must be finite");
  }
  if (!(bf >= 0.0) || !std::isfinite(bf)) return fail("bf must be non-negative and finite");
  if (!(depth_map_factor > 0.0) || !std::isfinite(depth_map_factor)) {
    return fail("depth map factor must be positive");
  }
  return true;
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& point_in_cam) const {
  const double inv_z = 1.0 / point_in_cam.z();
  return {fx * point_in_cam.x() * inv_z + cx, fy * point_in_cam.y() * inv_z + cy};
}

Eigen::Vector2d Camera::ProjectDistorted(const Eigen::Vector3d& point_in_cam) const {
  const Eigen::Vector2d normalized = point_in_cam.head<2>() / point_in_cam.z();
  const Eigen::Vector2d d = DistortNormalized(normalized);
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector3d Camera::Unproject(const Eigen::Vector2d& undistorted_pixel, double depth) const {
  return {(undistorted_pixel.x() - cx) / fx * depth, (undistorted_pixel.y() - cy) / fy * depth, depth};
}

Eigen::Vector2d Camera::DistortNormalized(const Eigen::Vector2d& normalized) const {
  if (!HasDistortion()) return normalized;
  return DistortWithJacobian(distortion, normalized, nullptr);
}

Eigen::Vector2d Camera::UndistortNormalized(const Eigen::Vector2d& distorted) const {
  if (!HasDistortion()) return distorted;
  Eigen::Vector2d p = distorted;  // initial guess
  for (int iter = 0; iter < 30; ++iter) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = DistortWithJacobian(distortion, p, &jacobian) - distorted;
    if (residual.squaredNorm() < 1e-26) break;
    p -= jacobian.partialPivLu().solve(residual);
  }
  return p;
}

Eigen::Vector2d Camera::UndistortPixel(const Eigen::Vector2d& pixel) const {
  if (!HasDistortion()) return pixel;
  const Eigen::Vector2d n = UndistortNormalized({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Eigen::Vector2d Camera::DistortPixel(const Eigen::Vector2d& undistorted_pixel) const {
  if (!HasDistortion()) return undistorted_pixel;
  const Eigen::Vector2d d =
      DistortNormalized({(undistorted_pixel.x() - cx) / fx, (undistorted_pixel.y() - cy) / fy});
  return {fx * d.x() + cx, fy * d.y() + cy};
}

}  // namespace dfslam
