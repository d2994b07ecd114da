#include "vocabulary/vocabulary_tree.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam::vocabulary_internal {
namespace {

[[noreturn]] void Corrupt(const std::string& path, const std::string& field,
                          const std::string& problem) {
  throw FileError(DescribeProblem(path, field, "corrupt tree: " + problem));
}

template <class Element>
bool AllFinite(const Element* values, size_t count) {
  if constexpr (std::is_floating_point_v<Element>) {
    for (size_t i = 0; i < count; ++i) {
      if (!std::isfinite(values[i])) return false;
    }
  }
  return true;
}

}  // namespace

template <class Traits>
VocabularyTree<Traits>::VocabularyTree(AlignedBuffer image, const FileHeader& header,
                                       const FileLayout& layout)
    : image_(std::move(image)), header_(header), nearest_(Traits::SelectNearest()) {
  const uint8_t* base = image_.data();
  nodes_ = reinterpret_cast<const NodeRecord*>(base + layout.nodes_offset);
  centres_ = reinterpret_cast<const Element*>(base + layout.centres_offset);
  weights_ = reinterpret_cast<const float*>(base + layout.weights_offset);
  word_nodes_ = reinterpret_cast<const uint32_t*>(base + layout.word_nodes_offset);
}

template <class Traits>
VocabularyTree<Traits> VocabularyTree<Traits>::FromImage(AlignedBuffer image,
                                                         const std::string& path) {
  FileLayout layout;
  const FileHeader header = ValidateImage(image, path, &layout);
  return FromValidatedImage(std::move(image), header, layout, path);
}

template <class Traits>
VocabularyTree<Traits> VocabularyTree<Traits>::FromValidatedImage(AlignedBuffer image,
                                                                  const FileHeader& header,
                                                                  const FileLayout& layout,
                                                                  const std::string& path) {
  CHECK_EQ(header.descriptor_type == static_cast<uint32_t>(DescriptorType::kOrb),
           Traits::kType == DescriptorType::kOrb);
  VocabularyTree tree(std::move(image), header, layout);
  tree.CheckStructure(path);
  return tree;
}

// Every node but the root is a child of exactly one earlier node; children are contiguous and
// numbered in breadth-first order; leaves and words map one to one.
template <class Traits>
void VocabularyTree<Traits>::CheckStructure(const std::string& path) const {
  const uint32_t node_count = header_.node_count;
  const uint32_t word_count = header_.word_count;
  if (nodes_[0].parent != kNoParent || nodes_[0].depth != 0 || nodes_[0].num_children == 0) {
    Corrupt(path, "nodes[0]", "the root must have no parent, depth 0 and children");
  }
  uint64_t next_child = 1;
  uint32_t leaves = 0;
  for (uint32_t i = 0; i < node_count; ++i) {
    const NodeRecord& n = nodes_[i];
    auto field = [i]() { return "nodes[" + std::to_string(i) + "]"; };
    if (n.num_children > 0) {
      if (n.first_child != next_child || n.num_children > header_.branching ||
          next_child + n.num_children > node_count || n.word != kNoWord) {
        Corrupt(path, field(), "bad children or word of an inner node");
      }
      for (uint32_t c = n.first_child; c < n.first_child + n.num_children; ++c) {
        if (nodes_[c].parent != i || nodes_[c].depth != n.depth + 1 ||
            nodes_[c].depth > header_.depth) {
          Corrupt(path, "nodes[" + std::to_string(c) + "]", "bad parent or depth");
        }
      }
      next_child += n.num_children;
    } else {
      if (i == 0 || n.first_child != 0 || n.word >= word_count || word_nodes_[n.word] != i) {
        Corrupt(path, field(), "bad word of a leaf");
      }
      ++leaves;
    }
  }
  if (next_child != node_count || leaves != word_count) {
    Corrupt(path, "nodes", "nodes unreachable from the root or words without a leaf");
  }
  for (uint32_t w = 0; w < word_count; ++w) {
    if (!std::isfinite(weights_[w]) || weights_[w] < 0.0f) {
      Corrupt(path, "weights[" + std::to_string(w) + "]", "negative or non-finite word weight");
    }
  }
  if (!AllFinite(centres_, size_t{node_count} * Traits::kLength)) {
    Corrupt(path, "centres", "non-finite cluster centre");
  }
}

