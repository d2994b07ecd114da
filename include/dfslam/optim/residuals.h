// Residual functors of the back end, automatically differentiated (ceres::AutoDiffCostFunction)
// except AnalyticReprojectionError, the bundle-adjustment hot path.
// Each has `static ceres::CostFunction* Create(...)`; the caller (usually a ceres::Problem) owns
// the returned object. Residuals are in pixels multiplied by sqrt(information), so the squared
// norm of a residual is the chi-square value that the outlier gates test.
//
// Parameter blocks follow dfslam/optim/manifolds.h: PoseBlock [q(xyzw), t] for cam_from_world,
// Sim3Block [q(xyzw), t, log_scale].
#ifndef DFSLAM_OPTIM_RESIDUALS_H_
#define DFSLAM_OPTIM_RESIDUALS_H_

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "dfslam/geometry/camera.h"
#include "dfslam/optim/manifolds.h"

namespace dfslam {

// The pinhole part of a Camera that the residuals need (observations are undistorted).
struct PinholeIntrinsics {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  double bf = 0.0;  // stereo baseline * fx; only stereo residuals use it

  static PinholeIntrinsics FromCamera(const Camera& camera) {
    return {camera.fx, camera.fy, camera.cx, camera.cy, camera.bf};
  }
};

namespace optim_internal {

// x_b = R x_a + t for a PoseBlock b_from_a.
template <typename T>
Eigen::Matrix<T, 3, 1> TransformByPose(const T* b_from_a, const Eigen::Matrix<T, 3, 1>& x_a) {
  const Eigen::Map<const Eigen::Quaternion<T>> rotation(b_from_a);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(b_from_a + 4);
  return rotation * x_a + translation;
}

// Writes measurement - projection for kDim = 2 (u, v) or 3 (u, v, u_right = u - bf / z).
template <int kDim, typename T>
void ProjectionResidual(const PinholeIntrinsics& k, const Eigen::Matrix<double, kDim, 1>& measured,
                        double sqrt_information, const Eigen::Matrix<T, 3, 1>& x_cam, T* residual) {
  static_assert(kDim == 2 || kDim == 3, "mono (2) or stereo (3) residuals only");
  const T inv_z = T(1.0) / x_cam.z();
  const T u = k.fx * x_cam.x() * inv_z + k.cx;
  const T v = k.fy * x_cam.y() * inv_z + k.cy;
  residual[0] = sqrt_information * (measured(0) - u);
  residual[1] = sqrt_information * (measured(1) - v);
  if constexpr (kDim == 3) {
    residual[2] = sqrt_information * (measured(2) - (u - k.bf * inv_z));
  }
}

}  // namespace optim_internal

// Reprojection of a free point by a free pose: parameters (cam_from_world PoseBlock, point 3).
// kDim = 2: monocular (u, v); kDim = 3: stereo / RGB-D (u, v, u_right).
template <int kDim>
class ReprojectionError {
 public:
  using Measurement = Eigen::Matrix<double, kDim, 1>;

  ReprojectionError(const PinholeIntrinsics& intrinsics, const Measurement& measured,
                    double sqrt_information)
      : intrinsics_(intrinsics), measured_(measured), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* cam_from_world, const T* point_in_world, T* residual) const {
    const Eigen::Matrix<T, 3, 1> x_world(point_in_world[0], point_in_world[1], point_in_world[2]);
    optim_internal::ProjectionResidual<kDim, T>(
        intrinsics_, measured_, sqrt_information_,
        optim_internal::TransformByPose(cam_from_world, x_world), residual);
    return true;
  }

  static ceres::CostFunction* Create(const PinholeIntrinsics& intrinsics,
                                     const Measurement& measured, double sqrt_information) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, kDim, kPoseBlockSize, 3>(
        new ReprojectionError(intrinsics, measured, sqrt_information));
  }

 private:
  PinholeIntrinsics intrinsics_;
  Measurement measured_;
  double sqrt_information_;
};

// The same residual as ReprojectionError<kDim> with hand-written Jacobians: the BA hot path
// (Jacobian evaluation was ~40% of a 20k-observation solve with autodiff; see
// docs/optimisation.md). The pose Jacobian is written so that J_ambient * P = J_tangent where
// P is the PlusJacobian of EigenQuaternionManifold (P^T P = I), so it is exact in the tangent
// space only: use it ONLY with NewPoseManifold(). Tested against ReprojectionError<kDim> and
// numeric differentiation.
template <int kDim>
class AnalyticReprojectionError final : public ceres::SizedCostFunction<kDim, kPoseBlockSize, 3> {
 public:
  using Measurement = Eigen::Matrix<double, kDim, 1>;

