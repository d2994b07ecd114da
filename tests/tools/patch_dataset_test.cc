// The .dfpatch reader (tools/make_patches/patch_dataset.cc): a round trip, and hostile headers
// found by the fuzz target (fuzz/patch_dataset_fuzzer.cc) refused before any allocation.
#include "make_patches/patch_dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>

#include "dfslam/util/error.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using ::testing::HasSubstr;

PatchDataset TwoPoints() {
  PatchDataset d;
  d.patches.assign(4 * 1024, 0);
  for (size_t i = 0; i < d.patches.size(); ++i) d.patches[i] = static_cast<uint8_t>(i % 251);
  for (int i = 0; i < 4; ++i) {
    PatchRecord r;
    r.point_id = i / 2;
    r.view_id = static_cast<int16_t>(i % 2);
    r.x = 3.5f + i;
    r.y = -1.0f;
    r.angle = 90.0f;
    d.records.push_back(r);
  }
  d.sources = {"a.png"};
  d.num_points = 2;
  d.num_scenes = 1;
  return d;
}

std::string Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// The FileError message of reading `bytes`, or "(accepted)".
std::string RefusalOf(const testing::TempDir& dir, const std::string& bytes) {
  const std::string path = dir.File("bad.dfpatch");
  WriteBytes(path, bytes);
  try {
    ReadPatchDataset(path);
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
    return e.what();
  }
  return "(accepted)";
}

TEST(PatchDataset, RoundTrip) {
  testing::TempDir dir;
  const std::string path = dir.File("ok.dfpatch");
  WritePatchDataset(TwoPoints(), path);
  const PatchDataset d = ReadPatchDataset(path);
  ASSERT_EQ(d.num_patches(), 4);
  EXPECT_EQ(d.patches, TwoPoints().patches);
  EXPECT_EQ(d.records[3].point_id, 1);
  EXPECT_EQ(d.records[3].view_id, 1);
  EXPECT_FLOAT_EQ(d.records[2].x, 5.5f);
  EXPECT_EQ(d.sources, std::vector<std::string>{"a.png"});
}

// Fuzz finding: num_patches up to 2^32 (the old limit) made the reader allocate up to 4 TiB
// before reading any of them (std::bad_alloc, or the process killed). Counts the file cannot
// hold are now a FileError naming the field.
TEST(PatchDataset, CountsLargerThanTheFileAreRefusedBeforeAllocating) {
  testing::TempDir dir;
  const std::string path = dir.File("ok.dfpatch");
  WritePatchDataset(TwoPoints(), path);
  const std::string good = Bytes(path);
  // 335544324: the fuzz reproducer (fuzz/regressions/patch_dataset/), 343 GB of patches.
  for (const uint64_t n :
       {uint64_t{335544324}, uint64_t{1} << 32, uint64_t{1} << 20, uint64_t{5}}) {
    std::string bytes = good;
    std::memcpy(&bytes[16], &n, 8);
    EXPECT_THAT(RefusalOf(dir, bytes), HasSubstr("num_patches")) << n;
  }
  std::string sources = good;
  const uint32_t many = 0xFFFFFFFFu;
  std::memcpy(&sources[32], &many, 4);
  EXPECT_THAT(RefusalOf(dir, sources), HasSubstr("num_sources"));
}

TEST(PatchDataset, TruncatedFilesAreRefused) {
  testing::TempDir dir;
  const std::string path = dir.File("ok.dfpatch");
  WritePatchDataset(TwoPoints(), path);
  const std::string good = Bytes(path);
  for (size_t size : {size_t{0}, size_t{10}, size_t{64}, size_t{2000}, good.size() - 1}) {
    EXPECT_NE(RefusalOf(dir, good.substr(0, size)), "(accepted)") << size;
  }
}

}  // namespace
}  // namespace dfslam
