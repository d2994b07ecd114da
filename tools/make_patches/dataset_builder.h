// Builds the TFeat training and validation patch files from source photographs and/or
// HPatches-layout sequences (docs/training.md): sources -> scenes -> views -> mined points.
// The split into training and validation is by SOURCE (a photograph or a sequence), never by
// patch, so validation points come from images the training never saw.
#ifndef DFSLAM_TOOLS_MAKE_PATCHES_DATASET_BUILDER_H_
#define DFSLAM_TOOLS_MAKE_PATCHES_DATASET_BUILDER_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "make_patches/patch_dataset.h"
#include "make_patches/scene_patches.h"
#include "make_patches/view_synthesis.h"

namespace dfslam {

struct PatchSource {
  std::string name;          // file stem, or the sequence folder's name
  std::string path;          // image file, or sequence folder (1.ppm .. 6.ppm, H_1_2 .. H_1_6)
  bool is_sequence = false;  // HPatches layout
};

// Image files (png, jpg, jpeg, ppm, pgm, bmp, tif, tiff, webp) directly in each of
// `image_dirs`, and HPatches sequences: each of `sequence_dirs` is either a sequence itself or
// a folder of sequences. Sorted by path; throws FileError for a missing folder, DatasetError
// when a name appears twice or nothing is found.
std::vector<PatchSource> ListPatchSources(const std::vector<std::string>& image_dirs,
                                          const std::vector<std::string>& sequence_dirs);

struct DatasetBuildOptions {
  ViewSynthesisOptions views;
  PatchMiningOptions mining;
  int scenes_per_image = 8;           // random scenes (crops + views) per photograph
  bool sequence_photometric = false;  // also apply photometric changes to HPatches images
  double val_fraction = 0.1;          // share of sources held out for validation
  std::vector<std::string> val_sources;  // explicit held-out source names (overrides fraction)
  uint64_t seed = 1;                  // everything is deterministic from it
  int threads = 1;                    // worker threads over scenes (results do not depend on it)
  std::string dump_dir;               // if set: write the views of the first dump_scenes scenes
  int dump_scenes = 0;
  bool Check(std::string* why) const;
};

struct SourceSummary {
  std::string name;
  bool validation = false;
  int scenes = 0;
  int points = 0;
  int patches = 0;
};

struct BuiltDatasets {
  PatchDataset train;
  PatchDataset val;  // empty when no source is held out
  std::vector<SourceSummary> sources;
};

// Called after every scene: (scenes done, scenes total, a one-line description of the scene).
using BuildProgress = std::function<void(int, int, const std::string&)>;

// Throws FileError / DatasetError for unreadable images or malformed sequences, SettingsError
// for invalid options or unknown val_sources.
BuiltDatasets BuildPatchDatasets(const std::vector<PatchSource>& sources,
                                 const DatasetBuildOptions& options,
                                 const BuildProgress& progress = nullptr);

}  // namespace dfslam

#endif  // DFSLAM_TOOLS_MAKE_PATCHES_DATASET_BUILDER_H_
