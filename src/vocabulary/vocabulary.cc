// The runtime-polymorphic face of the templated tree: one virtual call per frame, dispatching on
// the descriptor type the vocabulary was built for.
#include "dfslam/vocabulary/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "vocabulary/parallel.h"
#include "vocabulary/vocabulary_tree.h"

namespace dfslam {
namespace {

using vocabulary_internal::AlignedBuffer;
using vocabulary_internal::BinaryDescriptor256;
using vocabulary_internal::FloatDescriptor128;
using vocabulary_internal::VocabularyTree;

std::string MatShape(const cv::Mat& m) {
  return std::to_string(m.rows) + "x" + std::to_string(m.cols) + " " + cv::typeToString(m.type());
}

// Throws InvalidArgument unless `d` holds descriptors of `expected`'s type and shape.
void CheckDescriptors(const Descriptors& d, DescriptorType expected, const std::string& what) {
  if (d.type != expected) {
    throw InvalidArgument(what + ": vocabulary is for '" + DescriptorTypeName(expected) +
                          "' descriptors, got '" + DescriptorTypeName(d.type) + "'");
  }
  if (d.data.empty()) return;
  if (d.data.type() != DescriptorMatType(expected) || d.data.cols != DescriptorCols(expected) ||
      d.data.dims != 2) {
    throw InvalidArgument(what + ": '" + DescriptorTypeName(expected) +
                          "' descriptors must be N x " + std::to_string(DescriptorCols(expected)) +
                          " " + cv::typeToString(DescriptorMatType(expected)) + ", got " +
                          MatShape(d.data));
  }
}

template <class Traits>
class TreeVocabulary final : public Vocabulary {
 public:
  explicit TreeVocabulary(VocabularyTree<Traits> tree) : tree_(std::move(tree)) {}

  void Save(const std::string& path, bool overwrite) const override {
    std::error_code ec;
    if (!overwrite && std::filesystem::exists(path, ec)) {
      throw FileError(DescribeProblem(path, "", "already exists; refusing to overwrite it"));
    }
    WriteFileAtomically(path, Serialize());
  }
  std::string Serialize() const override {
    const AlignedBuffer& image = tree_.image();
    return std::string(reinterpret_cast<const char*>(image.data()), image.size());
  }

  DescriptorType descriptor_type() const override {
    return static_cast<DescriptorType>(tree_.header().descriptor_type);
  }
  uint64_t model_hash() const override { return tree_.header().model_hash; }
  int model_dims() const override { return static_cast<int>(tree_.header().model_dims); }
  size_t size() const override { return tree_.num_words(); }
  size_t num_nodes() const override { return tree_.num_nodes(); }
  int branching() const override { return tree_.branching(); }
  int depth() const override { return tree_.depth(); }
  double WordWeight(WordId word) const override {
    CHECK_LT(word, tree_.num_words());
    return tree_.word_weight(word);
  }

  void Transform(const Descriptors& descriptors, BowVector* bow, FeatureVector* features,
                 int levels_up) const override {
    CheckDescriptors(descriptors, descriptor_type(), "Vocabulary::Transform");
    if (levels_up < 0) {
      throw InvalidArgument("Vocabulary::Transform: levels_up must be >= 0, got " +
                            std::to_string(levels_up));
    }
    tree_.Transform(descriptors.data, bow, features, levels_up);
  }

  std::vector<WordId> Quantize(const Descriptors& descriptors) const override {
    CheckDescriptors(descriptors, descriptor_type(), "Vocabulary::Quantize");
    return tree_.QuantizeAll(descriptors.data);
  }

  VocabularyUsage MeasureUsage(const std::vector<Descriptors>& images) const override;

