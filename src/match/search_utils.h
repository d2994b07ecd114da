// Private helpers of the match module: descriptor row access for the distance templates, the
// rotation-consistency histogram and the projection window of the local-map search.
#ifndef DFSLAM_SRC_MATCH_SEARCH_UTILS_H_
#define DFSLAM_SRC_MATCH_SEARCH_UTILS_H_

#include <array>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/feature/distance.h"
#include "dfslam/match/searches.h"
#include "dfslam/util/logging.h"
#include "dfslam/vocabulary/bow_vector.h"

namespace dfslam::match_internal {

// "No distance yet": larger than any threshold of either descriptor type.
constexpr double kInfiniteDistance = std::numeric_limits<double>::infinity();

// Row i of a descriptor matrix as the element type of Distance D (the type was CHECKed once
// per call by CheckDescriptorType).
template <class D>
inline const typename D::Element* Row(const Descriptors& d, int i) {
  return d.data.ptr<typename D::Element>(i);
}

// Distance between two rows as a double (Hamming bits or L2), for comparisons with thresholds.
template <class D>
inline double RowDistance(const typename D::Element* a, const typename D::Element* b) {
  return static_cast<double>(D::Distance(a, b));
}

// CHECK-fails unless `d` holds descriptors of `type` in the layout of descriptors.h (or is
// empty): the one per-call check before the typed inner loops.
void CheckDescriptorType(const Descriptors& d, DescriptorType type, const char* what);

// ORB-SLAM2's rotation-consistency check: the difference of the two keypoint angles (degrees)
// goes into one of kRotationHistogramBins bins of 360 / bins degrees; matches outside the three
// most populated bins (bins below 10% of the best one do not count) are dropped.
//
// ORB-SLAM2 computes the bin as round(rot * (1 / 30)), which uses only 13 of its 30 bins (30
// degrees wide); we use the documented 30 bins of 12 degrees (round(rot * 30 / 360), 30 -> 0).
class RotationHistogram {
 public:
  // Records match `id` (any index the caller uses to undo it) with keypoint angles a1, a2.
  void Add(float angle1_deg, float angle2_deg, int id);
  // The ids recorded in bins other than the (up to) three kept bins.
  std::vector<int> Rejected() const;
  // Bin of an angle difference (degrees, any sign).
  static int BinOf(double angle1_deg, double angle2_deg);

 private:
  std::array<std::vector<int>, kRotationHistogramBins> bins_;
};

// Best and second-best distances of a candidate scan (ORB-SLAM2's bestDist / bestDist2).
struct BestTwo {
  double best = kInfiniteDistance;
  double second = kInfiniteDistance;
  int best_index = -1;
  int best_level = -1;
  int second_level = -1;
  void Add(double distance, int index, int level = -1) {
    if (distance < best) {
      second = best;
      second_level = best_level;
      best = distance;
      best_index = index;
      best_level = level;
    } else if (distance < second) {
      second = distance;
      second_level = level;
    }
  }
};

// The ratio test of ORB-SLAM2: best < ratio * second (a missing second best passes).
inline bool PassesRatio(double best, double second, double ratio) { return best < ratio * second; }

// Calls fn(features1, features2) for every vocabulary node present in both feature vectors
// (both sorted by node id: one lockstep walk, as ORB-SLAM2's SearchByBoW).
template <class Fn>
void ForEachCommonNode(const FeatureVector& a, const FeatureVector& b, Fn&& fn) {
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->node == ib->node) {
      fn(ia->features, ib->features);
      ++ia;
      ++ib;
    } else if (ia->node < ib->node) {
      ++ia;
    } else {
      ++ib;
    }
  }
}

}  // namespace dfslam::match_internal

#endif  // DFSLAM_SRC_MATCH_SEARCH_UTILS_H_
