// Two-view reconstruction for monocular initialisation: H and F estimation, RANSAC over shared
// minimal sets, model selection (after ORB-SLAM2's Initializer). Motion recovery lives in
// two_view_motion.cc.
#include "dfslam/geometry/two_view.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "geometry/two_view_internal.h"

namespace dfslam {
namespace {

using two_view_internal::ModelScore;

constexpr int kMinimalSetSize = 8;

// Isotropic-per-axis normalisation used by ORB-SLAM2: zero mean, unit mean absolute deviation.
// normalized = transform * pixel.
struct Normalized {
  std::vector<Eigen::Vector2d> points;
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();
};

Normalized Normalize(const std::vector<Eigen::Vector2d>& pixels) {
  Normalized out;
  const size_t n = pixels.size();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : pixels) mean += p;
  mean /= static_cast<double>(n);
  Eigen::Vector2d deviation = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : pixels) deviation += (p - mean).cwiseAbs();
  deviation /= static_cast<double>(n);
  // All points on one line (or one point): keep that axis unscaled rather than divide by zero.
  const double sx = deviation.x() > 0.0 ? 1.0 / deviation.x() : 1.0;
  const double sy = deviation.y() > 0.0 ? 1.0 / deviation.y() : 1.0;
  out.points.reserve(n);
  for (const Eigen::Vector2d& p : pixels)
    out.points.emplace_back(sx * (p.x() - mean.x()), sy * (p.y() - mean.y()));
  out.transform << sx, 0, -sx * mean.x(), 0, sy, -sy * mean.y(), 0, 0, 1;
  return out;
}

