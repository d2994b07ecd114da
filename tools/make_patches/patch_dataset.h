// The TFeat training-patch file (".dfpatch"), written by dfslam_make_patches and read by
// scripts/train_tfeat.py and dfslam_check_tfeat. Format (all integers little-endian), also in
// docs/training.md:
//
//   offset  size         field
//   0       8            magic "DFPATCH1"
//   8       4  uint32    version (= 1)
//   12      4  uint32    patch_size (= 32)
//   16      8  uint64    num_patches  N
//   24      8  uint64    num_points   P (point ids are 0 .. P-1)
//   32      4  uint32    num_sources  S
//   36      4  uint32    num_scenes   C (scene ids are 0 .. C-1)
//   40      24           reserved (zero)
//   64      N*1024 uint8 patches, row-major 32x32, as cut by dfslam::CutPatches (not normalised)
//           N int32      point_id   (the 3D point: patches with equal ids are re-observations)
//           N int32      source_id  (index into the source table below)
//           N int32      scene_id   (one reference view and its warped views)
//           N int16      view_id    (0 = the reference view of its scene)
//           N int16      octave     (pyramid level the patch was cut from)
//           N*3 float32  x, y, angle: keypoint in level-0 pixels of its view, degrees
//           S times: uint32 byte length + UTF-8 name of the source (image file or sequence)
//
// Patches are sorted by point id, and every point has at least two patches (two views).
#ifndef DFSLAM_TOOLS_MAKE_PATCHES_PATCH_DATASET_H_
#define DFSLAM_TOOLS_MAKE_PATCHES_PATCH_DATASET_H_

#include <cstdint>
#include <string>
#include <vector>

namespace dfslam {

constexpr char kPatchFileMagic[9] = "DFPATCH1";
constexpr uint32_t kPatchFileVersion = 1;
constexpr int kPatchFileHeaderBytes = 64;

// One cut patch and where it came from.
struct PatchRecord {
  int32_t point_id = 0;
  int32_t source_id = 0;
  int32_t scene_id = 0;
  int16_t view_id = 0;
  int16_t octave = 0;
  float x = 0.0f;
  float y = 0.0f;
  float angle = 0.0f;
};

// Column-wise storage of a whole file.
struct PatchDataset {
  std::vector<uint8_t> patches;  // num_patches() * 1024
  std::vector<PatchRecord> records;
  std::vector<std::string> sources;
  int64_t num_points = 0;
  int32_t num_scenes = 0;

  int64_t num_patches() const { return static_cast<int64_t>(records.size()); }
};

// Writes `dataset` (records sorted by point id, patches in the same order) to `path`
// atomically. Throws FileError if it cannot write, InvalidArgument if the dataset is
// inconsistent (sizes, unsorted ids).
void WritePatchDataset(const PatchDataset& dataset, const std::string& path);

// Reads a file written by WritePatchDataset. Throws FileError naming the file and the field for
// a missing, truncated or malformed file.
PatchDataset ReadPatchDataset(const std::string& path);

}  // namespace dfslam

#endif  // DFSLAM_TOOLS_MAKE_PATCHES_PATCH_DATASET_H_
