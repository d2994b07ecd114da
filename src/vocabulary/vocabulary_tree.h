// The vocabulary tree proper, templated on the descriptor (descriptor_traits.h) and explicitly
// instantiated for BinaryDescriptor256 and FloatDescriptor128 in vocabulary_tree.cc and
// vocabulary_training.cc. Its storage is the .dfvoc file image (vocabulary_file.h) used in
// place, so a trained tree and the same tree loaded from disk are byte-identical.
//
// Immutable after construction; all const methods are safe from any number of threads.
#ifndef DFSLAM_SRC_VOCABULARY_VOCABULARY_TREE_H_
#define DFSLAM_SRC_VOCABULARY_VOCABULARY_TREE_H_

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/vocabulary/bow_vector.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "vocabulary/descriptor_traits.h"
#include "vocabulary/vocabulary_file.h"

namespace dfslam::vocabulary_internal {

// Tree content before it is packed into a file image.
template <class Traits>
struct TreeContent {
  std::vector<NodeRecord> nodes;                  // breadth-first, root first
  std::vector<typename Traits::Element> centres;  // nodes.size() * kLength (root: zeros)
  std::vector<uint32_t> word_nodes;               // node of each word
  std::vector<float> word_weights;                // IDF of each word
  uint32_t branching = 0;
  uint32_t depth = 0;
  uint64_t training_descriptors = 0;
  uint64_t training_images = 0;
  uint64_t seed = 0;
  uint32_t descriptor_type = static_cast<uint32_t>(Traits::kType);  // TFeat or onnx for float
  uint64_t model_hash = 0;                                          // FileHeader::model_hash
  uint32_t model_dims = 0;                                          // FileHeader::model_dims
};

template <class Traits>
class VocabularyTree {
 public:
  using Element = typename Traits::Element;

  // Takes a file image that passed ValidateImage and checks the tree structure (children
  // contiguous and in range, depths, word table, finite weights and centres), so that descending
  // is memory-safe for any file. Throws FileError naming `path`.
  static VocabularyTree FromImage(AlignedBuffer image, const std::string& path);
  // As FromImage, for an image whose ValidateImage already returned `header` and `layout`.
  static VocabularyTree FromValidatedImage(AlignedBuffer image, const FileHeader& header,
                                           const FileLayout& layout, const std::string& path);
  // Packs content into a sealed (checksummed) image and wraps it.
  static VocabularyTree FromContent(const TreeContent<Traits>& content);
  // Hierarchical k-means over the images' descriptors, then IDF weights (vocabulary_training.cc).
  // The caller has checked the options and the descriptors' type and shape.
  static VocabularyTree Train(const std::vector<Descriptors>& images,
                              const VocabularyTrainingOptions& options,
                              const ProgressCallback& progress);

  const FileHeader& header() const { return header_; }
  const AlignedBuffer& image() const { return image_; }
  size_t num_nodes() const { return header_.node_count; }
  size_t num_words() const { return header_.word_count; }
  int branching() const { return static_cast<int>(header_.branching); }
  int depth() const { return static_cast<int>(header_.depth); }
  const NodeRecord& node(NodeId id) const { return nodes_[id]; }
  const Element* centre(NodeId id) const { return centres_ + size_t{id} * Traits::kLength; }
  float word_weight(WordId word) const { return weights_[word]; }
  NodeId word_node(WordId word) const { return word_nodes_[word]; }

  // Descends from the root to a leaf (O(k * L)). Returns the leaf's word and, if `node_at_depth`
  // is not null, the deepest node of the path at depth <= target_depth.
  WordId Quantize(const Element* descriptor, int target_depth, NodeId* node_at_depth) const {
    NodeId id = 0;
    NodeId at = 0;
    while (nodes_[id].num_children != 0) {
      const NodeRecord& n = nodes_[id];
      typename Traits::Distance distance;
      id = n.first_child + static_cast<NodeId>(nearest_(descriptor, centre(n.first_child),
                                                        n.num_children, &distance));
      if (nodes_[id].depth <= target_depth) at = id;
    }
    if (node_at_depth != nullptr) *node_at_depth = at;
    return nodes_[id].word;
  }

  // `rows` must be of Traits::kMatType with Traits::kLength columns (checked by the caller).
  void Transform(const cv::Mat& rows, BowVector* bow, FeatureVector* features, int levels_up) const;
  std::vector<WordId> QuantizeAll(const cv::Mat& rows) const;

 private:
  VocabularyTree(AlignedBuffer image, const FileHeader& header, const FileLayout& layout);
  void CheckStructure(const std::string& path) const;

  AlignedBuffer image_;
  FileHeader header_{};
  const NodeRecord* nodes_ = nullptr;  // views into image_
  const Element* centres_ = nullptr;
  const float* weights_ = nullptr;
  const uint32_t* word_nodes_ = nullptr;
  typename Traits::NearestFn nearest_ = nullptr;
};

}  // namespace dfslam::vocabulary_internal

#endif  // DFSLAM_SRC_VOCABULARY_VOCABULARY_TREE_H_