// DLT on already normalised points, using the matches listed in `indices`.
Eigen::Matrix3d HomographyDlt(const std::vector<Eigen::Vector2d>& p1,
                              const std::vector<Eigen::Vector2d>& p2,
                              const std::vector<int>& indices) {
  Eigen::MatrixXd a(2 * indices.size(), 9);
  for (size_t r = 0; r < indices.size(); ++r) {
    const double u1 = p1[indices[r]].x(), v1 = p1[indices[r]].y();
    const double u2 = p2[indices[r]].x(), v2 = p2[indices[r]].y();
    a.row(2 * r) << 0, 0, 0, -u1, -v1, -1, v2 * u1, v2 * v1, v2;
    a.row(2 * r + 1) << u1, v1, 1, 0, 0, 0, -u2 * u1, -u2 * v1, -u2;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d hm;
  hm << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return hm;
}

// 8-point algorithm with rank-2 enforcement on already normalised points.
Eigen::Matrix3d FundamentalEightPoint(const std::vector<Eigen::Vector2d>& p1,
                                      const std::vector<Eigen::Vector2d>& p2,
                                      const std::vector<int>& indices) {
  // At least 9 rows so that the full V of the SVD is 9x9 for the minimal set too.
  const size_t rows = std::max<size_t>(indices.size(), 9);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows, 9);
  for (size_t r = 0; r < indices.size(); ++r) {
    const double u1 = p1[indices[r]].x(), v1 = p1[indices[r]].y();
    const double u2 = p2[indices[r]].x(), v2 = p2[indices[r]].y();
    a.row(r) << u2 * u1, u2 * v1, u2, v2 * u1, v2 * v1, v2, u1, v1, 1;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd f = svd.matrixV().col(8);
  Eigen::Matrix3d fm;
  fm << f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd2(fm, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sv = svd2.singularValues();
  sv(2) = 0.0;
  return svd2.matrixU() * sv.asDiagonal() * svd2.matrixV().transpose();
}

std::vector<int> AllIndices(size_t n) {
  std::vector<int> all(n);
  for (size_t i = 0; i < n; ++i) all[i] = static_cast<int>(i);
  return all;
}

void CheckMatchSizes(const std::vector<Eigen::Vector2d>& pixels1,
                     const std::vector<Eigen::Vector2d>& pixels2, size_t min_size,
                     const char* function) {
  if (pixels1.size() != pixels2.size()) {
    std::ostringstream msg;
    msg << "pixels1 has " << pixels1.size() << " entries but pixels2 has " << pixels2.size();
    throw InvalidArgument(DescribeProblem(function, "pixels", msg.str()));
  }
  if (pixels1.size() < min_size) {
    std::ostringstream msg;
    msg << "needs at least " << min_size << " matches, got " << pixels1.size();
    throw InvalidArgument(DescribeProblem(function, "pixels", msg.str()));
  }
  for (size_t i = 0; i < pixels1.size(); ++i) {
    if (!pixels1[i].allFinite() || !pixels2[i].allFinite()) {
      throw InvalidArgument(
          DescribeProblem(function, "pixels[" + std::to_string(i) + "]", "not finite"));
    }
  }
}

// Draws `iterations` sets of 8 distinct match indices (distinct within a set), shared by H and F.
std::vector<std::vector<int>> DrawMinimalSets(size_t n, int iterations, uint64_t seed) {
  Random random(seed);
  std::vector<std::vector<int>> sets(iterations);
  for (std::vector<int>& set : sets) {
    std::vector<int> available = AllIndices(n);
    set.resize(kMinimalSetSize);
    for (int j = 0; j < kMinimalSetSize; ++j) {
      const int k = random.UniformInt(0, static_cast<int>(available.size()) - 1);
      set[j] = available[k];
      available[k] = available.back();
      available.pop_back();
    }
  }
  return sets;
}

struct RansacModel {
  Eigen::Matrix3d model = Eigen::Matrix3d::Zero();
  ModelScore score;
};

// Local optimisation of a RANSAC winner: re-fit on its inliers while the score improves.
template <typename Fit, typename Score>
void RefineOnInliers(int iterations, const Fit& fit, const Score& score, RansacModel* best) {
  for (int k = 0; k < iterations && best->score.num_inliers >= kMinimalSetSize; ++k) {
    std::vector<int> inliers;
    inliers.reserve(best->score.num_inliers);
    for (size_t i = 0; i < best->score.inliers.size(); ++i) {
      if (best->score.inliers[i]) inliers.push_back(static_cast<int>(i));
    }
    const Eigen::Matrix3d model = fit(inliers);
    ModelScore refined = score(model);
    if (!(refined.score > best->score.score)) break;
    *best = {model, std::move(refined)};
  }
}

RansacModel RansacHomography(const Normalized& n1, const Normalized& n2,
                             const std::vector<std::vector<int>>& sets,
                             const std::vector<Eigen::Vector2d>& pixels1,
                             const std::vector<Eigen::Vector2d>& pixels2, double sigma,
                             int refine_iterations) {
  RansacModel best;
  best.score.inliers.assign(pixels1.size(), false);
  const Eigen::Matrix3d t2_inv = n2.transform.inverse();
  for (const std::vector<int>& set : sets) {
    const Eigen::Matrix3d h = t2_inv * HomographyDlt(n1.points, n2.points, set) * n1.transform;
    ModelScore score = two_view_internal::ScoreHomography(h, pixels1, pixels2, sigma);
    if (score.score > best.score.score) best = {h, std::move(score)};
  }
  RefineOnInliers(
      refine_iterations,
      [&](const std::vector<int>& inliers) {
        return Eigen::Matrix3d(t2_inv * HomographyDlt(n1.points, n2.points, inliers) *
                               n1.transform);
      },
      [&](const Eigen::Matrix3d& h) {
        return two_view_internal::ScoreHomography(h, pixels1, pixels2, sigma);
      },
      &best);
  return best;
}

RansacModel RansacFundamental(const Normalized& n1, const Normalized& n2,
                              const std::vector<std::vector<int>>& sets,
                              const std::vector<Eigen::Vector2d>& pixels1,
                              const std::vector<Eigen::Vector2d>& pixels2, double sigma,
                              int refine_iterations) {
  RansacModel best;
  best.score.inliers.assign(pixels1.size(), false);
  for (const std::vector<int>& set : sets) {
    const Eigen::Matrix3d f =
        n2.transform.transpose() * FundamentalEightPoint(n1.points, n2.points, set) * n1.transform;
    ModelScore score = two_view_internal::ScoreFundamental(f, pixels1, pixels2, sigma);
    if (score.score > best.score.score) best = {f, std::move(score)};
  }
  RefineOnInliers(
      refine_iterations,
      [&](const std::vector<int>& inliers) {
        return Eigen::Matrix3d(n2.transform.transpose() *
                               FundamentalEightPoint(n1.points, n2.points, inliers) * n1.transform);
      },
      [&](const Eigen::Matrix3d& f) {
        return two_view_internal::ScoreFundamental(f, pixels1, pixels2, sigma);
      },
      &best);
  return best;
}

// Polishes the essential matrix of the F winner on its inliers (robust Sampson error), re-selecting
// the inliers with the polished F after each round, and replaces the 4 hypotheses. The polished
// model is kept even when its ORB-SLAM2 score is a little lower (that truncated score favours
// models fitted to the noise; the Sampson fit is the more accurate one) unless it lost more than
// 10% of the inliers, which means the refinement went astray.
void RefineFundamentalMotion(const Eigen::Matrix3d& K, const std::vector<Eigen::Vector2d>& pixels1,
                             const std::vector<Eigen::Vector2d>& pixels2, double sigma,
                             std::vector<two_view_internal::Motion>* hypotheses,
                             ModelScore* score) {
  constexpr int kRounds = 3;
  constexpr int kIterations = 20;
  constexpr double kMinKeptInliers = 0.9;
  two_view_internal::Motion motion = hypotheses->front();
  ModelScore current = *score;
  for (int round = 0; round < kRounds; ++round) {
    motion = two_view_internal::RefineEpipolarMotion(motion, K, pixels1, pixels2, current.inliers,
                                                     sigma, kIterations);
    current = two_view_internal::ScoreFundamental(
        two_view_internal::FundamentalFromMotion(motion, K), pixels1, pixels2, sigma);
  }
  if (!(current.num_inliers >= kMinKeptInliers * score->num_inliers)) return;
  *hypotheses = two_view_internal::DecomposeFundamental(
      two_view_internal::FundamentalFromMotion(motion, K), K);
  *score = std::move(current);
}

void CheckCalibration(const Eigen::Matrix3d& K) {
  const bool ok = K.allFinite() && K(0, 0) > 0 && K(1, 1) > 0 && K(1, 0) == 0 && K(2, 0) == 0 &&
                  K(2, 1) == 0 && K(2, 2) == 1;
  if (!ok) {
    throw InvalidArgument(DescribeProblem("ReconstructTwoView", "K",
                                          "expected [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0"));
  }
}

}  // namespace

namespace two_view_internal {

ModelScore ScoreHomography(const Eigen::Matrix3d& h2_from_1,
                           const std::vector<Eigen::Vector2d>& pixels1,
                           const std::vector<Eigen::Vector2d>& pixels2, double sigma) {
  const size_t n = pixels1.size();
  ModelScore out;
  out.inliers.assign(n, false);
  const Eigen::Matrix3d h1_from_2 = h2_from_1.inverse();
  if (!h1_from_2.allFinite()) return out;
  const double inv_sigma2 = 1.0 / (sigma * sigma);
  for (size_t i = 0; i < n; ++i) {
    // Each direction scores on its own (as in ORB-SLAM2); an inlier passes both gates.
    const Eigen::Vector3d in1 = h1_from_2 * pixels2[i].homogeneous();
    const double chi1 = (in1.hnormalized() - pixels1[i]).squaredNorm() * inv_sigma2;
    const bool ok1 = chi1 <= kChi2TwoDof;  // false for NaN
    if (ok1) out.score += kChi2TwoDof - chi1;
    const Eigen::Vector3d in2 = h2_from_1 * pixels1[i].homogeneous();
    const double chi2 = (in2.hnormalized() - pixels2[i]).squaredNorm() * inv_sigma2;
    const bool ok2 = chi2 <= kChi2TwoDof;
    if (ok2) out.score += kChi2TwoDof - chi2;
    if (ok1 && ok2) {
      out.inliers[i] = true;
      ++out.num_inliers;
    }
  }
  return out;
}

ModelScore ScoreFundamental(const Eigen::Matrix3d& f21, const std::vector<Eigen::Vector2d>& pixels1,
                            const std::vector<Eigen::Vector2d>& pixels2, double sigma) {
  const size_t n = pixels1.size();
  ModelScore out;
  out.inliers.assign(n, false);
  const double inv_sigma2 = 1.0 / (sigma * sigma);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x1 = pixels1[i].homogeneous();
    const Eigen::Vector3d x2 = pixels2[i].homogeneous();
    const Eigen::Vector3d line2 = f21 * x1;  // epipolar line of x1 in image 2
    const double num2 = line2.dot(x2);
    // Gate with the 1-dof value, score with the 2-dof one (ORB-SLAM2), each direction alone.
    const double chi2 = num2 * num2 / line2.head<2>().squaredNorm() * inv_sigma2;
    const bool ok2 = chi2 <= kChi2OneDof;  // false for NaN
    if (ok2) out.score += kChi2TwoDof - chi2;
    const Eigen::Vector3d line1 = f21.transpose() * x2;  // epipolar line of x2 in image 1
    const double num1 = line1.dot(x1);
    const double chi1 = num1 * num1 / line1.head<2>().squaredNorm() * inv_sigma2;
    const bool ok1 = chi1 <= kChi2OneDof;
    if (ok1) out.score += kChi2TwoDof - chi1;
    if (ok1 && ok2) {
      out.inliers[i] = true;
      ++out.num_inliers;
    }
  }
  return out;
}

}  // namespace two_view_internal

