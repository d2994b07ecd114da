// Rigid (SE3) and similarity (Sim3) transforms. Name variables by the frames they map:
// `cam_from_world` maps world coordinates into the camera frame, `world_from_cam` the reverse.
#ifndef DFSLAM_GEOMETRY_RIGID3_H_
#define DFSLAM_GEOMETRY_RIGID3_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dfslam {

// x_b = rotation * x_a + translation for a transform named b_from_a.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r.normalized()), translation(t) {}

  static Rigid3d FromMatrix(const Eigen::Matrix4d& m);
  static Rigid3d FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& m);
  Eigen::Matrix4d ToMatrix() const;
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;

  Rigid3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation.conjugate();
    return Rigid3d(r_inv, -(r_inv * translation));
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  // (c_from_b * b_from_a) = c_from_a.
  Rigid3d operator*(const Rigid3d& b_from_a) const {
    return Rigid3d(rotation * b_from_a.rotation, rotation * b_from_a.translation + translation);
  }
};

// x_b = scale * rotation * x_a + translation.
struct Sim3d {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Sim3d() = default;
  Sim3d(double s, const Eigen::Quaterniond& r, const Eigen::Vector3d& t)
      : scale(s), rotation(r.normalized()), translation(t) {}
  explicit Sim3d(const Rigid3d& rigid) : scale(1.0), rotation(rigid.rotation), translation(rigid.translation) {}

  Sim3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation.conjugate();
    return Sim3d(1.0 / scale, r_inv, -(r_inv * translation) / scale);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return scale * (rotation * x) + translation; }
  Sim3d operator*(const Sim3d& b_from_a) const {
    return Sim3d(scale * b_from_a.scale, rotation * b_from_a.rotation,
                 scale * (rotation * b_from_a.translation) + translation);
  }
  Eigen::Matrix4d ToMatrix() const;
};

// Angle of the rotation in radians, in [0, pi].
double RotationAngle(const Eigen::Quaterniond& q);

}  // namespace dfslam

#endif  // DFSLAM_GEOMETRY_RIGID3_H_
