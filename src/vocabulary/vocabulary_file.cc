#include "vocabulary/vocabulary_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/types.h"
#include "vocabulary/descriptor_traits.h"

namespace dfslam::vocabulary_internal {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the .dfvoc format is little-endian and read in place");

constexpr size_t kChecksumOffset = offsetof(FileHeader, checksum);

size_t AlignUp(size_t value) {
  return (value + kSectionAlignment - 1) / kSectionAlignment * kSectionAlignment;
}

[[noreturn]] void Fail(const std::string& path, const std::string& field,
                       const std::string& problem) {
  throw FileError(DescribeProblem(path, field, problem));
}

std::string Hex(uint64_t value) {
  std::ostringstream out;
  out << "0x" << std::hex << value;
  return out.str();
}

// File descriptor closed on scope exit.
class ScopedFd {
 public:
  explicit ScopedFd(int fd) : fd_(fd) {}
  ~ScopedFd() {
    if (fd_ >= 0) ::close(fd_);
  }
  ScopedFd(const ScopedFd&) = delete;
  ScopedFd& operator=(const ScopedFd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

void CheckDescriptorFields(const FileHeader& h, const std::string& path) {
  const uint32_t max_type = h.version >= 2 ? 2 : 1;
  if (h.descriptor_type > max_type) {
    Fail(path, "header.descriptor_type",
         "unknown descriptor type " + std::to_string(h.descriptor_type) +
             (max_type == 2 ? " (0 = orb, 1 = tfeat, 2 = onnx)" : " (0 = orb, 1 = tfeat)"));
  }
  const bool orb = h.descriptor_type == static_cast<uint32_t>(DescriptorType::kOrb);
  const uint32_t element =
      orb ? BinaryDescriptor256::kElementCode : FloatDescriptor128::kElementCode;
  const uint32_t length = orb ? BinaryDescriptor256::kLength : FloatDescriptor128::kLength;
  const uint32_t bytes = orb ? BinaryDescriptor256::kBytes : FloatDescriptor128::kBytes;
  if (h.element_type != element || h.descriptor_length != length || h.descriptor_bytes != bytes) {
    Fail(path, "header.descriptor_length",
         std::string("descriptor shape does not match type '") +
             DescriptorTypeName(static_cast<DescriptorType>(h.descriptor_type)) + "': element " +
             std::to_string(h.element_type) + ", " + std::to_string(h.descriptor_length) +
             " elements, " + std::to_string(h.descriptor_bytes) + " bytes (expected element " +
             std::to_string(element) + ", " + std::to_string(length) + " elements, " +
             std::to_string(bytes) + " bytes)");
  }
}

void CheckTreeFields(const FileHeader& h, const std::string& path) {
  if (h.branching < 2 || h.branching > 255) {
    Fail(path, "header.branching", "k = " + std::to_string(h.branching) + " outside 2..255");
  }
  if (h.depth < 1 || h.depth > 10) {
    Fail(path, "header.depth", "L = " + std::to_string(h.depth) + " outside 1..10");
  }
  if (h.node_count < 2 || h.word_count < 1 || h.word_count >= h.node_count) {
    Fail(path, "header.node_count",
         "inconsistent counts: " + std::to_string(h.node_count) + " nodes, " +
             std::to_string(h.word_count) + " words");
  }
  if (h.weighting != kWeightingTfIdf || h.scoring != kScoringL1) {
    Fail(path, "header.weighting",
         "unsupported weighting " + std::to_string(h.weighting) + " / scoring " +
             std::to_string(h.scoring) + " (this build knows TF-IDF = 0 / L1 = 0)");
  }
}

}  // namespace

FileLayout ComputeLayout(uint32_t node_count, uint32_t word_count, size_t descriptor_bytes) {
  FileLayout layout;
  layout.nodes_offset = AlignUp(sizeof(FileHeader));
  layout.centres_offset = AlignUp(layout.nodes_offset + size_t{node_count} * sizeof(NodeRecord));
  layout.weights_offset = AlignUp(layout.centres_offset + size_t{node_count} * descriptor_bytes);
  layout.word_nodes_offset = AlignUp(layout.weights_offset + size_t{word_count} * sizeof(float));
  layout.total_bytes = layout.word_nodes_offset + size_t{word_count} * sizeof(uint32_t);
  return layout;
}

AlignedBuffer::AlignedBuffer(size_t size, Init init) : size_(size) {
  constexpr size_t kHugePage = size_t{2} << 20;
  const size_t alignment = size >= kHugePage ? kHugePage : kSectionAlignment;
  const size_t allocated = std::max(alignment, (size + alignment - 1) / alignment * alignment);
  data_.reset(static_cast<uint8_t*>(std::aligned_alloc(alignment, allocated)));
  if (!data_) throw std::bad_alloc();
  if (alignment == kHugePage) ::madvise(data_.get(), allocated, MADV_HUGEPAGE);  // a hint only
  if (init == Init::kZero) {
    std::memset(data_.get(), 0, allocated);
  } else {
    std::memset(data_.get() + size, 0, allocated - size);  // the padding only
  }
}

AlignedBuffer ReadFileBulk(const std::string& path) {
  ScopedFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) Fail(path, "", std::string("cannot open vocabulary: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode)) {
    Fail(path, "", "vocabulary is not a regular file");
  }
  AlignedBuffer buffer(static_cast<size_t>(st.st_size), AlignedBuffer::Init::kUninitialized);
  size_t done = 0;
  while (done < buffer.size()) {  // one read(2) in practice; loops only on short reads
    const ssize_t got = ::read(fd.get(), buffer.data() + done, buffer.size() - done);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) Fail(path, "", std::string("read error: ") + std::strerror(errno));
    if (got == 0) Fail(path, "", "file shrank while being read");
    done += static_cast<size_t>(got);
  }
  return buffer;
}

uint64_t Fnv1a64(const uint8_t* data, size_t size, uint64_t state) {
  for (size_t i = 0; i < size; ++i) {
    state ^= data[i];
    state *= 0x100000001B3ull;
  }
  return state;
}

uint64_t ImageChecksum(const uint8_t* data, size_t size) {
  constexpr uint64_t kOffsetBasis = 0xCBF29CE484222325ull;
  constexpr uint8_t kZeros[8] = {};
  uint64_t state = Fnv1a64(data, kChecksumOffset, kOffsetBasis);
  state = Fnv1a64(kZeros, sizeof(kZeros), state);
  return Fnv1a64(data + kChecksumOffset + 8, size - kChecksumOffset - 8, state);
}

FileHeader ValidateImage(const AlignedBuffer& image, const std::string& path, FileLayout* layout) {
  if (image.size() < sizeof(FileHeader)) {
    Fail(path, "header",
         "truncated: " + std::to_string(image.size()) + " bytes, shorter than the 128-byte header");
  }
  FileHeader h;
  std::memcpy(&h, image.data(), sizeof(h));
  if (std::memcmp(h.magic, kMagic, sizeof(kMagic)) != 0) {
    const bool text = image.data()[0] >= '0' && image.data()[0] <= '9';
    Fail(path, "header.magic",
         std::string("not a dfslam vocabulary (bad magic)") +
             (text ? "; DBoW2 text vocabularies such as ORBvoc.txt are not supported" : ""));
  }
  if (h.version < kOldestFormatVersion || h.version > kFormatVersion) {
    Fail(path, "header.version",
         "unsupported version " + std::to_string(h.version) + " (this build reads versions " +
             std::to_string(kOldestFormatVersion) + " to " + std::to_string(kFormatVersion) + ")");
  }
  if (h.header_bytes != sizeof(FileHeader)) {
    Fail(path, "header.header_bytes", "is " + std::to_string(h.header_bytes) + ", expected 128");
  }
  if (h.file_bytes != image.size()) {
    Fail(path, "header.file_bytes",
         (image.size() < h.file_bytes ? "truncated: " : "trailing bytes: ") +
             std::to_string(image.size()) + " bytes on disk, the header says " +
             std::to_string(h.file_bytes));
  }
  const uint64_t computed = ImageChecksum(image.data(), image.size());
  if (computed != h.checksum) {
    Fail(path, "header.checksum",
         "checksum mismatch (corrupt file): stored " + Hex(h.checksum) + ", computed " +
             Hex(computed));
  }
  CheckDescriptorFields(h, path);
  CheckTreeFields(h, path);
  *layout = ComputeLayout(h.node_count, h.word_count, h.descriptor_bytes);
  if (layout->total_bytes != h.file_bytes) {
    Fail(path, "header.node_count",
         "sizes inconsistent: " + std::to_string(h.node_count) + " nodes and " +
             std::to_string(h.word_count) + " words need " + std::to_string(layout->total_bytes) +
             " bytes, the file has " + std::to_string(h.file_bytes));
  }
  return h;
}

}  // namespace dfslam::vocabulary_internal
