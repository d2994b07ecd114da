#include "tracking/rotation_only.h"

#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "dfslam/util/logging.h"

namespace dfslam::tracking {

namespace {

Eigen::Vector3d Bearing(const Camera& camera, const cv::Point2f& pixel) {
  return Eigen::Vector3d((pixel.x - camera.cx) / camera.fx, (pixel.y - camera.cy) / camera.fy, 1.0)
      .normalized();
}

// Squared reprojection error (pixels) of bearing1 rotated into the second camera, or infinity
// when it falls behind that camera.
double SquaredError(const Camera& camera, const Eigen::Quaterniond& rotation,
                    const Eigen::Vector3d& bearing1, const cv::Point2f& pixel2) {
  const Eigen::Vector3d b = rotation * bearing1;
  if (!(b.z() > 1e-6)) return std::numeric_limits<double>::infinity();
  const double du = camera.fx * b.x() / b.z() + camera.cx - pixel2.x;
  const double dv = camera.fy * b.y() / b.z() + camera.cy - pixel2.y;
  return du * du + dv * dv;
}

struct Matched {
  std::vector<Eigen::Vector3d> bearings1, bearings2;
  std::vector<cv::Point2f> pixels2;
  std::vector<double> gates;  // chi2 * sigma2 of the second keypoint's level
};

int CountInliers(const Camera& camera, const Matched& m, const Eigen::Quaterniond& rotation,
                 std::vector<bool>* inliers, double* sum_squared) {
  int count = 0;
  *sum_squared = 0.0;
  inliers->assign(m.bearings1.size(), false);
  for (size_t i = 0; i < m.bearings1.size(); ++i) {
    const double e2 = SquaredError(camera, rotation, m.bearings1[i], m.pixels2[i]);
    if (!(e2 <= m.gates[i])) continue;
    (*inliers)[i] = true;
    *sum_squared += e2;
    ++count;
  }
  return count;
}

Eigen::Quaterniond FitInliers(const Matched& m, const std::vector<bool>& inliers) {
  std::vector<Eigen::Vector3d> b1, b2;
  for (size_t i = 0; i < inliers.size(); ++i) {
    if (!inliers[i]) continue;
    b1.push_back(m.bearings1[i]);
    b2.push_back(m.bearings2[i]);
  }
  return FitRotation(b1, b2);
}

}  // namespace

Eigen::Quaterniond FitRotation(const std::vector<Eigen::Vector3d>& bearings1,
                               const std::vector<Eigen::Vector3d>& bearings2) {
  CHECK_EQ(bearings1.size(), bearings2.size());
  CHECK_GE(bearings1.size(), 2u);
  Eigen::Matrix3d correlation = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < bearings1.size(); ++i) {
    correlation += bearings2[i] * bearings1[i].transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(correlation,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  return Eigen::Quaterniond(rotation).normalized();
}

RotationOnlyResult EstimateRotationOnly(const FrameFeatures& frame1, const FrameFeatures& frame2,
                                        const Eigen::Quaterniond& predicted,
                                        const SearchThresholds& thresholds,
                                        const RotationOnlyOptions& options, Random* random) {
  CHECK(random != nullptr);
  const Camera& camera = frame1.camera();
  RotationOnlyResult result;

  // Every keypoint of frame 1 searched around where the predicted rotation moves it.
  std::vector<Eigen::Vector2d> predicted_pixels;
  predicted_pixels.reserve(frame1.size());
  for (int i = 0; i < frame1.size(); ++i) {
    const Eigen::Vector3d b = predicted * Bearing(camera, frame1.undistorted(i).pt);
    if (b.z() > 1e-6) {
      predicted_pixels.emplace_back(camera.fx * b.x() / b.z() + camera.cx,
                                    camera.fy * b.y() / b.z() + camera.cy);
    } else {
      predicted_pixels.emplace_back(-1e9, -1e9);  // behind the camera: no keypoint is near
    }
  }
  InitializationSearchOptions search;
  search.window = options.window;
  search.ratio = options.ratio;
  search.check_orientation = true;
  search.max_level = 255;
  std::vector<int> matches12;
  int found = SearchForInitialization(frame1, frame2, thresholds, search, &predicted_pixels,
                                      &matches12);
  // A prediction that missed (the camera reversed its turn) finds little: search again around
  // the keypoints' own positions, as if the camera had not moved.
  if (found < options.min_inliers && predicted.angularDistance(Eigen::Quaterniond::Identity()) > 0.0) {
    std::vector<Eigen::Vector2d> unmoved;  // empty: the search starts from frame 1's keypoints
    std::vector<int> again;
    const int found_again =
        SearchForInitialization(frame1, frame2, thresholds, search, &unmoved, &again);
    if (found_again > found) {
      found = found_again;
      matches12 = std::move(again);
    }
  }

  Matched m;
  for (int i1 = 0; i1 < frame1.size(); ++i1) {
    const int i2 = matches12[i1];
    if (i2 < 0) continue;
    const cv::KeyPoint& kp2 = frame2.undistorted(i2);
    m.bearings1.push_back(Bearing(camera, frame1.undistorted(i1).pt));
    m.bearings2.push_back(Bearing(camera, kp2.pt));
    m.pixels2.push_back(kp2.pt);
    m.gates.push_back(options.chi2 * frame2.LevelSigma2(kp2.octave));
  }
  const int n = static_cast<int>(m.bearings1.size());
  result.matches = n;
  if (n < options.min_inliers || n < 2) return result;

  // RANSAC over two-point samples; ties keep the earlier hypothesis (deterministic).
  std::vector<bool> inliers, best_inliers;
  int best_count = 0;
  double sum_squared = 0.0;
  for (int it = 0; it < options.iterations; ++it) {
    const int a = random->UniformInt(0, n - 1);
    int b = random->UniformInt(0, n - 2);
    if (b >= a) ++b;
    if (m.bearings1[a].cross(m.bearings1[b]).norm() < 1e-3) continue;  // nearly parallel
    const Eigen::Quaterniond rotation =
        FitRotation({m.bearings1[a], m.bearings1[b]}, {m.bearings2[a], m.bearings2[b]});
    const int count = CountInliers(camera, m, rotation, &inliers, &sum_squared);
    if (count > best_count) {
      best_count = count;
      best_inliers = inliers;
    }
  }
  if (best_count < 2) return result;
  // Refit on the inliers, twice (the second pass with the refit's own inliers).
  Eigen::Quaterniond rotation = FitInliers(m, best_inliers);
  for (int pass = 0; pass < 2; ++pass) {
    const int count = CountInliers(camera, m, rotation, &inliers, &sum_squared);
    if (count < 2) return result;
    rotation = FitInliers(m, inliers);
  }
  result.inliers = CountInliers(camera, m, rotation, &inliers, &sum_squared);
  result.rms_px = result.inliers > 0 ? std::sqrt(sum_squared / result.inliers) : 0.0;
  result.cam2_from_cam1 = rotation;
  result.ok = result.inliers >= options.min_inliers &&
              result.inliers >= options.min_inlier_ratio * static_cast<double>(n);
  return result;
}

}  // namespace dfslam::tracking
