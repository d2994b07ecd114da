#include "tracking/pnp_ransac.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "dfslam/util/logging.h"

namespace dfslam::tracking {

namespace {

constexpr int kMinimalSet = 4;

// Samples needed to draw one all-inlier minimal set with `probability` at inlier share `w`.
int RequiredIterations(double probability, double w, int max_iterations) {
  if (w >= 1.0) return 1;
  if (w <= 0.0) return max_iterations;
  const double all_inlier = std::pow(w, kMinimalSet);
  const double n = std::log(1.0 - probability) / std::log(1.0 - all_inlier);
  if (!std::isfinite(n)) return max_iterations;
  return std::clamp(static_cast<int>(std::ceil(n)), 1, max_iterations);
}

// `k` distinct indices in [0, n).
void DrawSample(int n, Random* random, std::vector<int>* sample) {
  sample->clear();
  while (static_cast<int>(sample->size()) < kMinimalSet) {
    const int i = random->UniformInt(0, n - 1);
    if (std::find(sample->begin(), sample->end(), i) == sample->end()) sample->push_back(i);
  }
}

}  // namespace

int CountPnpInliers(const std::vector<PnpCorrespondence>& correspondences, const Camera& camera,
                    const Rigid3d& cam_from_world, double chi2, std::vector<bool>* inliers) {
  inliers->assign(correspondences.size(), false);
  int count = 0;
  for (size_t k = 0; k < correspondences.size(); ++k) {
    const PnpCorrespondence& c = correspondences[k];
    const Eigen::Vector3d in_cam = cam_from_world * c.point_in_world;
    if (!(in_cam.z() > 0.0)) continue;
    const double error2 = (camera.Project(in_cam) - c.pixel).squaredNorm();
    if (error2 < chi2 * c.sigma2) {
      (*inliers)[k] = true;
      ++count;
    }
  }
  return count;
}

bool SolveEpnp(const std::vector<PnpCorrespondence>& correspondences, const Camera& camera,
               Rigid3d* cam_from_world) {
  if (correspondences.size() < static_cast<size_t>(kMinimalSet)) return false;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  object.reserve(correspondences.size());
  image.reserve(correspondences.size());
  for (const PnpCorrespondence& c : correspondences) {
    object.emplace_back(c.point_in_world.x(), c.point_in_world.y(), c.point_in_world.z());
    image.emplace_back(c.pixel.x(), c.pixel.y());
  }
  const cv::Matx33d k(camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0);
  cv::Mat rvec, tvec;
  bool solved = false;
  try {
    solved = cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP);
  } catch (const cv::Exception& e) {
    VLOG(2) << "EPnP failed: " << e.what();
    return false;
  }
  if (!solved || !cv::checkRange(rvec) || !cv::checkRange(tvec)) return false;
  cv::Mat rotation_cv;
  cv::Rodrigues(rvec, rotation_cv);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(rotation_cv, rotation);
  cv::cv2eigen(tvec, translation);
  *cam_from_world = Rigid3d(Eigen::Quaterniond(rotation), translation);
  return true;
}

PnpRansacResult EpnpRansac(const std::vector<PnpCorrespondence>& correspondences,
                           const Camera& camera, const PnpRansacOptions& options, Random* random) {
  CHECK(random != nullptr);
  PnpRansacResult result;
  const int n = static_cast<int>(correspondences.size());
  const int required = std::max({options.min_inliers, kMinimalSet,
                                 static_cast<int>(std::ceil(options.min_inlier_ratio * n))});
  if (n < required) return result;
  int iterations = RequiredIterations(options.probability, static_cast<double>(required) / n,
                                      options.max_iterations);
  std::vector<int> sample;
  std::vector<PnpCorrespondence> minimal(kMinimalSet);
  std::vector<bool> flags;
  int best = 0;
  Rigid3d best_pose;
  std::vector<bool> best_flags;
  for (int it = 0; it < iterations; ++it) {
    ++result.iterations;
    DrawSample(n, random, &sample);
    for (int j = 0; j < kMinimalSet; ++j) minimal[j] = correspondences[sample[j]];
    Rigid3d pose;
    if (!SolveEpnp(minimal, camera, &pose)) continue;
    const int count = CountPnpInliers(correspondences, camera, pose, options.chi2, &flags);
    if (count <= best) continue;
    best = count;
    best_pose = pose;
    best_flags = flags;
    if (best >= required) {
      iterations = std::min(iterations,
                            RequiredIterations(options.probability, static_cast<double>(best) / n,
                                               options.max_iterations));
    }
  }
  if (best < required) return result;
  // Refinement on every inlier of the best hypothesis (ORB-SLAM2 PnPsolver::Refine).
  std::vector<PnpCorrespondence> inlier_set;
  for (int k = 0; k < n; ++k) {
    if (best_flags[k]) inlier_set.push_back(correspondences[k]);
  }
  Rigid3d refined;
  if (SolveEpnp(inlier_set, camera, &refined)) {
    const int count = CountPnpInliers(correspondences, camera, refined, options.chi2, &flags);
    if (count >= required) {
      best = count;
      best_pose = refined;
      best_flags = flags;
    }
  }
  result.ok = true;
  result.cam_from_world = best_pose;
  result.inliers = best_flags;
  result.num_inliers = best;
  return result;
}

}  // namespace dfslam::tracking
