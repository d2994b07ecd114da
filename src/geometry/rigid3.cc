#include "dfslam/geometry/rigid3.h"

#include <algorithm>
#include <cmath>

namespace dfslam {

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix4d& m) {
  return FromMatrix3x4(m.topRows<3>());
}

Rigid3d Rigid3d::FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& m) {
  // Project the rotation block onto SO(3) so slightly non-orthonormal input (text files with
  // few digits) still gives a proper rotation.
  const Eigen::Matrix3d r = m.leftCols<3>();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d rot = svd.matrixU() * svd.matrixV().transpose();
  if (rot.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1;
    rot = u * svd.matrixV().transpose();
  }
  return Rigid3d(Eigen::Quaterniond(rot), m.col(3));
}

Eigen::Matrix4d Rigid3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix3x4() const { return ToMatrix().topRows<3>(); }

Eigen::Matrix4d Sim3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

double RotationAngle(const Eigen::Quaterniond& q) {
  const double w = std::min(1.0, std::abs(q.normalized().w()));
  return 2.0 * std::acos(w);
}

}  // namespace dfslam
