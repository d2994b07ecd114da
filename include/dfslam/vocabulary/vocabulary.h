// Bag-of-words vocabulary: a hierarchical k-means tree over local descriptors (branching k,
// depth L, words = leaves) with TF-IDF word weights, as in DBoW2 / ORB-SLAM2.
//
//   auto vocabulary = Vocabulary::Load("Vocabulary/orb.dfvoc", DescriptorType::kOrb);
//   BowVector bow;
//   FeatureVector features;
//   vocabulary->Transform(frame_descriptors, &bow, &features, /*levels_up=*/3);
//   double similarity = vocabulary->Score(bow, other_bow);
//
// The interface dispatches on the descriptor type once per call; underneath, the tree is a
// template with compile-time descriptor sizes (binary 256-bit / Hamming with bitwise-majority
// centres; float 128-D unit vectors / L2 with re-normalised mean centres), instantiated in
// src/vocabulary/. File format, training and scores: docs/vocabulary.md.
//
// Thread safety: a Vocabulary is immutable after Load/Train; every const method may be called
// from any number of threads at once.
#ifndef DFSLAM_VOCABULARY_VOCABULARY_H_
#define DFSLAM_VOCABULARY_VOCABULARY_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dfslam/feature/descriptors.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/bow_vector.h"

namespace dfslam {

struct VocabularyTrainingOptions {
  int branching = 10;       // k: children per node (2..255)
  int depth = 5;            // L: levels below the root (1..10); words <= k^L
  int max_iterations = 25;  // cap on k-means (Lloyd) iterations per node
  uint64_t seed = 1;        // seeds k-means++ and the descriptor sample; same seed, same tree
  int num_threads = 0;      // worker threads; 0: all cores. The tree does not depend on it.
  size_t max_cluster_descriptors = 0;  // cluster a seeded uniform sample of at most this many
                                       // descriptors (0: all); the IDF uses every descriptor
  uint64_t model_hash = 0;             // the descriptor model's ModelFileHash (0: none, e.g. ORB)
  int model_dims = 0;                  // its output dimension (informative; 0: not recorded)
  bool Check(std::string* why) const;
};

// Progress of a long job: fraction in [0, 1] and a short description of the stage.
using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

// How a vocabulary is used by a set of images (training or held-out), for the training report.
struct VocabularyUsage {
  size_t images = 0;           // images transformed
  size_t descriptors = 0;      // descriptors transformed
  size_t words = 0;            // words in the vocabulary
  size_t words_used = 0;       // words hit by at least one descriptor
  int min_leaf_depth = 0;      // shallowest word (leaf) in the tree
  int max_leaf_depth = 0;      // deepest word (leaf) in the tree
  double mean_leaf_depth = 0;  // mean depth of the words
  double balance = 0;          // entropy of the word histogram / log(words): 1 = perfectly even
  size_t max_word_count = 0;   // descriptors in the most popular word
  double mean_words_per_image = 0;  // distinct words per image (mean BoW vector size)
};

class Vocabulary {
 public:
  virtual ~Vocabulary() = default;

  // Reads a .dfvoc file (one bulk read, parsed in place). Throws FileError naming the file when
  // it is missing, truncated or corrupt (bad magic, version, sizes, checksum, tree structure),
  // and ModelError naming the file and both types when it holds descriptors of another type
  // than `expected`.
  static std::unique_ptr<Vocabulary> Load(const std::string& path, DescriptorType expected);
  // As above, accepting either descriptor type.
  static std::unique_ptr<Vocabulary> LoadAnyType(const std::string& path);

  // Builds a vocabulary from the descriptors of training images (all of `type`; one Descriptors
  // per image, which is the document unit of the IDF: idf(w) = log(N / n_w) with N images and
  // n_w images containing w). Throws SettingsError for invalid options and InvalidArgument for
  // descriptors of the wrong type or shape or no descriptors at all.
  static std::unique_ptr<Vocabulary> Train(DescriptorType type,
                                           const std::vector<Descriptors>& images,
                                           const VocabularyTrainingOptions& options,
                                           const ProgressCallback& progress = {});

  // Writes the file atomically. Throws FileError if `path` exists and !overwrite, or on failure.
  virtual void Save(const std::string& path, bool overwrite) const = 0;
  // The file image Save writes (for checksums and tests).
  virtual std::string Serialize() const = 0;

  virtual DescriptorType descriptor_type() const = 0;
  // FNV-1a 64 of the bytes of the ONNX model whose descriptors trained it; 0 when none was
  // recorded (ORB, or a version-1 file). CheckModel compares it with the run's model.
  virtual uint64_t model_hash() const = 0;
  // The model's output dimension as recorded (0: not recorded).
  virtual int model_dims() const = 0;
  // Number of words (leaves).
  virtual size_t size() const = 0;
  // Number of tree nodes including the root.
  virtual size_t num_nodes() const = 0;
  // k and L the tree was built with (some branches may be shallower or narrower).
  virtual int branching() const = 0;
  virtual int depth() const = 0;
  // IDF weight of a word.
  virtual double WordWeight(WordId word) const = 0;

  // BoW vector of a frame and, if `features` is not null, its feature vector at tree depth
  // max(0, depth() - levels_up) (a leaf shallower than that stands for itself). Cost O(k * L)
  // per descriptor. Throws InvalidArgument for descriptors of another type or shape, or a
  // negative levels_up. Empty descriptors give empty vectors.
  virtual void Transform(const Descriptors& descriptors, BowVector* bow, FeatureVector* features,
                         int levels_up) const = 0;
  // The word of each descriptor (same checks as Transform).
  virtual std::vector<WordId> Quantize(const Descriptors& descriptors) const = 0;
  // L1 score of two BoW vectors made by this vocabulary, in [0, 1].
  virtual double Score(const BowVector& a, const BowVector& b) const { return L1Score(a, b); }

  // Word statistics over a set of images (e.g. the training set) and the tree's shape.
  virtual VocabularyUsage MeasureUsage(const std::vector<Descriptors>& images) const = 0;
};

// Throws ModelError naming `vocabulary_path`, `model_path` and both hashes when the vocabulary
// records a model (model_hash() != 0) other than `model_hash` (ModelFileHash of `model_path`).
// A vocabulary that records no model passes (older files; descriptors without a model).
void CheckVocabularyModel(const Vocabulary& vocabulary, const std::string& vocabulary_path,
                          uint64_t model_hash, const std::string& model_path);

// "0x" and 16 hex digits, as the model and vocabulary messages print hashes.
std::string HashText(uint64_t hash);

}  // namespace dfslam

#endif  // DFSLAM_VOCABULARY_VOCABULARY_H_
