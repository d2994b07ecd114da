// The .dfvoc format: corruption and truncation detection, type mismatch, structural checks, and
// load time of full-size trees.
#include "vocabulary/vocabulary_file.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "dfslam/util/timer.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "testing/test_support.h"
#include "vocabulary/vocabulary_tree.h"

namespace dfslam::vocabulary_internal {
namespace {

using testing::TempDir;

// A complete k-ary tree of depth L with random centres and weights (no training: fast).
template <class Traits>
TreeContent<Traits> FullTree(int k, int depth, uint64_t seed) {
  TreeContent<Traits> t;
  t.branching = k;
  t.depth = depth;
  Random random(seed);
  t.nodes.push_back({0, kNoWord, kNoParent, 0, 0});
  t.centres.assign(Traits::kLength, typename Traits::Element{});
  size_t level_begin = 0, level_end = 1;
  for (int d = 0; d < depth; ++d) {
    for (size_t parent = level_begin; parent < level_end; ++parent) {
      t.nodes[parent].first_child = static_cast<uint32_t>(t.nodes.size());
      t.nodes[parent].num_children = static_cast<uint16_t>(k);
      for (int c = 0; c < k; ++c) {
        t.nodes.push_back(
            {0, kNoWord, static_cast<uint32_t>(parent), 0, static_cast<uint16_t>(d + 1)});
        for (int j = 0; j < Traits::kLength; ++j) {
          if constexpr (std::is_same_v<typename Traits::Element, uint8_t>) {
            t.centres.push_back(static_cast<uint8_t>(random.UniformInt(0, 255)));
          } else {
            t.centres.push_back(static_cast<float>(random.Gaussian() / std::sqrt(128.0)));
          }
        }
      }
    }
    level_begin = level_end;
    level_end = t.nodes.size();
  }
  for (size_t i = level_begin; i < level_end; ++i) {
    t.nodes[i].word = static_cast<uint32_t>(t.word_nodes.size());
    t.word_nodes.push_back(static_cast<uint32_t>(i));
    t.word_weights.push_back(static_cast<float>(random.Uniform(0.0, 5.0)));
  }
  return t;
}

template <class Traits>
std::string ImageBytes(const VocabularyTree<Traits>& tree) {
  return std::string(reinterpret_cast<const char*>(tree.image().data()), tree.image().size());
}

// k = 3, L = 2: 13 nodes (leaves 4..12), 9 words.
std::string SmallOrbFile() {
  return ImageBytes(
      VocabularyTree<BinaryDescriptor256>::FromContent(FullTree<BinaryDescriptor256>(3, 2, 1)));
}

// Runs Load on `bytes` and returns the FileError's message ("" if none was thrown).
std::string LoadError(const std::string& bytes, DescriptorType expected = DescriptorType::kOrb) {
  TempDir dir;
  const std::string path = dir.File("x.dfvoc");
  testing::WriteTextFile(path, bytes);
  try {
    Vocabulary::Load(path, expected);
  } catch (const FileError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << "message must name the file: " << message;
    return message;
  }
  return "";
}

void ResealChecksum(std::string* bytes) {
  FileHeader h;
  std::memcpy(&h, bytes->data(), sizeof(h));
  h.checksum = ImageChecksum(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size());
  std::memcpy(bytes->data(), &h, sizeof(h));
}

TEST(VocabularyFileTest, LayoutIsAlignedAndExact) {
  const FileLayout l = ComputeLayout(13, 9, 32);
  EXPECT_EQ(l.nodes_offset, 128u);
  EXPECT_EQ(l.centres_offset % 64, 0u);
  EXPECT_EQ(l.weights_offset % 64, 0u);
  EXPECT_EQ(l.word_nodes_offset % 64, 0u);
  EXPECT_EQ(l.total_bytes, l.word_nodes_offset + 9 * 4);
  EXPECT_EQ(SmallOrbFile().size(), l.total_bytes);
  EXPECT_EQ(SmallOrbFile().substr(0, 8), std::string(kMagic, 8));
}

TEST(VocabularyFileTest, ValidFileLoads) { EXPECT_EQ(LoadError(SmallOrbFile()), ""); }

TEST(VocabularyFileTest, FlippedPayloadByteIsAChecksumError) {
  const std::string good = SmallOrbFile();
  for (size_t offset : {size_t{200}, good.size() / 2, good.size() - 1}) {
    std::string bad = good;
    bad[offset] ^= 0x10;
    EXPECT_NE(LoadError(bad).find("checksum mismatch"), std::string::npos) << offset;
  }
  std::string bad_header = good;
  bad_header[offsetof(FileHeader, seed)] ^= 1;  // informative field: still covered
  EXPECT_NE(LoadError(bad_header).find("checksum"), std::string::npos);
}

TEST(VocabularyFileTest, TruncationIsReported) {
  const std::string good = SmallOrbFile();
  EXPECT_NE(LoadError(good.substr(0, good.size() - 1)).find("truncated"), std::string::npos);
  EXPECT_NE(LoadError(good.substr(0, 300)).find("truncated"), std::string::npos);
  EXPECT_NE(LoadError(good.substr(0, 64)).find("truncated"), std::string::npos);
  EXPECT_NE(LoadError("").find("truncated"), std::string::npos);
  EXPECT_NE(LoadError(good + "xx").find("trailing bytes"), std::string::npos);
}

TEST(VocabularyFileTest, BadMagicAndVersionAreReported) {
  std::string bad = SmallOrbFile();
  bad[0] = 'X';
  EXPECT_NE(LoadError(bad).find("bad magic"), std::string::npos);
  EXPECT_NE(LoadError(std::string(200, '1')).find("ORBvoc.txt"), std::string::npos);
  std::string future = SmallOrbFile();
  FileHeader h;
  std::memcpy(&h, future.data(), sizeof(h));
  h.version = 7;
  std::memcpy(future.data(), &h, sizeof(h));
  EXPECT_NE(LoadError(future).find("unsupported version 7"), std::string::npos);
}

TEST(VocabularyFileTest, MissingFileIsAFileError) {
  EXPECT_THROW(Vocabulary::Load("/nonexistent/dir/orb.dfvoc", DescriptorType::kOrb), FileError);
}

TEST(VocabularyFileTest, TypeMismatchIsAModelErrorNamingBothTypes) {
  TempDir dir;
  const std::string path = dir.File("orb.dfvoc");
  testing::WriteTextFile(path, SmallOrbFile());
  try {
    Vocabulary::Load(path, DescriptorType::kTFeat);
    FAIL() << "no ModelError";
  } catch (const ModelError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("'orb'"), std::string::npos) << message;
    EXPECT_NE(message.find("'tfeat'"), std::string::npos) << message;
  }
}

TEST(VocabularyFileTest, StructuralCorruptionWithValidChecksumIsCaught) {
  const std::string good = SmallOrbFile();
  const FileLayout layout = ComputeLayout(13, 9, 32);
  auto with_node = [&](int index, auto edit) {
    std::string bytes = good;
    NodeRecord node;
    std::memcpy(&node, bytes.data() + layout.nodes_offset + index * sizeof(NodeRecord),
                sizeof(node));
    edit(&node);
    std::memcpy(bytes.data() + layout.nodes_offset + index * sizeof(NodeRecord), &node,
                sizeof(node));
    ResealChecksum(&bytes);
    return LoadError(bytes);
  };
  EXPECT_NE(with_node(1, [](NodeRecord* n) { n->first_child = 100; }).find("corrupt tree"),
            std::string::npos);
  EXPECT_NE(with_node(0, [](NodeRecord* n) { n->num_children = 4; }).find("corrupt tree"),
            std::string::npos);
  EXPECT_NE(with_node(5, [](NodeRecord* n) { n->word = 3; }).find("corrupt tree"),
            std::string::npos);
  EXPECT_NE(with_node(2, [](NodeRecord* n) { n->depth = 5; }).find("corrupt tree"),
            std::string::npos);
  std::string bad_weight = good;
  const float nan = std::nanf("");
  std::memcpy(bad_weight.data() + layout.weights_offset, &nan, sizeof(nan));
  ResealChecksum(&bad_weight);
  EXPECT_NE(LoadError(bad_weight).find("word weight"), std::string::npos);
  std::string bad_count = good;
  FileHeader h;
  std::memcpy(&h, bad_count.data(), sizeof(h));
  h.word_count = 10;
  std::memcpy(bad_count.data(), &h, sizeof(h));
  ResealChecksum(&bad_count);
  EXPECT_NE(LoadError(bad_count).find("sizes inconsistent"), std::string::npos);
}

// Full-size trees (10^5 binary words, 10^4 float words) load well under 0.3 s: one read,
// checksum and structure checks, no parsing.
TEST(VocabularyFileTest, FullSizeTreesLoadQuickly) {
  TempDir dir;
  {
    const auto tree =
        VocabularyTree<BinaryDescriptor256>::FromContent(FullTree<BinaryDescriptor256>(10, 5, 2));
    const std::string path = dir.File("orb.dfvoc");
    WriteFileAtomically(path, ImageBytes(tree));
    Timer timer;
    const auto v = Vocabulary::Load(path, DescriptorType::kOrb);
    const double seconds = timer.ElapsedSeconds();
    EXPECT_EQ(v->size(), 100000u);
    EXPECT_LT(seconds, 0.3);
    RecordProperty("orb_load_ms", std::to_string(seconds * 1e3));
  }
  {
    const auto tree =
        VocabularyTree<FloatDescriptor128>::FromContent(FullTree<FloatDescriptor128>(10, 4, 3));
    const std::string path = dir.File("tfeat.dfvoc");
    WriteFileAtomically(path, ImageBytes(tree));
    Timer timer;
    const auto v = Vocabulary::Load(path, DescriptorType::kTFeat);
    const double seconds = timer.ElapsedSeconds();
    EXPECT_EQ(v->size(), 10000u);
    EXPECT_LT(seconds, 0.3);
    RecordProperty("tfeat_load_ms", std::to_string(seconds * 1e3));
  }
}

}  // namespace
}  // namespace dfslam::vocabulary_internal

