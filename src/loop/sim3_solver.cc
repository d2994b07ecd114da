// Closed-form Sim3 (Horn / Umeyama) and its RANSAC loop (ORB-SLAM2 Sim3Solver).
#include "dfslam/loop/sim3_solver.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"

namespace dfslam {

namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

// Squared reprojection error of a point given in the camera frame; infinity behind the camera.
double ReprojectionError2(const Camera& camera, const Eigen::Vector3d& point_in_cam,
                          const Eigen::Vector2d& pixel) {
  if (!(point_in_cam.z() > 0.0)) return std::numeric_limits<double>::infinity();
  return (camera.Project(point_in_cam) - pixel).squaredNorm();
}

// Iterations needed to draw one all-inlier sample of 3 with `probability`, given the ratio.
int AdaptiveIterations(double probability, double inlier_ratio, int cap) {
  const double w3 = inlier_ratio * inlier_ratio * inlier_ratio;
  if (w3 >= 1.0) return 1;
  if (w3 <= 0.0) return cap;
  const double n = std::ceil(std::log(1.0 - probability) / std::log(1.0 - w3));
  return static_cast<int>(std::clamp(n, 1.0, static_cast<double>(cap)));
}

}  // namespace

bool Sim3RansacOptions::Check(std::string* why) const {
  if (!(probability > 0.0 && probability < 1.0)) {
    return Fail(why, "Sim3RansacOptions.probability must be in (0, 1)");
  }
  if (min_inliers < 3) return Fail(why, "Sim3RansacOptions.min_inliers must be >= 3");
  if (max_iterations < 1) return Fail(why, "Sim3RansacOptions.max_iterations must be >= 1");
  if (!(chi2 > 0.0)) return Fail(why, "Sim3RansacOptions.chi2 must be > 0");
  return true;
}

std::optional<Sim3d> AlignPoints(const std::vector<Eigen::Vector3d>& points1,
                                 const std::vector<Eigen::Vector3d>& points2, bool fix_scale) {
  const size_t n = points1.size();
  if (n < 3 || points2.size() != n) return std::nullopt;
  Eigen::Vector3d mean1 = Eigen::Vector3d::Zero(), mean2 = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) mean1 += points1[i], mean2 += points2[i];
  mean1 /= static_cast<double>(n);
  mean2 /= static_cast<double>(n);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // sum (p1 - m1)(p2 - m2)^T
  double variance2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d c1 = points1[i] - mean1, c2 = points2[i] - mean2;
    covariance += c1 * c2.transpose();
    variance2 += c2.squaredNorm();
  }
  if (!(variance2 > 1e-18)) return std::nullopt;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Rank < 2 (collinear or coincident points): the rotation about the line is unobservable.
  if (!(sv(1) > 1e-9 * std::max(sv(0), 1e-300))) return std::nullopt;
  Eigen::Vector3d sign(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) sign(2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  const double scale = fix_scale ? 1.0 : sv.dot(sign) / variance2;
  if (!(scale > 0.0) || !std::isfinite(scale)) return std::nullopt;
  const Eigen::Vector3d translation = mean1 - scale * (rotation * mean2);
  return Sim3d(scale, Eigen::Quaterniond(rotation), translation);
}

int CountSim3Inliers(const Camera& camera, const std::vector<Sim3Correspondence>& matches,
                     const Sim3d& cam1_from_cam2, double chi2, std::vector<bool>* inliers) {
  const Sim3d cam2_from_cam1 = cam1_from_cam2.Inverse();
  if (inliers != nullptr) inliers->assign(matches.size(), false);
  int count = 0;
  for (size_t i = 0; i < matches.size(); ++i) {
    const Sim3Correspondence& m = matches[i];
    const double e1 = ReprojectionError2(camera, cam1_from_cam2 * m.point2_in_cam2, m.pixel1);
    if (!(e1 < chi2 * m.sigma2_1)) continue;
    const double e2 = ReprojectionError2(camera, cam2_from_cam1 * m.point1_in_cam1, m.pixel2);
    if (!(e2 < chi2 * m.sigma2_2)) continue;
    if (inliers != nullptr) (*inliers)[i] = true;
    ++count;
  }
  return count;
}

Sim3RansacResult EstimateSim3Ransac(const Camera& camera,
                                    const std::vector<Sim3Correspondence>& matches,
                                    const Sim3RansacOptions& options) {
  std::string why;
  CHECK(options.Check(&why)) << why;
  Sim3RansacResult result;
  const int n = static_cast<int>(matches.size());
  if (n < 3 || n < options.min_inliers) return result;

  Random random(options.seed);
  std::vector<int> indices(n);
  std::iota(indices.begin(), indices.end(), 0);
  int needed = AdaptiveIterations(options.probability,
                                  static_cast<double>(options.min_inliers) / n,
                                  options.max_iterations);
  int best_count = -1;
  Sim3d best;
  std::vector<Eigen::Vector3d> sample1(3), sample2(3);
  while (result.num_iterations < needed) {
    ++result.num_iterations;
    for (int k = 0; k < 3; ++k) {  // partial Fisher-Yates: 3 distinct indices
      std::swap(indices[k], indices[random.UniformInt(k, n - 1)]);
      sample1[k] = matches[indices[k]].point1_in_cam1;
      sample2[k] = matches[indices[k]].point2_in_cam2;
    }
    const std::optional<Sim3d> model = AlignPoints(sample1, sample2, options.fix_scale);
    if (!model) continue;
    const int count = CountSim3Inliers(camera, matches, *model, options.chi2, nullptr);
    if (count > best_count) {
      best_count = count;
      best = *model;
      needed = std::max(result.num_iterations,
                        AdaptiveIterations(options.probability,
                                           static_cast<double>(std::max(count, 1)) / n,
                                           options.max_iterations));
    }
  }
  if (best_count < options.min_inliers) return result;

  // Refit on all inliers; keep the refit unless it loses inliers.
  std::vector<bool> inliers;
  CountSim3Inliers(camera, matches, best, options.chi2, &inliers);
  std::vector<Eigen::Vector3d> all1, all2;
  for (int i = 0; i < n; ++i) {
    if (inliers[i]) all1.push_back(matches[i].point1_in_cam1), all2.push_back(matches[i].point2_in_cam2);
  }
  if (const std::optional<Sim3d> refit = AlignPoints(all1, all2, options.fix_scale)) {
    std::vector<bool> refit_inliers;
    const int refit_count = CountSim3Inliers(camera, matches, *refit, options.chi2, &refit_inliers);
    if (refit_count >= best_count) {
      best = *refit;
      best_count = refit_count;
      inliers = std::move(refit_inliers);
    }
  }
  result.success = true;
  result.cam1_from_cam2 = best;
  result.inliers = std::move(inliers);
  result.num_inliers = best_count;
  return result;
}

}  // namespace dfslam