 private:
  VocabularyTree<Traits> tree_;
};

template <class Traits>
VocabularyUsage TreeVocabulary<Traits>::MeasureUsage(const std::vector<Descriptors>& images) const {
  VocabularyUsage usage;
  usage.images = images.size();
  usage.words = tree_.num_words();
  std::vector<size_t> counts(usage.words, 0);
  size_t distinct_per_image = 0;
  for (const Descriptors& image : images) {
    std::vector<WordId> words = Quantize(image);
    usage.descriptors += words.size();
    for (WordId w : words) ++counts[w];
    std::sort(words.begin(), words.end());
    distinct_per_image += std::unique(words.begin(), words.end()) - words.begin();
  }
  double entropy = 0.0;
  for (size_t c : counts) {
    if (c == 0) continue;
    ++usage.words_used;
    usage.max_word_count = std::max(usage.max_word_count, c);
    const double p = static_cast<double>(c) / usage.descriptors;
    entropy -= p * std::log(p);
  }
  usage.balance = usage.words > 1 ? entropy / std::log(static_cast<double>(usage.words)) : 1.0;
  usage.mean_words_per_image = images.empty() ? 0.0 : double(distinct_per_image) / images.size();
  usage.min_leaf_depth = tree_.depth();
  double depth_sum = 0.0;
  for (WordId w = 0; w < usage.words; ++w) {
    const int d = tree_.node(tree_.word_node(w)).depth;
    usage.min_leaf_depth = std::min(usage.min_leaf_depth, d);
    usage.max_leaf_depth = std::max(usage.max_leaf_depth, d);
    depth_sum += d;
  }
  usage.mean_leaf_depth = usage.words > 0 ? depth_sum / usage.words : 0.0;
  return usage;
}

std::unique_ptr<Vocabulary> LoadImpl(const std::string& path, const DescriptorType* expected) {
  RequireFile(path, "vocabulary file");
  AlignedBuffer image = vocabulary_internal::ReadFileBulk(path);
  vocabulary_internal::FileLayout layout;
  const vocabulary_internal::FileHeader header =
      vocabulary_internal::ValidateImage(image, path, &layout);
  const auto type = static_cast<DescriptorType>(header.descriptor_type);
  if (expected != nullptr && type != *expected) {
    throw ModelError(DescribeProblem(path, "descriptor_type",
                                     std::string("vocabulary is for '") + DescriptorTypeName(type) +
                                         "' descriptors but '" + DescriptorTypeName(*expected) +
                                         "' descriptors are configured"));
  }
  if (type == DescriptorType::kOrb) {
    return std::make_unique<TreeVocabulary<BinaryDescriptor256>>(
        VocabularyTree<BinaryDescriptor256>::FromValidatedImage(std::move(image), header, layout,
                                                                path));
  }
  return std::make_unique<TreeVocabulary<FloatDescriptor128>>(
      VocabularyTree<FloatDescriptor128>::FromValidatedImage(std::move(image), header, layout,
                                                             path));
}

}  // namespace

bool VocabularyTrainingOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (branching < 2 || branching > 255) return fail("branching must be in 2..255");
  if (depth < 1 || depth > 10) return fail("depth must be in 1..10");
  if (std::pow(static_cast<double>(branching), depth) > 2e8) {
    return fail("branching^depth must not exceed 2e8 words");
  }
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (num_threads < 0) return fail("num_threads must be >= 0 (0: all cores)");
  return true;
}

std::string HashText(uint64_t hash) {
  std::ostringstream s;
  s << "0x" << std::hex << std::setw(16) << std::setfill('0') << hash;
  return s.str();
}

void CheckVocabularyModel(const Vocabulary& vocabulary, const std::string& vocabulary_path,
                          uint64_t model_hash, const std::string& model_path) {
  if (vocabulary.model_hash() == 0 || vocabulary.model_hash() == model_hash) return;
  throw ModelError(
      DescribeProblem(vocabulary_path, "model_hash",
                      "the vocabulary was trained on the descriptors of another model (hash " +
                          HashText(vocabulary.model_hash()) + ") than the configured model '" +
                          model_path + "' (hash " + HashText(model_hash) +
                          "); train one for this model (dfslam_train_vocabulary --descriptor onnx "
                          "--settings ...)"));
}

std::unique_ptr<Vocabulary> Vocabulary::Load(const std::string& path, DescriptorType expected) {
  return LoadImpl(path, &expected);
}

std::unique_ptr<Vocabulary> Vocabulary::LoadAnyType(const std::string& path) {
  return LoadImpl(path, nullptr);
}

std::unique_ptr<Vocabulary> Vocabulary::Train(DescriptorType type,
                                              const std::vector<Descriptors>& images,
                                              const VocabularyTrainingOptions& options,
                                              const ProgressCallback& progress) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("vocabulary training options: " + why);
  for (size_t i = 0; i < images.size(); ++i) {
    CheckDescriptors(images[i], type, "Vocabulary::Train: image " + std::to_string(i));
  }
  if (type == DescriptorType::kOrb) {
    return std::make_unique<TreeVocabulary<BinaryDescriptor256>>(
        VocabularyTree<BinaryDescriptor256>::Train(images, options, progress));
  }
  return std::make_unique<TreeVocabulary<FloatDescriptor128>>(
      VocabularyTree<FloatDescriptor128>::Train(images, options, progress));
}

}  // namespace dfslam
