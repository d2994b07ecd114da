// Monocular initialisation search (ORB-SLAM2 ORBmatcher::SearchForInitialization).
#include <string>
#include <vector>

#include "dfslam/match/searches.h"
#include "match/search_utils.h"

namespace dfslam {

namespace {

using match_internal::BestTwo;
using match_internal::CheckDescriptorType;
using match_internal::kInfiniteDistance;
using match_internal::PassesRatio;
using match_internal::RotationHistogram;
using match_internal::Row;
using match_internal::RowDistance;

template <class D>
int InitializationImpl(const FrameFeatures& f1, const FrameFeatures& f2,
                       const SearchThresholds& thresholds,
                       const InitializationSearchOptions& options,
                       std::vector<Eigen::Vector2d>* previous_matched,
                       std::vector<int>* matches12) {
  const Descriptors& desc1 = f1.descriptors();
  const Descriptors& desc2 = f2.descriptors();
  matches12->assign(f1.size(), -1);
  // Distance of the match currently holding each f2 keypoint, and which f1 keypoint holds it.
  std::vector<double> matched_distance(f2.size(), kInfiniteDistance);
  std::vector<int> matches21(f2.size(), -1);

  RotationHistogram histogram;
  int count = 0;
  for (int i1 = 0; i1 < f1.size(); ++i1) {
    const cv::KeyPoint& kp1 = f1.undistorted(i1);
    if (kp1.octave > options.max_level) continue;
    const Eigen::Vector2d& around = (*previous_matched)[i1];
    const std::vector<int> indices =
        f2.FeaturesInArea(around.x(), around.y(), options.window, kp1.octave, kp1.octave);
    if (indices.empty()) continue;
    const typename D::Element* d1 = Row<D>(desc1, i1);
    BestTwo best;
    for (int i2 : indices) {
      const double d = RowDistance<D>(d1, Row<D>(desc2, i2));
      if (matched_distance[i2] <= d) continue;  // already held by a better (or equal) claim
      best.Add(d, i2);
    }
    if (!(best.best <= thresholds.strict)) continue;
    if (!PassesRatio(best.best, best.second, options.ratio)) continue;
    const int i2 = best.best_index;
    if (matches21[i2] >= 0) {  // a worse claim loses its match
      (*matches12)[matches21[i2]] = -1;
      --count;
    }
    (*matches12)[i1] = i2;
    matches21[i2] = i1;
    matched_distance[i2] = best.best;
    ++count;
    if (options.check_orientation) histogram.Add(kp1.angle, f2.undistorted(i2).angle, i1);
  }
  if (options.check_orientation) {
    for (int i1 : histogram.Rejected()) {
      if ((*matches12)[i1] >= 0) {
        (*matches12)[i1] = -1;
        --count;
      }
    }
  }
  for (int i1 = 0; i1 < f1.size(); ++i1) {
    const int i2 = (*matches12)[i1];
    if (i2 < 0) continue;
    const cv::Point2f& p = f2.undistorted(i2).pt;
    (*previous_matched)[i1] = Eigen::Vector2d(p.x, p.y);
  }
  return count;
}

}  // namespace

int SearchForInitialization(const FrameFeatures& f1, const FrameFeatures& f2,
                            const SearchThresholds& thresholds,
                            const InitializationSearchOptions& options,
                            std::vector<Eigen::Vector2d>* previous_matched,
                            std::vector<int>* matches12) {
  CHECK(previous_matched != nullptr && matches12 != nullptr);
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(options.Check(&why)) << "InitializationSearchOptions: " << why;
  CheckDescriptorType(f1.descriptors(), thresholds.type, "f1");
  CheckDescriptorType(f2.descriptors(), thresholds.type, "f2");
  if (previous_matched->empty()) {  // first call: search around f1's own keypoints
    previous_matched->reserve(f1.size());
    for (const cv::KeyPoint& kp : f1.undistorted_keypoints()) {
      previous_matched->emplace_back(kp.pt.x, kp.pt.y);
    }
  }
  CHECK_EQ(static_cast<int>(previous_matched->size()), f1.size())
      << "SearchForInitialization: previous_matched needs one position per f1 keypoint";
  if (thresholds.type == DescriptorType::kOrb) {
    return InitializationImpl<OrbDistance>(f1, f2, thresholds, options, previous_matched,
                                           matches12);
  }
  return InitializationImpl<TFeatDistance>(f1, f2, thresholds, options, previous_matched,
                                           matches12);
}

}  // namespace dfslam