  AnalyticReprojectionError(const PinholeIntrinsics& intrinsics, const Measurement& measured,
                            double sqrt_information)
      : intrinsics_(intrinsics), measured_(measured), sqrt_information_(sqrt_information) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Quaterniond> rotation(parameters[0]);
    const Eigen::Map<const Eigen::Vector3d> translation(parameters[0] + 4);
    const Eigen::Map<const Eigen::Vector3d> point(parameters[1]);
    const Eigen::Matrix3d r = rotation.toRotationMatrix();
    const Eigen::Vector3d rotated = r * point;
    const Eigen::Vector3d x_cam = rotated + translation;
    optim_internal::ProjectionResidual<kDim, double>(intrinsics_, measured_, sqrt_information_,
                                                     x_cam, residuals);
    if (jacobians == nullptr) return true;
    // d residual / d x_cam.
    const double s = sqrt_information_, inv_z = 1.0 / x_cam.z(), inv_z2 = inv_z * inv_z;
    const PinholeIntrinsics& k = intrinsics_;
    Eigen::Matrix<double, kDim, 3> d_xcam;
    d_xcam.row(0) << -s * k.fx * inv_z, 0.0, s * k.fx * x_cam.x() * inv_z2;
    d_xcam.row(1) << 0.0, -s * k.fy * inv_z, s * k.fy * x_cam.y() * inv_z2;
    if constexpr (kDim == 3) {
      d_xcam.row(2) << -s * k.fx * inv_z, 0.0, s * (k.fx * x_cam.x() - k.bf) * inv_z2;
    }
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, kDim, kPoseBlockSize, Eigen::RowMajor>> j(jacobians[0]);
      // Left perturbation exp(delta) * q rotates by 2 |delta|: d x_cam / d delta = -2 [R X]x.
      Eigen::Matrix3d minus_two_skew;
      minus_two_skew << 0.0, 2.0 * rotated.z(), -2.0 * rotated.y(),  //
          -2.0 * rotated.z(), 0.0, 2.0 * rotated.x(),                //
          2.0 * rotated.y(), -2.0 * rotated.x(), 0.0;
      // P^T for Eigen's (x, y, z, w) layout: P = [w I - [v]x ; -v^T].
      const double w = rotation.w(), x = rotation.x(), y = rotation.y(), z = rotation.z();
      Eigen::Matrix<double, 3, 4> p_transpose;
      p_transpose << w, -z, y, -x,  //
          z, w, -x, -y,             //
          -y, x, w, -z;
      j.template leftCols<4>() = (d_xcam * minus_two_skew) * p_transpose;
      j.template rightCols<3>() = d_xcam;
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, kDim, 3, Eigen::RowMajor>> j(jacobians[1]);
      j = d_xcam * r;
    }
    return true;
  }

  static ceres::CostFunction* Create(const PinholeIntrinsics& intrinsics,
                                     const Measurement& measured, double sqrt_information) {
    return new AnalyticReprojectionError(intrinsics, measured, sqrt_information);
  }

 private:
  PinholeIntrinsics intrinsics_;
  Measurement measured_;
  double sqrt_information_;
};

// Reprojection of a FIXED point by a free pose (motion-only BA): parameter (cam_from_world).
template <int kDim>
class PoseOnlyReprojectionError {
 public:
  using Measurement = Eigen::Matrix<double, kDim, 1>;

  PoseOnlyReprojectionError(const PinholeIntrinsics& intrinsics, const Measurement& measured,
                            double sqrt_information, const Eigen::Vector3d& point_in_world)
      : intrinsics_(intrinsics),
        measured_(measured),
        sqrt_information_(sqrt_information),
        point_in_world_(point_in_world) {}

  template <typename T>
  bool operator()(const T* cam_from_world, T* residual) const {
    optim_internal::ProjectionResidual<kDim, T>(
        intrinsics_, measured_, sqrt_information_,
        optim_internal::TransformByPose<T>(cam_from_world, point_in_world_.cast<T>()), residual);
    return true;
  }

  static ceres::CostFunction* Create(const PinholeIntrinsics& intrinsics,
                                     const Measurement& measured, double sqrt_information,
                                     const Eigen::Vector3d& point_in_world) {
    return new ceres::AutoDiffCostFunction<PoseOnlyReprojectionError, kDim, kPoseBlockSize>(
        new PoseOnlyReprojectionError(intrinsics, measured, sqrt_information, point_in_world));
  }

 private:
  PinholeIntrinsics intrinsics_;
  Measurement measured_;
  double sqrt_information_;
  Eigen::Vector3d point_in_world_;
};

