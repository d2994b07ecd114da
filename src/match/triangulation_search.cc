// Epipolar-constrained BoW search for new map points (ORB-SLAM2
// ORBmatcher::SearchForTriangulation and LocalMapping::ComputeF12).
#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/match/searches.h"
#include "match/search_utils.h"

namespace dfslam {

namespace {

using match_internal::BestTwo;
using match_internal::CheckDescriptorType;
using match_internal::ForEachCommonNode;
using match_internal::PassesRatio;
using match_internal::RotationHistogram;
using match_internal::Row;
using match_internal::RowDistance;

// Chi-square 95% quantile for one degree of freedom (distance to a line).
constexpr double kChi2OneDof = 3.84;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Squared distance of kp2 to the epipolar line F * x1 is within the level's 95% band.
bool NearEpipolarLine(const Eigen::Vector3d& line, const cv::KeyPoint& kp2, double sigma2) {
  const double den = line.x() * line.x() + line.y() * line.y();
  if (!(den > 0.0)) return false;
  const double num = line.x() * kp2.pt.x + line.y() * kp2.pt.y + line.z();
  return num * num / den < kChi2OneDof * sigma2;
}

template <class D>
std::vector<std::pair<int, int>> TriangulationImpl(const KeyFrame& keyframe1,
                                                   const KeyFrame& keyframe2,
                                                   const Eigen::Matrix3d& fundamental2_from_1,
                                                   const SearchThresholds& thresholds,
                                                   const TriangulationSearchOptions& options) {
  const FrameFeatures& f1 = keyframe1.features();
  const FrameFeatures& f2 = keyframe2.features();
  const Descriptors& desc1 = f1.descriptors();
  const Descriptors& desc2 = f2.descriptors();
  const std::vector<std::shared_ptr<MapPoint>> points1 = keyframe1.MapPointMatches();
  const std::vector<std::shared_ptr<MapPoint>> points2 = keyframe2.MapPointMatches();

  // Epipole: keyframe1's centre seen from keyframe2.
  const Eigen::Vector3d center1_in_2 = keyframe2.cam_from_world() * keyframe1.CameraCenter();
  const bool has_epipole = center1_in_2.z() > 0.0;
  const Eigen::Vector2d epipole =
      has_epipole ? f2.camera().Project(center1_in_2) : Eigen::Vector2d::Zero();

  std::vector<int> matches12(f1.size(), -1);
  std::vector<char> matched2(f2.size(), 0);
  RotationHistogram histogram;
  ForEachCommonNode(
      keyframe1.feature_vector(), keyframe2.feature_vector(),
      [&](const std::vector<int>& indices1, const std::vector<int>& indices2) {
        for (int i1 : indices1) {
          if (points1[i1] != nullptr) continue;  // already has a point
          const bool stereo1 = f1.HasDepth(i1);
          if (options.only_stereo && !stereo1) continue;
          const cv::KeyPoint& kp1 = f1.undistorted(i1);
          const Eigen::Vector3d line = fundamental2_from_1 * Eigen::Vector3d(kp1.pt.x, kp1.pt.y, 1);
          const typename D::Element* d1 = Row<D>(desc1, i1);
          BestTwo best;
          for (int i2 : indices2) {
            if (matched2[i2] || points2[i2] != nullptr) continue;
            const bool stereo2 = f2.HasDepth(i2);
            if (options.only_stereo && !stereo2) continue;
            const cv::KeyPoint& kp2 = f2.undistorted(i2);
            const double sigma2 = f2.LevelSigma2(kp2.octave);
            if (!stereo1 && !stereo2 && has_epipole) {  // too close to the epipole: no parallax
              const double dx = epipole.x() - kp2.pt.x;
              const double dy = epipole.y() - kp2.pt.y;
              if (dx * dx + dy * dy < options.epipole_min_distance2 * f2.LevelScale(kp2.octave)) {
                continue;
              }
            }
            if (!NearEpipolarLine(line, kp2, sigma2)) continue;
            best.Add(RowDistance<D>(d1, Row<D>(desc2, i2)), i2);
          }
          if (!(best.best <= thresholds.strict)) continue;
          if (options.ratio < 1.0 && !PassesRatio(best.best, best.second, options.ratio)) continue;
          matches12[i1] = best.best_index;
          matched2[best.best_index] = 1;
          if (options.check_orientation) {
            histogram.Add(kp1.angle, f2.undistorted(best.best_index).angle, i1);
          }
        }
      });
  if (options.check_orientation) {
    for (int i1 : histogram.Rejected()) matches12[i1] = -1;
  }
  std::vector<std::pair<int, int>> pairs;
  for (int i1 = 0; i1 < f1.size(); ++i1) {
    if (matches12[i1] >= 0) pairs.emplace_back(i1, matches12[i1]);
  }
  return pairs;
}

}  // namespace

std::vector<std::pair<int, int>> SearchForTriangulation(const KeyFrame& keyframe1,
                                                        const KeyFrame& keyframe2,
                                                        const Eigen::Matrix3d& fundamental2_from_1,
                                                        const SearchThresholds& thresholds,
                                                        const TriangulationSearchOptions& options) {
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(options.Check(&why)) << "TriangulationSearchOptions: " << why;
  CHECK(keyframe1.HasBow()) << "SearchForTriangulation: keyframe " << keyframe1.id()
                            << " has no BoW";
  CHECK(keyframe2.HasBow()) << "SearchForTriangulation: keyframe " << keyframe2.id()
                            << " has no BoW";
  CheckDescriptorType(keyframe1.features().descriptors(), thresholds.type, "keyframe1");
  CheckDescriptorType(keyframe2.features().descriptors(), thresholds.type, "keyframe2");
  if (thresholds.type == DescriptorType::kOrb) {
    return TriangulationImpl<OrbDistance>(keyframe1, keyframe2, fundamental2_from_1, thresholds,
                                          options);
  }
  return TriangulationImpl<TFeatDistance>(keyframe1, keyframe2, fundamental2_from_1, thresholds,
                                          options);
}

Eigen::Matrix3d FundamentalFromPoses(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                     const Camera& camera) {
  const Rigid3d cam2_from_cam1 = cam2_from_world * cam1_from_world.Inverse();
  const Eigen::Matrix3d rotation = cam2_from_cam1.rotation.toRotationMatrix();
  const Eigen::Matrix3d essential = Skew(cam2_from_cam1.translation) * rotation;
  const Eigen::Matrix3d k_inv = camera.K().inverse();
  return k_inv.transpose() * essential * k_inv;
}

}  // namespace dfslam
