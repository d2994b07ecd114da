#include "dfslam/vocabulary/bow_vector.h"

#include <algorithm>

namespace dfslam {

BowVector BowVector::FromWeights(std::vector<BowEntry> weighted_words) {
  std::stable_sort(weighted_words.begin(), weighted_words.end(),
                   [](const BowEntry& a, const BowEntry& b) { return a.word < b.word; });
  BowVector result;
  result.entries_.reserve(weighted_words.size());
  double total = 0.0;
  for (size_t i = 0; i < weighted_words.size();) {
    const WordId word = weighted_words[i].word;
    double sum = 0.0;
    // Stable sort: repeats of a word are summed in input order, so equal inputs give
    // bit-identical vectors.
    for (; i < weighted_words.size() && weighted_words[i].word == word; ++i) {
      sum += weighted_words[i].weight;
    }
    if (sum > 0.0) {
      result.entries_.push_back({word, sum});
      total += sum;
    }
  }
  if (total > 0.0) {
    for (BowEntry& entry : result.entries_) entry.weight /= total;
  }
  return result;
}

double BowVector::WeightOf(WordId word) const {
  const auto it = std::lower_bound(entries_.begin(), entries_.end(), word,
                                   [](const BowEntry& e, WordId w) { return e.word < w; });
  return (it != entries_.end() && it->word == word) ? it->weight : 0.0;
}

double BowVector::L1Norm() const {
  double sum = 0.0;
  for (const BowEntry& entry : entries_) sum += entry.weight;
  return sum;
}

bool operator==(const BowVector& a, const BowVector& b) {
  return std::equal(a.entries_.begin(), a.entries_.end(), b.entries_.begin(), b.entries_.end(),
                    [](const BowEntry& x, const BowEntry& y) {
                      return x.word == y.word && x.weight == y.weight;
                    });
}

double L1Score(const BowVector& a, const BowVector& b) {
  double score = 0.0;
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->word < ib->word) {
      ++ia;
    } else if (ib->word < ia->word) {
      ++ib;
    } else {
      score += std::min(ia->weight, ib->weight);
      ++ia;
      ++ib;
    }
  }
  return std::clamp(score, 0.0, 1.0);
}

int CommonWords(const BowVector& a, const BowVector& b) {
  int common = 0;
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->word < ib->word) {
      ++ia;
    } else if (ib->word < ia->word) {
      ++ib;
    } else {
      ++common;
      ++ia;
      ++ib;
    }
  }
  return common;
}

FeatureVector FeatureVector::FromAssignments(std::vector<std::pair<NodeId, int>> node_of_feature) {
  std::sort(node_of_feature.begin(), node_of_feature.end());
  FeatureVector result;
  for (const auto& [node, feature] : node_of_feature) {
    if (result.nodes_.empty() || result.nodes_.back().node != node) {
      result.nodes_.push_back({node, {}});
    }
    result.nodes_.back().features.push_back(feature);
  }
  return result;
}

size_t FeatureVector::NumFeatures() const {
  size_t total = 0;
  for (const Node& node : nodes_) total += node.features.size();
  return total;
}

const std::vector<int>* FeatureVector::Find(NodeId node) const {
  const auto it = std::lower_bound(nodes_.begin(), nodes_.end(), node,
                                   [](const Node& n, NodeId id) { return n.node < id; });
  return (it != nodes_.end() && it->node == node) ? &it->features : nullptr;
}

bool operator==(const FeatureVector& a, const FeatureVector& b) {
  return std::equal(a.nodes_.begin(), a.nodes_.end(), b.nodes_.begin(), b.nodes_.end(),
                    [](const FeatureVector::Node& x, const FeatureVector::Node& y) {
                      return x.node == y.node && x.features == y.features;
                    });
}

}  // namespace dfslam