namespace dfslam {
namespace {

// The committed vocabularies (Vocabulary/*.dfvoc) load, pass every check, and load in < 0.3 s.
TEST(ShippedVocabularyTest, LoadsQuicklyWithTheRightType) {
  int found = 0;
  for (const auto& [name, type] :
       {std::pair<const char*, DescriptorType>{"orb", DescriptorType::kOrb},
        {"tfeat", DescriptorType::kTFeat}}) {
    const std::string path = testing::SourceDir() + "/Vocabulary/" + name + ".dfvoc";
    if (!std::filesystem::exists(path)) continue;
    ++found;
    Timer timer;
    const auto vocabulary = Vocabulary::Load(path, type);
    const double seconds = timer.ElapsedSeconds();
    EXPECT_LT(seconds, 0.3) << path;
    EXPECT_GT(vocabulary->size(), 1000u) << path;
    RecordProperty(std::string(name) + "_load_ms", std::to_string(seconds * 1e3));
  }
  if (found == 0) GTEST_SKIP() << "no Vocabulary/*.dfvoc in this checkout";
}

}  // namespace
}  // namespace dfslam

namespace dfslam::vocabulary_internal {
namespace {

// Version 2 (issue 20): an onnx vocabulary records its type and model; the model check names
// both files; a version 1 file (no model recorded) still loads and passes any model; type 2 in a
// version 1 file is refused.
TEST(VocabularyFileTest, OnnxTypeModelHashAndVersionOne) {
  TreeContent<FloatDescriptor128> content = FullTree<FloatDescriptor128>(3, 2, 4);
  content.descriptor_type = static_cast<uint32_t>(DescriptorType::kOnnx);
  content.model_hash = 0xABCDEF;
  content.model_dims = 64;
  const std::string onnx = ImageBytes(VocabularyTree<FloatDescriptor128>::FromContent(content));
  TempDir dir;
  const std::string path = dir.File("onnx.dfvoc");
  testing::WriteTextFile(path, onnx);
  const auto vocabulary = Vocabulary::Load(path, DescriptorType::kOnnx);
  EXPECT_EQ(vocabulary->descriptor_type(), DescriptorType::kOnnx);
  EXPECT_EQ(vocabulary->model_hash(), 0xABCDEFu);
  EXPECT_EQ(vocabulary->model_dims(), 64);
  EXPECT_THROW(Vocabulary::Load(path, DescriptorType::kTFeat), ModelError);
  CheckVocabularyModel(*vocabulary, path, 0xABCDEF, "models/a.onnx");  // same model: passes
  try {
    CheckVocabularyModel(*vocabulary, path, 0x123, "models/b.onnx");
    ADD_FAILURE() << "a vocabulary of another model passed";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("models/b.onnx"), std::string::npos) << e.what();
  }

