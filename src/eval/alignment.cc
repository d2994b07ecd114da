#include "dfslam/eval/alignment.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam::eval {

std::string AlignmentTypeName(AlignmentType type) {
  switch (type) {
    case AlignmentType::kNone:
      return "none";
    case AlignmentType::kSE3:
      return "se3";
    case AlignmentType::kSim3:
      return "sim3";
  }
  return "unknown";
}

std::optional<AlignmentType> ParseAlignmentType(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "none") return AlignmentType::kNone;
  if (lower == "se3") return AlignmentType::kSE3;
  if (lower == "sim3") return AlignmentType::kSim3;
  return std::nullopt;
}

Sim3d UmeyamaAlignment(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale) {
  if (src.cols() != dst.cols()) {
    std::ostringstream msg;
    msg << "Umeyama alignment: " << src.cols() << " source points but " << dst.cols()
        << " destination points";
    throw InvalidArgument(msg.str());
  }
  const Eigen::Index n = src.cols();
  if (n < 3) {
    throw InvalidArgument("Umeyama alignment needs at least 3 point pairs, got " +
                          std::to_string(n));
  }
  const Eigen::Vector3d src_mean = src.rowwise().mean();
  const Eigen::Vector3d dst_mean = dst.rowwise().mean();
  const Eigen::Matrix3Xd src_centered = src.colwise() - src_mean;
  const Eigen::Matrix3Xd dst_centered = dst.colwise() - dst_mean;
  // Cross-covariance Sigma = 1/n sum (dst_i - mu_dst)(src_i - mu_src)^T (Umeyama eq. 38).
  const Eigen::Matrix3d sigma = dst_centered * src_centered.transpose() / static_cast<double>(n);
  const double src_variance = src_centered.squaredNorm() / static_cast<double>(n);

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // S flips the weakest direction when U V^T would be a reflection (eq. 39/43); for planar
  // point sets that direction has a zero singular value and the flip is exactly right.
  Eigen::Vector3d s_diag = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s_diag(2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * s_diag.asDiagonal() * svd.matrixV().transpose();

  const Eigen::Vector3d& singular = svd.singularValues();
  if (singular(1) <= 1e-12 * std::max(1.0, singular(0))) {
    LOG(WARNING) << "Umeyama alignment: the points are (nearly) collinear; the rotation about "
                    "their line is not determined by the data";
  }

  double scale = 1.0;
  if (with_scale) {
    if (!(src_variance > 1e-300)) {
      throw InvalidArgument(
          "Sim3 alignment: all estimated positions coincide, so the scale is undetermined "
          "(the estimate does not move)");
    }
    scale = singular.dot(s_diag) / src_variance;
  }
  const Eigen::Vector3d translation = dst_mean - scale * rotation * src_mean;
  return Sim3d(scale, Eigen::Quaterniond(rotation), translation);
}

Sim3d AlignTrajectories(const Trajectory& ground_truth, const Trajectory& estimate,
                        const Association& association, AlignmentType type) {
  const int n = static_cast<int>(association.matches.size());
  if (n < 3) {
    throw InvalidArgument("trajectory alignment needs at least 3 associated poses, got " +
                          std::to_string(n));
  }
  if (type == AlignmentType::kNone) return Sim3d();
  Eigen::Matrix3Xd src(3, n);
  Eigen::Matrix3Xd dst(3, n);
  for (int k = 0; k < n; ++k) {
    const PoseMatch& m = association.matches[k];
    CHECK_GE(m.est_index, 0);
    CHECK_LT(m.est_index, static_cast<int>(estimate.size()));
    CHECK_GE(m.gt_index, 0);
    CHECK_LT(m.gt_index, static_cast<int>(ground_truth.size()));
    src.col(k) = estimate[m.est_index].world_from_cam.translation;
    dst.col(k) = ground_truth[m.gt_index].world_from_cam.translation;
  }
  return UmeyamaAlignment(src, dst, type == AlignmentType::kSim3);
}

Trajectory TransformTrajectory(const Trajectory& trajectory,
                               const Sim3d& new_world_from_old_world) {
  Trajectory out;
  out.reserve(trajectory.size());
  for (const TimedPose& pose : trajectory) {
    TimedPose mapped;
    mapped.timestamp = pose.timestamp;
    mapped.world_from_cam =
        Rigid3d(new_world_from_old_world.rotation * pose.world_from_cam.rotation,
                new_world_from_old_world * pose.world_from_cam.translation);
    out.push_back(mapped);
  }
  return out;
}

Trajectory ApplyBodyFromCam(const Trajectory& world_from_body, const Rigid3d& body_from_cam) {
  Trajectory out;
  out.reserve(world_from_body.size());
  for (const TimedPose& pose : world_from_body) {
    out.push_back({pose.timestamp, pose.world_from_cam * body_from_cam});
  }
  return out;
}

}  // namespace dfslam::eval
