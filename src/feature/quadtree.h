// Private: the quadtree that spreads one level's corners (see dfslam/feature/detector.h).
#ifndef DFSLAM_SRC_FEATURE_QUADTREE_H_
#define DFSLAM_SRC_FEATURE_QUADTREE_H_

#include <vector>

#include <opencv2/core.hpp>

namespace dfslam::internal {

// Keeps at most `count` corners of `corners` (all inside `bounds`), spread over the region:
// nodes are split into four until there are `count` of them (or none can split), the strongest
// corner of each node survives, and if more than `count` nodes exist the strongest `count`
// survivors are kept. Ties are broken by position (y, then x), so the result is deterministic.
// The result is sorted by decreasing response, then y, then x.
std::vector<cv::KeyPoint> DistributeQuadtree(const std::vector<cv::KeyPoint>& corners,
                                             const cv::Rect2f& bounds, int count);

// Strict weak order "stronger first": response descending, then y, then x ascending.
bool StrongerCorner(const cv::KeyPoint& a, const cv::KeyPoint& b);

}  // namespace dfslam::internal

#endif  // DFSLAM_SRC_FEATURE_QUADTREE_H_