// Sim3 refinement between two keyframes: parameter (Sim3Block a_from_b). With inverse = false a
// FIXED point given in camera b is mapped into camera a (x_a = s R x_b + t) and compared with its
// keypoint in image a; with inverse = true a point given in camera a is mapped into camera b by
// the inverse similarity and compared with its keypoint in image b. Monocular residual (u, v).
class Sim3ProjectionError {
 public:
  Sim3ProjectionError(const PinholeIntrinsics& intrinsics, const Eigen::Vector2d& measured,
                      double sqrt_information, const Eigen::Vector3d& point, bool inverse)
      : intrinsics_(intrinsics),
        measured_(measured),
        sqrt_information_(sqrt_information),
        point_(point),
        inverse_(inverse) {}

  template <typename T>
  bool operator()(const T* a_from_b, T* residual) const {
    using std::exp;
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(a_from_b);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(a_from_b + 4);
    const T scale = exp(a_from_b[7]);
    const Eigen::Matrix<T, 3, 1> x = point_.cast<T>();
    const Eigen::Matrix<T, 3, 1> mapped =
        inverse_ ? Eigen::Matrix<T, 3, 1>(rotation.conjugate() * (x - translation) / scale)
                 : Eigen::Matrix<T, 3, 1>(scale * (rotation * x) + translation);
    optim_internal::ProjectionResidual<2, T>(intrinsics_, measured_, sqrt_information_, mapped,
                                             residual);
    return true;
  }

  static ceres::CostFunction* Create(const PinholeIntrinsics& intrinsics,
                                     const Eigen::Vector2d& measured, double sqrt_information,
                                     const Eigen::Vector3d& point, bool inverse) {
    return new ceres::AutoDiffCostFunction<Sim3ProjectionError, 2, kSim3BlockSize>(
        new Sim3ProjectionError(intrinsics, measured, sqrt_information, point, inverse));
  }

 private:
  PinholeIntrinsics intrinsics_;
  Eigen::Vector2d measured_;
  double sqrt_information_;
  Eigen::Vector3d point_;
  bool inverse_;
};

// Pose-graph edge between vertices i and j (Sim3Blocks i_from_world, j_from_world) with a
// measured similarity j_from_i. The error similarity E = j_from_i_measured * i_from_world *
// (j_from_world)^-1 is the identity at a perfect fit; the residual is
// weight * [t_E (3), 2 vec(q_E) (3), log s_E (1)], a first-order approximation of the Sim3
// logarithm (exact to first order around the optimum, cheaper and smooth everywhere).
class Sim3EdgeError {
 public:
  Sim3EdgeError(const Sim3d& j_from_i, double weight) : measured_(j_from_i), weight_(weight) {}

  template <typename T>
  bool operator()(const T* i_from_world, const T* j_from_world, T* residual) const {
    using std::exp;
    const Eigen::Map<const Eigen::Quaternion<T>> q_iw(i_from_world);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_iw(i_from_world + 4);
    const Eigen::Map<const Eigen::Quaternion<T>> q_jw(j_from_world);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_jw(j_from_world + 4);
    const T log_s_iw = i_from_world[7];
    const T log_s_jw = j_from_world[7];
    // world_from_j = (1/s_jw) R_jw^T (x - t_jw).
    const Eigen::Quaternion<T> q_wj = q_jw.conjugate();
    const T s_wj = exp(-log_s_jw);
    const Eigen::Matrix<T, 3, 1> t_wj = -(s_wj * (q_wj * t_jw));
    // i_from_j = i_from_world * world_from_j.
    const T s_iw = exp(log_s_iw);
    const Eigen::Quaternion<T> q_ij = q_iw * q_wj;
    const Eigen::Matrix<T, 3, 1> t_ij = s_iw * (q_iw * t_wj) + t_iw;
    // E = j_from_i_measured * i_from_j.
    const Eigen::Quaternion<T> q_m = measured_.rotation.cast<T>();
    const Eigen::Quaternion<T> q_e = q_m * q_ij;
    const Eigen::Matrix<T, 3, 1> t_e =
        T(measured_.scale) * (q_m * t_ij) + measured_.translation.cast<T>();
    const T sign = q_e.w() < T(0.0) ? T(-1.0) : T(1.0);
    for (int k = 0; k < 3; ++k) {
      residual[k] = weight_ * t_e(k);
      residual[3 + k] = weight_ * T(2.0) * sign * q_e.vec()(k);
    }
    residual[6] = weight_ * (T(std::log(measured_.scale)) + log_s_iw - log_s_jw);
    return true;
  }

  static ceres::CostFunction* Create(const Sim3d& j_from_i, double weight) {
    return new ceres::AutoDiffCostFunction<Sim3EdgeError, 7, kSim3BlockSize, kSim3BlockSize>(
        new Sim3EdgeError(j_from_i, weight));
  }

 private:
  Sim3d measured_;
  double weight_;
};

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_RESIDUALS_H_
