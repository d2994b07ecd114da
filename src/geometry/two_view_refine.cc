// Non-linear refinement of a two-view motion on the Sampson error (the first-order geometric
// epipolar error). ORB-SLAM2 uses the minimal-set F directly and relies on the bundle adjustment
// that follows; the linear F of a few hundred noisy matches gives translation directions that are
// several degrees off, so we polish the essential matrix here before the hypotheses are checked.
#include <Eigen/Dense>
#include <cmath>

#include "geometry/two_view_internal.h"

namespace dfslam::two_view_internal {
namespace {

constexpr int kParams = 5;  // rotation increment (3) + translation tangent step (2)

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Two unit vectors orthogonal to t (and to each other).
Eigen::Matrix<double, 3, 2> TangentBasis(const Eigen::Vector3d& t) {
  const Eigen::Vector3d helper =
      std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Matrix<double, 3, 2> basis;
  basis.col(0) = t.cross(helper).normalized();
  basis.col(1) = t.cross(basis.col(0)).normalized();
  return basis;
}

Motion Perturb(const Motion& motion, const Eigen::Matrix<double, 3, 2>& basis,
               const Eigen::Matrix<double, kParams, 1>& delta) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d increment = angle > 0
                                        ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
  return {increment * motion.rotation, (motion.translation + basis * delta.tail<2>()).normalized()};
}

// Sampson errors of the inliers, in pixels.
Eigen::VectorXd SampsonResiduals(const Motion& motion, const Eigen::Matrix3d& K,
                                 const std::vector<Eigen::Vector2d>& pixels1,
                                 const std::vector<Eigen::Vector2d>& pixels2,
                                 const std::vector<int>& inliers) {
  const Eigen::Matrix3d f = FundamentalFromMotion(motion, K);
  Eigen::VectorXd residuals(inliers.size());
  for (size_t k = 0; k < inliers.size(); ++k) {
    const Eigen::Vector3d x1 = pixels1[inliers[k]].homogeneous();
    const Eigen::Vector3d x2 = pixels2[inliers[k]].homogeneous();
    const Eigen::Vector3d fx1 = f * x1;
    const Eigen::Vector3d ftx2 = f.transpose() * x2;
    const double denominator = fx1.head<2>().squaredNorm() + ftx2.head<2>().squaredNorm();
    residuals(k) = x2.dot(fx1) / std::sqrt(denominator);
  }
  return residuals;
}

double HuberCost(const Eigen::VectorXd& residuals, double delta) {
  double cost = 0.0;
  for (int i = 0; i < residuals.size(); ++i) {
    const double a = std::abs(residuals(i));
    cost += a <= delta ? a * a : 2.0 * delta * a - delta * delta;
  }
  return cost;
}

Eigen::VectorXd HuberWeights(const Eigen::VectorXd& residuals, double delta) {
  Eigen::VectorXd weights(residuals.size());
  for (int i = 0; i < residuals.size(); ++i) {
    const double a = std::abs(residuals(i));
    weights(i) = a <= delta ? 1.0 : delta / a;
  }
  return weights;
}

}  // namespace

Eigen::Matrix3d FundamentalFromMotion(const Motion& motion, const Eigen::Matrix3d& K) {
  const Eigen::Matrix3d k_inv = K.inverse();
  return k_inv.transpose() * Skew(motion.translation) * motion.rotation * k_inv;
}

Motion RefineEpipolarMotion(const Motion& motion, const Eigen::Matrix3d& K,
                            const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2,
                            const std::vector<bool>& inliers, double huber_px, int iterations) {
  std::vector<int> used;
  for (size_t i = 0; i < inliers.size(); ++i) {
    if (inliers[i]) used.push_back(static_cast<int>(i));
  }
  if (used.size() < static_cast<size_t>(kParams)) return motion;
  Motion current = motion;
  Eigen::VectorXd residuals = SampsonResiduals(current, K, pixels1, pixels2, used);
  double cost = HuberCost(residuals, huber_px);
  double lambda = 1e-3;
  constexpr double kStep = 1e-7;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    const Eigen::Matrix<double, 3, 2> basis = TangentBasis(current.translation);
    Eigen::MatrixXd jacobian(used.size(), kParams);
    for (int p = 0; p < kParams; ++p) {
      Eigen::Matrix<double, kParams, 1> delta = Eigen::Matrix<double, kParams, 1>::Zero();
      delta(p) = kStep;
      const Eigen::VectorXd plus =
          SampsonResiduals(Perturb(current, basis, delta), K, pixels1, pixels2, used);
      const Eigen::VectorXd minus =
          SampsonResiduals(Perturb(current, basis, -delta), K, pixels1, pixels2, used);
      jacobian.col(p) = (plus - minus) / (2 * kStep);
    }
    // Iteratively reweighted: Huber weights limit the pull of the few outliers among the inliers.
    const Eigen::VectorXd weights = HuberWeights(residuals, huber_px);
    const Eigen::Matrix<double, kParams, kParams> jtj =
        jacobian.transpose() * weights.asDiagonal() * jacobian;
    const Eigen::Matrix<double, kParams, 1> jtr =
        jacobian.transpose() * weights.cwiseProduct(residuals);
    bool improved = false;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      Eigen::Matrix<double, kParams, kParams> damped = jtj;
      damped.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, kParams, 1> delta = damped.ldlt().solve(-jtr);
      const Motion candidate = Perturb(current, basis, delta);
      const Eigen::VectorXd candidate_residuals =
          SampsonResiduals(candidate, K, pixels1, pixels2, used);
      const double candidate_cost = HuberCost(candidate_residuals, huber_px);
      if (std::isfinite(candidate_cost) && candidate_cost < cost) {
        const double relative_decrease = (cost - candidate_cost) / cost;
        current = candidate;
        residuals = candidate_residuals;
        cost = candidate_cost;
        lambda = std::max(lambda * 0.1, 1e-9);
        improved = true;
        if (relative_decrease < 1e-10) return current;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  return current;
}

}  // namespace dfslam::two_view_internal
