// The .dfvoc file image (docs/vocabulary.md, "File format"): a 128-byte header followed by four
// 64-byte aligned sections (nodes, centres, word weights, word nodes). The same image is the
// in-memory representation of a loaded or trained tree: a file is read with one bulk read into
// an aligned buffer and used in place. Little-endian only. Private to src/vocabulary/.
#ifndef DFSLAM_SRC_VOCABULARY_VOCABULARY_FILE_H_
#define DFSLAM_SRC_VOCABULARY_VOCABULARY_FILE_H_

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

namespace dfslam::vocabulary_internal {

constexpr char kMagic[8] = {'D', 'F', 'S', 'L', 'V', 'O', 'C', '\x1a'};
// Version 2 (issue 20): descriptor type 2 (onnx) and the model identity fields; version 1 files
// (zeros there: no model recorded) are still read.
constexpr uint32_t kFormatVersion = 2;
constexpr uint32_t kOldestFormatVersion = 1;
constexpr size_t kSectionAlignment = 64;
constexpr uint32_t kNoWord = 0xFFFFFFFFu;    // NodeRecord::word of an inner node
constexpr uint32_t kNoParent = 0xFFFFFFFFu;  // NodeRecord::parent of the root
constexpr uint32_t kWeightingTfIdf = 0;
constexpr uint32_t kScoringL1 = 0;

struct FileHeader {
  char magic[8];                  // kMagic
  uint32_t version;               // kFormatVersion
  uint32_t header_bytes;          // sizeof(FileHeader) = 128
  uint32_t descriptor_type;       // DescriptorType: 0 = orb, 1 = tfeat, 2 = onnx (version 2)
  uint32_t element_type;          // kElementUint8 / kElementFloat32
  uint32_t descriptor_length;     // elements per descriptor (32 / 128)
  uint32_t descriptor_bytes;      // bytes per descriptor (32 / 512)
  uint32_t branching;             // k
  uint32_t depth;                 // L
  uint32_t node_count;            // nodes including the root
  uint32_t word_count;            // leaves
  uint32_t weighting;             // kWeightingTfIdf
  uint32_t scoring;               // kScoringL1
  uint32_t model_dims;            // outputs of the model (float types; 0 = not recorded)
  uint32_t reserved1;             // 0
  uint64_t training_descriptors;  // descriptors clustered (informative)
  uint64_t training_images;       // images (documents) of the IDF (informative)
  uint64_t seed;                  // training seed (informative)
  uint64_t file_bytes;            // size of the whole file
  uint64_t checksum;              // FNV-1a 64 of the whole file with this field set to 0
  uint64_t model_hash;            // FNV-1a 64 of the ONNX file's bytes (0 = not recorded)
  uint8_t reserved[16];           // 0
};
static_assert(sizeof(FileHeader) == 128, "the header is 128 bytes on disk");

// One tree node. Children of a node are contiguous and come after it (breadth-first order).
struct NodeRecord {
  uint32_t first_child;   // id of the first child (0 for a leaf)
  uint32_t word;          // word id of a leaf, kNoWord for an inner node
  uint32_t parent;        // kNoParent for the root
  uint16_t num_children;  // 0 for a leaf
  uint16_t depth;         // 0 for the root
};
static_assert(sizeof(NodeRecord) == 16, "a node record is 16 bytes on disk");

struct FileLayout {
  size_t nodes_offset = 0;       // node_count NodeRecords
  size_t centres_offset = 0;     // node_count descriptors (the root's is all zero)
  size_t weights_offset = 0;     // word_count float32 IDF weights
  size_t word_nodes_offset = 0;  // word_count uint32 node ids
  size_t total_bytes = 0;
};
FileLayout ComputeLayout(uint32_t node_count, uint32_t word_count, size_t descriptor_bytes);

// 64-byte aligned bytes (2 MiB aligned, on transparent huge pages where the kernel allows, for
// large buffers: page faults dominate the load time of a multi-megabyte file otherwise).
class AlignedBuffer {
 public:
  enum class Init { kZero, kUninitialized };
  AlignedBuffer() = default;
  explicit AlignedBuffer(size_t size, Init init = Init::kZero);
  uint8_t* data() { return data_.get(); }
  const uint8_t* data() const { return data_.get(); }
  size_t size() const { return size_; }

 private:
  struct Free {
    void operator()(uint8_t* p) const { std::free(p); }
  };
  std::unique_ptr<uint8_t, Free> data_;
  size_t size_ = 0;
};

// Whole file in one read. Throws FileError naming the file.
AlignedBuffer ReadFileBulk(const std::string& path);

uint64_t Fnv1a64(const uint8_t* data, size_t size, uint64_t state);
// Checksum of a file image: FNV-1a 64 over all bytes with the header's checksum field as zeros.
uint64_t ImageChecksum(const uint8_t* data, size_t size);

// Checks magic, version, header fields, sizes and checksum of an image read from `path`, and
// returns the header and layout. Throws FileError naming the file and what is wrong. The tree
// structure is checked by the tree itself (VocabularyTree::FromImage).
FileHeader ValidateImage(const AlignedBuffer& image, const std::string& path, FileLayout* layout);

}  // namespace dfslam::vocabulary_internal

#endif  // DFSLAM_SRC_VOCABULARY_VOCABULARY_FILE_H_
