// BoW-guided searches (ORB-SLAM2 ORBmatcher::SearchByBoW, both overloads): only features under
// the same vocabulary node are compared.
#include <memory>
#include <string>
#include <vector>

#include "dfslam/map/map_point.h"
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

template <class D>
int KeyFrameFrameImpl(const KeyFrame& keyframe, const Frame& frame,
                      const SearchThresholds& thresholds, const BowSearchOptions& options,
                      std::vector<std::shared_ptr<MapPoint>>* matches) {
  const FrameFeatures& kf_features = keyframe.features();
  const FrameFeatures& f_features = frame.features();
  const Descriptors& kf_desc = kf_features.descriptors();
  const Descriptors& f_desc = f_features.descriptors();
  const std::vector<std::shared_ptr<MapPoint>> kf_points = keyframe.MapPointMatches();
  matches->assign(frame.size(), nullptr);

  RotationHistogram histogram;
  int count = 0;
  ForEachCommonNode(keyframe.feature_vector(), frame.feature_vector(),
                    [&](const std::vector<int>& kf_indices, const std::vector<int>& f_indices) {
                      for (int i_kf : kf_indices) {
                        const std::shared_ptr<MapPoint>& point = kf_points[i_kf];
                        if (point == nullptr || point->IsBad()) continue;
                        const typename D::Element* d_kf = Row<D>(kf_desc, i_kf);
                        BestTwo best;
                        for (int i_f : f_indices) {
                          if ((*matches)[i_f] != nullptr) continue;
                          best.Add(RowDistance<D>(d_kf, Row<D>(f_desc, i_f)), i_f);
                        }
                        if (!(best.best <= thresholds.strict)) continue;
                        if (!PassesRatio(best.best, best.second, options.ratio)) continue;
                        (*matches)[best.best_index] = point;
                        ++count;
                        if (options.check_orientation) {
                          histogram.Add(kf_features.undistorted(i_kf).angle,
                                        f_features.undistorted(best.best_index).angle,
                                        best.best_index);
                        }
                      }
                    });
  if (options.check_orientation) {
    for (int i : histogram.Rejected()) {
      (*matches)[i] = nullptr;
      --count;
    }
  }
  return count;
}

template <class D>
int KeyFrameKeyFrameImpl(const KeyFrame& keyframe1, const KeyFrame& keyframe2,
                         const SearchThresholds& thresholds, const BowSearchOptions& options,
                         std::vector<std::shared_ptr<MapPoint>>* matches) {
  const FrameFeatures& f1 = keyframe1.features();
  const FrameFeatures& f2 = keyframe2.features();
  const Descriptors& desc1 = f1.descriptors();
  const Descriptors& desc2 = f2.descriptors();
  const std::vector<std::shared_ptr<MapPoint>> points1 = keyframe1.MapPointMatches();
  const std::vector<std::shared_ptr<MapPoint>> points2 = keyframe2.MapPointMatches();
  matches->assign(keyframe1.size(), nullptr);
  std::vector<char> matched2(keyframe2.size(), 0);

  RotationHistogram histogram;
  int count = 0;
  ForEachCommonNode(keyframe1.feature_vector(), keyframe2.feature_vector(),
                    [&](const std::vector<int>& indices1, const std::vector<int>& indices2) {
                      for (int i1 : indices1) {
                        const std::shared_ptr<MapPoint>& p1 = points1[i1];
                        if (p1 == nullptr || p1->IsBad()) continue;
                        const typename D::Element* d1 = Row<D>(desc1, i1);
                        BestTwo best;
                        for (int i2 : indices2) {
                          const std::shared_ptr<MapPoint>& p2 = points2[i2];
                          if (matched2[i2] || p2 == nullptr || p2->IsBad()) continue;
                          best.Add(RowDistance<D>(d1, Row<D>(desc2, i2)), i2);
                        }
                        if (!(best.best < thresholds.strict)) continue;
                        if (!PassesRatio(best.best, best.second, options.ratio)) continue;
                        (*matches)[i1] = points2[best.best_index];
                        matched2[best.best_index] = 1;
                        ++count;
                        if (options.check_orientation) {
                          histogram.Add(f1.undistorted(i1).angle,
                                        f2.undistorted(best.best_index).angle, i1);
                        }
                      }
                    });
  if (options.check_orientation) {
    for (int i1 : histogram.Rejected()) {
      (*matches)[i1] = nullptr;
      --count;
    }
  }
  return count;
}

void CheckCommon(const SearchThresholds& thresholds, const BowSearchOptions& options) {
  std::string why;
  CHECK(thresholds.Check(&why)) << "SearchThresholds: " << why;
  CHECK(options.Check(&why)) << "BowSearchOptions: " << why;
}

}  // namespace

int SearchByBow(const KeyFrame& keyframe, const Frame& frame, const SearchThresholds& thresholds,
                const BowSearchOptions& options, std::vector<std::shared_ptr<MapPoint>>* matches) {
  CHECK(matches != nullptr);
  CheckCommon(thresholds, options);
  CHECK(keyframe.HasBow()) << "SearchByBow: keyframe " << keyframe.id() << " has no BoW";
  CHECK(frame.HasBow()) << "SearchByBow: frame " << frame.index() << " has no BoW";
  CheckDescriptorType(keyframe.features().descriptors(), thresholds.type, "keyframe");
  CheckDescriptorType(frame.features().descriptors(), thresholds.type, "frame");
  if (thresholds.type == DescriptorType::kOrb) {
    return KeyFrameFrameImpl<OrbDistance>(keyframe, frame, thresholds, options, matches);
  }
  return KeyFrameFrameImpl<TFeatDistance>(keyframe, frame, thresholds, options, matches);
}

int SearchByBow(const KeyFrame& keyframe1, const KeyFrame& keyframe2,
                const SearchThresholds& thresholds, const BowSearchOptions& options,
                std::vector<std::shared_ptr<MapPoint>>* matches) {
  CHECK(matches != nullptr);
  CheckCommon(thresholds, options);
  CHECK(keyframe1.HasBow()) << "SearchByBow: keyframe " << keyframe1.id() << " has no BoW";
  CHECK(keyframe2.HasBow()) << "SearchByBow: keyframe " << keyframe2.id() << " has no BoW";
  CheckDescriptorType(keyframe1.features().descriptors(), thresholds.type, "keyframe1");
  CheckDescriptorType(keyframe2.features().descriptors(), thresholds.type, "keyframe2");
  if (thresholds.type == DescriptorType::kOrb) {
    return KeyFrameKeyFrameImpl<OrbDistance>(keyframe1, keyframe2, thresholds, options, matches);
  }
  return KeyFrameKeyFrameImpl<TFeatDistance>(keyframe1, keyframe2, thresholds, options, matches);
}

}  // namespace dfslam
