// Private to map_io.cc: little-endian byte coding with bounds checks, and FNV-1a 64.
//
// The writer appends plain values (memcpy of their bytes; the supported hosts are
// little-endian, as the static_assert in map_io.cc checks). The reader never reads past the end:
// every read and every count is checked against the bytes that remain and a failure is a
// FileError "<file>: <what>: ..." naming the offset, so a truncated or corrupt file can never
// crash the loader or make it allocate more than the file could hold.
#ifndef DFSLAM_SRC_MAP_MAP_IO_BYTES_H_
#define DFSLAM_SRC_MAP_MAP_IO_BYTES_H_

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "dfslam/util/error.h"

namespace dfslam::map_io_internal {

constexpr uint64_t kFnvOffsetBasis = 14695981039346656037ull;
constexpr uint64_t kFnvPrime = 1099511628211ull;

inline uint64_t Fnv1a64(const char* data, size_t size, uint64_t state = kFnvOffsetBasis) {
  for (size_t i = 0; i < size; ++i) {
    state ^= static_cast<uint8_t>(data[i]);
    state *= kFnvPrime;
  }
  return state;
}

class ByteWriter {
 public:
  template <class T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>, "plain values only");
    const size_t at = bytes_.size();
    bytes_.resize(at + sizeof(T));
    std::memcpy(&bytes_[at], &value, sizeof(T));
  }
  void PutBytes(const void* data, size_t size) {
    bytes_.append(static_cast<const char*>(data), size);
  }
  // Overwrites a value written earlier at `offset` (e.g. the file size).
  template <class T>
  void PutAt(size_t offset, const T& value) {
    std::memcpy(&bytes_[offset], &value, sizeof(T));
  }
  size_t size() const { return bytes_.size(); }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

class ByteReader {
 public:
  ByteReader(const std::string& file, const char* data, size_t size)
      : file_(file), data_(data), size_(size) {}

  template <class T>
  T Get(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>, "plain values only");
    Require(sizeof(T), what);
    T value;
    std::memcpy(&value, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  void GetBytes(void* out, size_t size, const char* what) {
    Require(size, what);
    if (size > 0) std::memcpy(out, data_ + pos_, size);
    pos_ += size;
  }
  // A count of elements that take at least `min_element_bytes` each in the rest of the file:
  // larger counts cannot be right (and would make huge allocations), so they are a FileError.
  uint64_t GetCount(const char* what, size_t min_element_bytes) {
    const uint64_t n = Get<uint64_t>(what);
    if (min_element_bytes > 0 && n > remaining() / min_element_bytes) {
      Fail(what, "count " + std::to_string(n) + " does not fit in the " +
                     std::to_string(remaining()) + " bytes left (file truncated or corrupt)");
    }
    return n;
  }
  size_t pos() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  const std::string& file() const { return file_; }

  [[noreturn]] void Fail(const std::string& what, const std::string& problem) const {
    throw FileError(
        DescribeProblem(file_, what, problem + " (at byte " + std::to_string(pos_) + ")"));
  }

 private:
  void Require(size_t size, const char* what) const {
    if (size > remaining()) {
      Fail(what, "needs " + std::to_string(size) + " bytes, only " + std::to_string(remaining()) +
                     " left (file truncated)");
    }
  }

  const std::string file_;
  const char* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace dfslam::map_io_internal

#endif  // DFSLAM_SRC_MAP_MAP_IO_BYTES_H_