bool TwoViewOptions::Check(std::string* why) const {
  std::ostringstream problem;
  if (!(sigma > 0.0) || !std::isfinite(sigma)) {
    problem << "sigma must be a finite value > 0 (got " << sigma << ")";
  } else if (ransac_iterations < 1) {
    problem << "ransac_iterations must be >= 1 (got " << ransac_iterations << ")";
  } else if (!(h_selection_ratio >= 0.0 && h_selection_ratio <= 1.0)) {
    problem << "h_selection_ratio must be in [0, 1] (got " << h_selection_ratio << ")";
  } else if (!(h_inlier_fraction >= 0.0) || std::isnan(h_inlier_fraction)) {
    problem << "h_inlier_fraction must be >= 0 (got " << h_inlier_fraction << ")";
  } else if (!(rotation_check_support >= 0.0) || std::isnan(rotation_check_support)) {
    problem << "rotation_check_support must be >= 0 (got " << rotation_check_support << ")";
  } else if (!(min_parallax_deg >= 0.0 && min_parallax_deg < 180.0)) {
    problem << "min_parallax_deg must be in [0, 180) (got " << min_parallax_deg << ")";
  } else if (min_triangulated < 0) {
    problem << "min_triangulated must be >= 0 (got " << min_triangulated << ")";
  } else if (!(ambiguity_ratio_h > 0.0 && ambiguity_ratio_h <= 1.0)) {
    problem << "ambiguity_ratio_h must be in (0, 1] (got " << ambiguity_ratio_h << ")";
  } else if (!(ambiguity_ratio_f > 0.0 && ambiguity_ratio_f <= 1.0)) {
    problem << "ambiguity_ratio_f must be in (0, 1] (got " << ambiguity_ratio_f << ")";
  } else if (refine_iterations < 0) {
    problem << "refine_iterations must be >= 0 (got " << refine_iterations << ")";
  } else if (!(min_good_fraction >= 0.0 && min_good_fraction <= 1.0)) {
    problem << "min_good_fraction must be in [0, 1] (got " << min_good_fraction << ")";
  }
  if (problem.str().empty()) return true;
  if (why != nullptr) *why = problem.str();
  return false;
}

