// Motion recovery for two-view initialisation: decomposition of H and F into motion hypotheses,
// and the triangulation check that picks one (after ORB-SLAM2's Initializer::ReconstructH/F and
// CheckRT).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "dfslam/util/logging.h"
#include "geometry/two_view_internal.h"

namespace dfslam::two_view_internal {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// K^-1 H K with two nearly equal singular values has no usable translation (ORB-SLAM2: 1.00001).
constexpr double kMinSingularValueRatio = 1.00001;

bool IsFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

double SquaredReprojectionError(const Eigen::Matrix3d& K, const Eigen::Vector3d& point_in_cam,
                                const Eigen::Vector2d& pixel) {
  const double inv_z = 1.0 / point_in_cam.z();
  const double u =
      K(0, 0) * point_in_cam.x() * inv_z + K(0, 1) * point_in_cam.y() * inv_z + K(0, 2);
  const double v = K(1, 1) * point_in_cam.y() * inv_z + K(1, 2);
  return (Eigen::Vector2d(u, v) - pixel).squaredNorm();
}

}  // namespace

HypothesisCheck CheckMotion(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
                            const Eigen::Matrix3d& K, const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2,
                            const std::vector<bool>& inliers, double max_squared_error) {
  const size_t n = pixels1.size();
  HypothesisCheck check;
  check.points_in_cam1.assign(n, Eigen::Vector3d::Zero());
  check.triangulated.assign(n, false);

  Eigen::Matrix<double, 3, 4> projection1 = Eigen::Matrix<double, 3, 4>::Zero();
  projection1.leftCols<3>() = K;
  Eigen::Matrix<double, 3, 4> projection2;
  projection2.leftCols<3>() = K * rotation;
  projection2.col(3) = K * translation;
  const Eigen::Vector3d center2_in_cam1 = -rotation.transpose() * translation;

  std::vector<double> cos_parallaxes;
  cos_parallaxes.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (!inliers[i]) continue;
    const Eigen::Vector3d point1 = TriangulateDlt(projection1, projection2, pixels1[i], pixels2[i]);
    if (!IsFinite(point1)) continue;
    const Eigen::Vector3d ray1 = point1;
    const Eigen::Vector3d ray2 = point1 - center2_in_cam1;
    const double cos_parallax = ray1.dot(ray2) / (ray1.norm() * ray2.norm());
    // Depth signs are meaningless without parallax: such points only have to reproject.
    const bool has_parallax = cos_parallax < kLowParallaxCos;
    if (point1.z() <= 0.0 && has_parallax) continue;
    const Eigen::Vector3d point2 = rotation * point1 + translation;
    if (point2.z() <= 0.0 && has_parallax) continue;
    if (!(SquaredReprojectionError(K, point1, pixels1[i]) <= max_squared_error)) continue;
    if (!(SquaredReprojectionError(K, point2, pixels2[i]) <= max_squared_error)) continue;
    cos_parallaxes.push_back(cos_parallax);
    check.points_in_cam1[i] = point1;
    check.triangulated[i] = has_parallax;
    ++check.num_good;
  }
  if (!cos_parallaxes.empty()) {
    // Ascending cosine = descending parallax; ORB-SLAM2 reports the 51st largest (or the smallest
    // when there are fewer), a robust "enough points see parallax" measure.
    std::sort(cos_parallaxes.begin(), cos_parallaxes.end());
    const size_t index = std::min<size_t>(50, cos_parallaxes.size() - 1);
    check.parallax_deg = std::acos(std::clamp(cos_parallaxes[index], -1.0, 1.0)) * kRadToDeg;
    const double median = cos_parallaxes[(cos_parallaxes.size() - 1) / 2];
    check.median_parallax_deg = std::acos(std::clamp(median, -1.0, 1.0)) * kRadToDeg;
  }
  return check;
}

std::vector<Motion> DecomposeHomography(const Eigen::Matrix3d& h2_from_1, const Eigen::Matrix3d& K,
                                        std::string* why) {
  const Eigen::Matrix3d a = K.inverse() * h2_from_1 * K;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  const double s = u.determinant() * v.determinant();
  const double d1 = svd.singularValues()(0);
  const double d2 = svd.singularValues()(1);
  const double d3 = svd.singularValues()(2);
  if (!(d3 > 0.0) || !std::isfinite(d1)) {
    *why = "degenerate homography (singular K^-1 H K)";
    return {};
  }
  if (d1 / d2 < kMinSingularValueRatio || d2 / d3 < kMinSingularValueRatio) {
    *why = "no parallax: singular values of K^-1 H K too close (pure rotation or static camera)";
    return {};
  }
  const double d1s = d1 * d1, d2s = d2 * d2, d3s = d3 * d3;
  const double aux1 = std::sqrt((d1s - d2s) / (d1s - d3s));
  const double aux3 = std::sqrt((d2s - d3s) / (d1s - d3s));
  const double x1[] = {aux1, aux1, -aux1, -aux1};
  const double x3[] = {aux3, -aux3, aux3, -aux3};
  const double root = std::sqrt((d1s - d2s) * (d2s - d3s));

  std::vector<Motion> motions;
  motions.reserve(8);
  // d' = d2: rotation about the second axis by theta.
  const double sin_theta = root / ((d1 + d3) * d2);
  const double cos_theta = (d2s + d1 * d3) / ((d1 + d3) * d2);
  const double sin_thetas[] = {sin_theta, -sin_theta, -sin_theta, sin_theta};
  for (int i = 0; i < 4; ++i) {
    Eigen::Matrix3d rp;
    rp << cos_theta, 0, -sin_thetas[i], 0, 1, 0, sin_thetas[i], 0, cos_theta;
    const Eigen::Vector3d tp = Eigen::Vector3d(x1[i], 0, -x3[i]) * (d1 - d3);
    motions.push_back({s * u * rp * v.transpose(), (u * tp).normalized()});
  }
  // d' = -d2: a reflection-like rotation by phi.
  const double sin_phi = root / ((d1 - d3) * d2);
  const double cos_phi = (d1 * d3 - d2s) / ((d1 - d3) * d2);
  const double sin_phis[] = {sin_phi, -sin_phi, -sin_phi, sin_phi};
  for (int i = 0; i < 4; ++i) {
    Eigen::Matrix3d rp;
    rp << cos_phi, 0, sin_phis[i], 0, -1, 0, sin_phis[i], 0, -cos_phi;
    const Eigen::Vector3d tp = Eigen::Vector3d(x1[i], 0, x3[i]) * (d1 + d3);
    motions.push_back({s * u * rp * v.transpose(), (u * tp).normalized()});
  }
  return motions;
}

