// Bag-of-words representations of one image (frame or keyframe).
//
//   BowVector:     sparse word id -> TF-IDF weight, sorted by word id, L1-normalised (the weights
//                  of a non-empty vector sum to 1). Compared with L1Score.
//   FeatureVector: node id (at a chosen tree level) -> indices of the image's features that fell
//                  under that node, sorted by node id and, within a node, by feature index. Two
//                  frames' feature vectors are walked in lockstep to match only features that share
//                  a node (ORB-SLAM2's SearchByBoW).
//
// Both are plain values: no locking, copy freely.
#ifndef DFSLAM_VOCABULARY_BOW_VECTOR_H_
#define DFSLAM_VOCABULARY_BOW_VECTOR_H_

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace dfslam {

// Index of a word (a leaf of the vocabulary tree), 0 .. Vocabulary::size() - 1.
using WordId = uint32_t;
// Index of a node of the vocabulary tree in breadth-first order (the root is 0).
using NodeId = uint32_t;

struct BowEntry {
  WordId word = 0;
  double weight = 0.0;
};

class BowVector {
 public:
  using const_iterator = std::vector<BowEntry>::const_iterator;

  BowVector() = default;
  // From (word, weight) pairs in any order with repeats; repeated words add up, non-positive
  // totals are dropped, and the result is L1-normalised (empty if nothing positive remains).
  static BowVector FromWeights(std::vector<BowEntry> weighted_words);

  const std::vector<BowEntry>& entries() const { return entries_; }
  const_iterator begin() const { return entries_.begin(); }
  const_iterator end() const { return entries_.end(); }
  size_t size() const { return entries_.size(); }
  bool empty() const { return entries_.empty(); }
  // Weight of `word`, 0 if absent (binary search).
  double WeightOf(WordId word) const;
  // Sum of the weights (1 for a non-empty vector, up to rounding).
  double L1Norm() const;

  friend bool operator==(const BowVector& a, const BowVector& b);

 private:
  std::vector<BowEntry> entries_;  // sorted by word, unique, weights > 0
};

bool operator==(const BowVector& a, const BowVector& b);
inline bool operator!=(const BowVector& a, const BowVector& b) { return !(a == b); }

// DBoW2's L1 score for L1-normalised vectors: s = 1 - 0.5 * |a - b|_1, in [0, 1]; 1 for equal
// vectors, 0 for vectors with no word in common. Computed as sum over common words of
// min(a_w, b_w), which is the same number for non-negative normalised weights.
double L1Score(const BowVector& a, const BowVector& b);

// Number of words that both vectors contain.
int CommonWords(const BowVector& a, const BowVector& b);

class FeatureVector {
 public:
  struct Node {
    NodeId node = 0;
    std::vector<int> features;  // ascending feature (keypoint) indices
  };
  using const_iterator = std::vector<Node>::const_iterator;

  FeatureVector() = default;
  // From (node, feature index) pairs in any order; each feature index should appear once.
  static FeatureVector FromAssignments(std::vector<std::pair<NodeId, int>> node_of_feature);

  const std::vector<Node>& nodes() const { return nodes_; }
  const_iterator begin() const { return nodes_.begin(); }
  const_iterator end() const { return nodes_.end(); }
  // Number of distinct nodes.
  size_t size() const { return nodes_.size(); }
  bool empty() const { return nodes_.empty(); }
  // Total number of features over all nodes.
  size_t NumFeatures() const;
  // The features under `node`, or nullptr (binary search).
  const std::vector<int>* Find(NodeId node) const;

  friend bool operator==(const FeatureVector& a, const FeatureVector& b);

 private:
  std::vector<Node> nodes_;  // sorted by node id, unique, non-empty feature lists
};

bool operator==(const FeatureVector& a, const FeatureVector& b);
inline bool operator!=(const FeatureVector& a, const FeatureVector& b) { return !(a == b); }

}  // namespace dfslam

#endif  // DFSLAM_VOCABULARY_BOW_VECTOR_H_
