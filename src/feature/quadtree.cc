#include "feature/quadtree.h"

#include <algorithm>
#include <cmath>

#include "dfslam/util/logging.h"

namespace dfslam::internal {
namespace {

// A node owns the corner indices order_[begin, end) and the box [x0, x1) x [y0, y1).
struct Node {
  float x0, y0, x1, y1;
  int begin, end;
  int size() const { return end - begin; }
  // Two distinct integer positions always separate before a node gets this small; the guard
  // only protects against duplicated input positions.
  bool CanSplit() const { return size() > 1 && (x1 - x0 > 0.5f || y1 - y0 > 0.5f); }
};

class Quadtree {
 public:
  Quadtree(const std::vector<cv::KeyPoint>& corners, const cv::Rect2f& bounds) : corners_(corners) {
    order_.resize(corners.size());
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
    MakeRoots(bounds);
  }

  void Grow(int count);
  std::vector<cv::KeyPoint> Strongest(int count) const;

 private:
  void MakeRoots(const cv::Rect2f& bounds);
  // Replaces nodes_[i] by its non-empty children (the first in place, the others appended);
  // returns the indices of the children that can split further.
  void Split(int i, std::vector<int>* splittable);

  const std::vector<cv::KeyPoint>& corners_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

void Quadtree::MakeRoots(const cv::Rect2f& bounds) {
  // Square-ish roots: as many side by side as the aspect ratio says (ORB-SLAM's choice).
  const int num_roots =
      std::max(1, static_cast<int>(std::lround(bounds.width / std::max(bounds.height, 1.f))));
  const float root_width = bounds.width / num_roots;
  std::vector<int> root_of(corners_.size());
  std::vector<int> counts(num_roots, 0);
  for (size_t i = 0; i < corners_.size(); ++i) {
    const int r = static_cast<int>((corners_[i].pt.x - bounds.x) / root_width);
    root_of[i] = std::clamp(r, 0, num_roots - 1);
    ++counts[root_of[i]];
  }
  std::stable_sort(order_.begin(), order_.end(),
                   [&](int a, int b) { return root_of[a] < root_of[b]; });
  int begin = 0;
  for (int r = 0; r < num_roots; ++r) {
    if (counts[r] == 0) continue;
    const float x0 = bounds.x + r * root_width;
    nodes_.push_back(
        {x0, bounds.y, x0 + root_width, bounds.y + bounds.height, begin, begin + counts[r]});
    begin += counts[r];
  }
}

void Quadtree::Split(int i, std::vector<int>* splittable) {
  const Node parent = nodes_[i];
  const float xm = 0.5f * (parent.x0 + parent.x1);
  const float ym = 0.5f * (parent.y0 + parent.y1);
  auto first = order_.begin() + parent.begin;
  auto last = order_.begin() + parent.end;
  auto left_of = [&](int k) { return corners_[k].pt.x < xm; };
  auto above = [&](int k) { return corners_[k].pt.y < ym; };
  // Stable partitions keep the split independent of the standard library's algorithm choice.
  auto x_split = std::stable_partition(first, last, left_of);
  auto top_left_end = std::stable_partition(first, x_split, above);
  auto top_right_end = std::stable_partition(x_split, last, above);
  auto offset = [&](std::vector<int>::iterator it) {
    return static_cast<int>(it - order_.begin());
  };
  const Node children[4] = {{parent.x0, parent.y0, xm, ym, parent.begin, offset(top_left_end)},
                            {xm, parent.y0, parent.x1, ym, offset(x_split), offset(top_right_end)},
                            {parent.x0, ym, xm, parent.y1, offset(top_left_end), offset(x_split)},
                            {xm, ym, parent.x1, parent.y1, offset(top_right_end), parent.end}};
  bool replaced = false;
  for (const Node& child : children) {
    if (child.size() == 0) continue;
    int index = i;
    if (replaced) {
      index = static_cast<int>(nodes_.size());
      nodes_.push_back(child);
    } else {
      nodes_[i] = child;
      replaced = true;
    }
    if (child.CanSplit() && splittable != nullptr) splittable->push_back(index);
  }
}

void Quadtree::Grow(int count) {
  std::vector<int> splittable;
  for (size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].CanSplit()) splittable.push_back(static_cast<int>(i));
  }
  // Breadth-first rounds while a whole round cannot overshoot `count`.
  while (static_cast<int>(nodes_.size()) < count && !splittable.empty() &&
         nodes_.size() + 3 * splittable.size() <= static_cast<size_t>(count)) {
    std::vector<int> next;
    for (int i : splittable) Split(i, &next);
    splittable.swap(next);
  }
  // Last rounds: most populated nodes first, until `count` nodes exist.
  while (static_cast<int>(nodes_.size()) < count && !splittable.empty()) {
    std::stable_sort(splittable.begin(), splittable.end(),
                     [&](int a, int b) { return nodes_[a].size() > nodes_[b].size(); });
    std::vector<int> next;
    for (int i : splittable) {
      if (static_cast<int>(nodes_.size()) >= count) break;
      Split(i, &next);
    }
    splittable.swap(next);
  }
}

std::vector<cv::KeyPoint> Quadtree::Strongest(int count) const {
  std::vector<cv::KeyPoint> kept;
  kept.reserve(nodes_.size());
  for (const Node& node : nodes_) {
    int best = order_[node.begin];
    for (int k = node.begin + 1; k < node.end; ++k) {
      if (StrongerCorner(corners_[order_[k]], corners_[best])) best = order_[k];
    }
    kept.push_back(corners_[best]);
  }
  std::sort(kept.begin(), kept.end(), StrongerCorner);
  if (static_cast<int>(kept.size()) > count) kept.resize(count);
  return kept;
}

}  // namespace

bool StrongerCorner(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  if (a.response != b.response) return a.response > b.response;
  if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
  return a.pt.x < b.pt.x;
}

std::vector<cv::KeyPoint> DistributeQuadtree(const std::vector<cv::KeyPoint>& corners,
                                             const cv::Rect2f& bounds, int count) {
  if (count <= 0 || corners.empty()) return {};
  Quadtree tree(corners, bounds);
  tree.Grow(count);
  return tree.Strongest(count);
}

}  // namespace dfslam::internal