std::vector<Motion> DecomposeFundamental(const Eigen::Matrix3d& f21, const Eigen::Matrix3d& K) {
  const Eigen::Matrix3d e = K.transpose() * f21 * K;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  const Eigen::Vector3d t = u.col(2).normalized();
  Eigen::Matrix3d w;
  w << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  Eigen::Matrix3d r1 = u * w * v.transpose();
  if (r1.determinant() < 0) r1 = -r1;
  Eigen::Matrix3d r2 = u * w.transpose() * v.transpose();
  if (r2.determinant() < 0) r2 = -r2;
  return {{r1, t}, {r2, t}, {r1, -t}, {r2, -t}};
}

void SelectMotion(const std::vector<Motion>& hypotheses, const Eigen::Matrix3d& K,
                  const std::vector<Eigen::Vector2d>& pixels1,
                  const std::vector<Eigen::Vector2d>& pixels2, const std::vector<bool>& inliers,
                  double ambiguity_ratio, const TwoViewOptions& options, TwoViewResult* result) {
  CHECK(!hypotheses.empty());
  const double max_squared_error = 4.0 * options.sigma * options.sigma;
  std::vector<HypothesisCheck> checks;
  checks.reserve(hypotheses.size());
  size_t best = 0;
  for (size_t i = 0; i < hypotheses.size(); ++i) {
    checks.push_back(CheckMotion(hypotheses[i].rotation, hypotheses[i].translation, K, pixels1,
                                 pixels2, inliers, max_squared_error));
    if (checks[i].num_good > checks[best].num_good) best = i;
  }
  int second_good = 0;
  for (size_t i = 0; i < checks.size(); ++i) {
    if (i != best) second_good = std::max(second_good, checks[i].num_good);
  }
  const HypothesisCheck& winner = checks[best];
  result->parallax_deg = winner.parallax_deg;
  const int num_inliers = result->num_inliers;
  std::ostringstream why;
  // Parallax first: with a static or purely rotating camera every other test is noise.
  if (!(winner.parallax_deg > options.min_parallax_deg)) {
    why << "parallax too low: " << winner.parallax_deg << " deg <= min_parallax_deg "
        << options.min_parallax_deg;
  } else if (winner.num_good < options.min_triangulated) {
    why << "too few triangulated points: " << winner.num_good << " < min_triangulated "
        << options.min_triangulated;
  } else if (!(winner.num_good > options.min_good_fraction * num_inliers)) {
    why << "too few good points: " << winner.num_good << " of " << num_inliers
        << " inliers (need > " << options.min_good_fraction << ")";
  } else if (!(second_good < ambiguity_ratio * winner.num_good)) {
    why << "ambiguous motion: second best hypothesis has " << second_good << " good points vs "
        << winner.num_good;
  }
  VLOG(1) << "two-view " << (result->used_homography ? "H" : "F") << ": best " << winner.num_good
          << " good, second " << second_good << ", inliers " << num_inliers << ", parallax "
          << winner.parallax_deg << " deg, median " << winner.median_parallax_deg
          << " deg, rotation "
          << Eigen::AngleAxisd(hypotheses[best].rotation).angle() * kRadToDeg << " deg";
  if (!why.str().empty()) {
    result->failure = why.str();
    return;
  }
  const Motion& motion = hypotheses[best];
  Eigen::Matrix<double, 3, 4> cam2_from_cam1;
  cam2_from_cam1.leftCols<3>() = motion.rotation;
  cam2_from_cam1.col(3) = motion.translation.normalized();
  result->cam2_from_cam1 = Rigid3d::FromMatrix3x4(cam2_from_cam1);
  result->points_in_cam1 = winner.points_in_cam1;
  result->triangulated = winner.triangulated;
  result->num_triangulated =
      static_cast<int>(std::count(winner.triangulated.begin(), winner.triangulated.end(), true));
  result->success = true;
  result->failure.clear();
}

}  // namespace dfslam::two_view_internal