  // Version 1: a TFeat file without model fields loads and passes any model.
  std::string v1 = ImageBytes(
      VocabularyTree<FloatDescriptor128>::FromContent(FullTree<FloatDescriptor128>(3, 2, 5)));
  FileHeader h;
  std::memcpy(&h, v1.data(), sizeof(h));
  h.version = 1;
  std::memcpy(v1.data(), &h, sizeof(h));
  ResealChecksum(&v1);
  EXPECT_EQ(LoadError(v1, DescriptorType::kTFeat), "");
  const std::string old_path = dir.File("v1.dfvoc");
  testing::WriteTextFile(old_path, v1);
  const auto old = Vocabulary::Load(old_path, DescriptorType::kTFeat);
  EXPECT_EQ(old->model_hash(), 0u);
  CheckVocabularyModel(*old, old_path, 0x123, "models/b.onnx");

  std::string v1_onnx = onnx;
  std::memcpy(&h, v1_onnx.data(), sizeof(h));
  h.version = 1;
  std::memcpy(v1_onnx.data(), &h, sizeof(h));
  ResealChecksum(&v1_onnx);
  EXPECT_NE(LoadError(v1_onnx, DescriptorType::kOnnx).find("unknown descriptor type 2"),
            std::string::npos);
}

}  // namespace
}  // namespace dfslam::vocabulary_internal