template <class Traits>
VocabularyTree<Traits> VocabularyTree<Traits>::FromContent(const TreeContent<Traits>& content) {
  CHECK_EQ(content.centres.size(), content.nodes.size() * Traits::kLength);
  CHECK_EQ(content.word_nodes.size(), content.word_weights.size());
  FileHeader h{};
  std::memcpy(h.magic, kMagic, sizeof(kMagic));
  h.version = kFormatVersion;
  h.header_bytes = sizeof(FileHeader);
  h.descriptor_type = content.descriptor_type;
  h.model_hash = content.model_hash;
  h.model_dims = content.model_dims;
  h.element_type = Traits::kElementCode;
  h.descriptor_length = Traits::kLength;
  h.descriptor_bytes = Traits::kBytes;
  h.branching = content.branching;
  h.depth = content.depth;
  h.node_count = static_cast<uint32_t>(content.nodes.size());
  h.word_count = static_cast<uint32_t>(content.word_nodes.size());
  h.weighting = kWeightingTfIdf;
  h.scoring = kScoringL1;
  h.training_descriptors = content.training_descriptors;
  h.training_images = content.training_images;
  h.seed = content.seed;
  const FileLayout layout = ComputeLayout(h.node_count, h.word_count, Traits::kBytes);
  h.file_bytes = layout.total_bytes;
  AlignedBuffer image(layout.total_bytes);
  uint8_t* base = image.data();
  std::memcpy(base + layout.nodes_offset, content.nodes.data(),
              content.nodes.size() * sizeof(NodeRecord));
  std::memcpy(base + layout.centres_offset, content.centres.data(),
              content.centres.size() * sizeof(Element));
  std::memcpy(base + layout.weights_offset, content.word_weights.data(),
              content.word_weights.size() * sizeof(float));
  std::memcpy(base + layout.word_nodes_offset, content.word_nodes.data(),
              content.word_nodes.size() * sizeof(uint32_t));
  std::memcpy(base, &h, sizeof(h));
  h.checksum = ImageChecksum(base, image.size());
  std::memcpy(base, &h, sizeof(h));
  // A tree we built ourselves passes the loader's checks too (a failure here is a bug).
  return FromImage(std::move(image), "<new vocabulary>");
}

template <class Traits>
void VocabularyTree<Traits>::Transform(const cv::Mat& rows, BowVector* bow, FeatureVector* features,
                                       int levels_up) const {
  const int target_depth = std::max(0, depth() - levels_up);
  std::vector<BowEntry> weighted;
  std::vector<std::pair<NodeId, int>> node_of_feature;
  weighted.reserve(rows.rows);
  if (features != nullptr) node_of_feature.reserve(rows.rows);
  for (int i = 0; i < rows.rows; ++i) {
    NodeId at = 0;
    const WordId word = Quantize(rows.ptr<Element>(i), target_depth, &at);
    weighted.push_back({word, static_cast<double>(weights_[word])});
    if (features != nullptr) node_of_feature.emplace_back(at, i);
  }
  if (bow != nullptr) *bow = BowVector::FromWeights(std::move(weighted));
  if (features != nullptr) *features = FeatureVector::FromAssignments(std::move(node_of_feature));
}

template <class Traits>
std::vector<WordId> VocabularyTree<Traits>::QuantizeAll(const cv::Mat& rows) const {
  std::vector<WordId> words(rows.rows);
  for (int i = 0; i < rows.rows; ++i) words[i] = Quantize(rows.ptr<Element>(i), 0, nullptr);
  return words;
}

template class VocabularyTree<BinaryDescriptor256>;
template class VocabularyTree<FloatDescriptor128>;

}  // namespace dfslam::vocabulary_internal