Eigen::Vector3d TriangulateDlt(const Eigen::Matrix<double, 3, 4>& projection1,
                               const Eigen::Matrix<double, 3, 4>& projection2,
                               const Eigen::Vector2d& pixel1, const Eigen::Vector2d& pixel2) {
  Eigen::Matrix4d a;
  a.row(0) = pixel1.x() * projection1.row(2) - projection1.row(0);
  a.row(1) = pixel1.y() * projection1.row(2) - projection1.row(1);
  a.row(2) = pixel2.x() * projection2.row(2) - projection2.row(0);
  a.row(3) = pixel2.y() * projection2.row(2) - projection2.row(1);
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  return x.head<3>() / x(3);  // w == 0 gives a non-finite point (at infinity)
}

Eigen::Matrix3d ComputeHomography(const std::vector<Eigen::Vector2d>& pixels1,
                                  const std::vector<Eigen::Vector2d>& pixels2) {
  CheckMatchSizes(pixels1, pixels2, 4, "ComputeHomography");
  const Normalized n1 = Normalize(pixels1);
  const Normalized n2 = Normalize(pixels2);
  const Eigen::Matrix3d h = n2.transform.inverse() *
                            HomographyDlt(n1.points, n2.points, AllIndices(pixels1.size())) *
                            n1.transform;
  return h / h.norm();
}

Eigen::Matrix3d ComputeFundamental(const std::vector<Eigen::Vector2d>& pixels1,
                                   const std::vector<Eigen::Vector2d>& pixels2) {
  CheckMatchSizes(pixels1, pixels2, 8, "ComputeFundamental");
  const Normalized n1 = Normalize(pixels1);
  const Normalized n2 = Normalize(pixels2);
  const Eigen::Matrix3d f =
      n2.transform.transpose() *
      FundamentalEightPoint(n1.points, n2.points, AllIndices(pixels1.size())) * n1.transform;
  return f / f.norm();
}

