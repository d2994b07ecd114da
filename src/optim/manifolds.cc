#include "dfslam/optim/manifolds.h"

#include <ceres/product_manifold.h>

#include <cmath>

namespace dfslam {

PoseBlock ToPoseBlock(const Rigid3d& b_from_a) {
  const Eigen::Vector4d q = b_from_a.rotation.coeffs();  // x y z w
  const Eigen::Vector3d& t = b_from_a.translation;
  return {q[0], q[1], q[2], q[3], t[0], t[1], t[2]};
}

Rigid3d FromPoseBlock(const double* block) {
  return Rigid3d(Eigen::Quaterniond(block[3], block[0], block[1], block[2]),
                 Eigen::Vector3d(block[4], block[5], block[6]));
}

Sim3Block ToSim3Block(const Sim3d& b_from_a) {
  const Eigen::Vector4d q = b_from_a.rotation.coeffs();
  const Eigen::Vector3d& t = b_from_a.translation;
  return {q[0], q[1], q[2], q[3], t[0], t[1], t[2], std::log(b_from_a.scale)};
}

Sim3d FromSim3Block(const double* block) {
  return Sim3d(std::exp(block[7]), Eigen::Quaterniond(block[3], block[0], block[1], block[2]),
               Eigen::Vector3d(block[4], block[5], block[6]));
}

std::unique_ptr<ceres::Manifold> NewPoseManifold() {
  return std::make_unique<
      ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>>();
}

std::unique_ptr<ceres::Manifold> NewSim3Manifold(bool fix_scale) {
  if (fix_scale) {
    using Fixed = ceres::ProductManifold<ceres::EigenQuaternionManifold,
                                         ceres::EuclideanManifold<3>, ceres::SubsetManifold>;
    return std::make_unique<Fixed>(ceres::EigenQuaternionManifold(), ceres::EuclideanManifold<3>(),
                                   ceres::SubsetManifold(1, {0}));
  }
  return std::make_unique<ceres::ProductManifold<
      ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>, ceres::EuclideanManifold<1>>>();
}

}  // namespace dfslam