namespace {

// The rotation check of TwoViewOptions::rotation_check_support, for an accepted F: when the
// homography fits nearly every F inlier, its translation (d1 / d3 - 1 of K^-1 H K, about
// |t| / plane depth) must reach tan(min_parallax_deg); else `result` becomes a "no parallax"
// failure (a rotating camera: F is degenerate, any epipole fits).
void RejectRotationOnly(const Eigen::Matrix3d& K, const Eigen::Matrix3d& h_model, int h_inliers,
                        int f_inliers, const TwoViewOptions& options, size_t n,
                        TwoViewResult* result) {
  VLOG(2) << "two-view rotation check: H inliers " << h_inliers << ", F inliers " << f_inliers;
  if (!(h_inliers >= options.rotation_check_support * f_inliers)) return;
  const Eigen::Vector3d sv =
      Eigen::JacobiSVD<Eigen::Matrix3d>(K.inverse() * h_model * K).singularValues();
  const double relative_translation = sv(2) > 0.0 ? sv(0) / sv(2) - 1.0 : 0.0;
  const double needed = std::tan(options.min_parallax_deg * M_PI / 180.0);
  VLOG(2) << "two-view rotation check: |t| / depth " << relative_translation << ", needed "
          << needed;
  if (relative_translation >= needed) return;
  std::ostringstream why;
  why << "no parallax: the homography fits " << h_inliers << " of F's " << f_inliers
      << " inliers and implies |t| / depth " << relative_translation
      << " < tan(min_parallax_deg) " << needed << " (rotating camera)";
  result->success = false;
  result->failure = why.str();
  result->cam2_from_cam1 = Rigid3d();
  result->points_in_cam1.assign(n, Eigen::Vector3d::Zero());
  result->triangulated.assign(n, false);
  result->num_triangulated = 0;
}

}  // namespace

TwoViewResult ReconstructTwoView(const Eigen::Matrix3d& K,
                                 const std::vector<Eigen::Vector2d>& pixels1,
                                 const std::vector<Eigen::Vector2d>& pixels2,
                                 const TwoViewOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument(DescribeProblem("TwoViewOptions", "", why));
  CheckCalibration(K);
  CheckMatchSizes(pixels1, pixels2, 0, "ReconstructTwoView");
  TwoViewResult result;
  const size_t n = pixels1.size();
  if (n < static_cast<size_t>(kMinimalSetSize)) {
    result.failure = "too few matches: " + std::to_string(n) + " < 8";
    return result;
  }
  const Normalized n1 = Normalize(pixels1);
  const Normalized n2 = Normalize(pixels2);
  const std::vector<std::vector<int>> sets =
      DrawMinimalSets(n, options.ransac_iterations, options.seed);

  // H and F are independent given the sets, so threading cannot change the result.
  RansacModel h, f;
  if (options.use_threads) {
    std::thread f_thread([&] {
      f = RansacFundamental(n1, n2, sets, pixels1, pixels2, options.sigma,
                            options.refine_iterations);
    });
    h = RansacHomography(n1, n2, sets, pixels1, pixels2, options.sigma, options.refine_iterations);
    f_thread.join();
  } else {
    h = RansacHomography(n1, n2, sets, pixels1, pixels2, options.sigma, options.refine_iterations);
    f = RansacFundamental(n1, n2, sets, pixels1, pixels2, options.sigma, options.refine_iterations);
  }
  result.score_h = h.score.score;
  result.score_f = f.score.score;
  const double total = result.score_h + result.score_f;
  if (!(total > 0.0)) {
    result.failure = "no model found: neither H nor F has inliers";
    return result;
  }
  result.used_homography = result.score_h / total > options.h_selection_ratio ||
                           h.score.num_inliers >= options.h_inlier_fraction * f.score.num_inliers;
  ModelScore chosen = result.used_homography ? h.score : f.score;
  result.points_in_cam1.assign(n, Eigen::Vector3d::Zero());
  result.triangulated.assign(n, false);

  std::vector<two_view_internal::Motion> hypotheses;
  if (result.used_homography) {
    hypotheses = two_view_internal::DecomposeHomography(h.model, K, &why);
    if (hypotheses.empty()) {
      result.num_inliers = chosen.num_inliers;
      result.failure = why;
      return result;
    }
  } else {
    hypotheses = two_view_internal::DecomposeFundamental(f.model, K);
    if (options.refine_motion)
      RefineFundamentalMotion(K, pixels1, pixels2, options.sigma, &hypotheses, &chosen);
  }
  result.num_inliers = chosen.num_inliers;
  two_view_internal::SelectMotion(
      hypotheses, K, pixels1, pixels2, chosen.inliers,
      result.used_homography ? options.ambiguity_ratio_h : options.ambiguity_ratio_f, options,
      &result);
  if (result.success && !result.used_homography) {
    RejectRotationOnly(K, h.model, h.score.num_inliers, chosen.num_inliers, options, n, &result);
  }
  VLOG(1) << "two-view: S_H " << result.score_h << " S_F " << result.score_f << " -> "
          << (result.used_homography ? "H" : "F") << (result.success ? " accepted" : " rejected: ")
          << result.failure;
  return result;
}

}  // namespace dfslam
