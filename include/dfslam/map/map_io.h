// Map persistence: the whole map (keyframes with their image features, map points, observations,
// covisibility weights, spanning tree, loop edges, id counters, origins) in one versioned binary
// file with a checksum (format: docs/map_format.md).
//
//   MapFileContext context{DescriptorType::kOrb, SensorType::kRgbd, camera, vocabulary.get()};
//   SaveMapFile(map, context, "room.dfmap", /*overwrite=*/false);
//   ...
//   Map map;                           // empty
//   KeyFrameDatabase database(vocabulary->size());
//   MapFileSummary s = LoadMapFile("room.dfmap", context, &map, &database);
//
// Saving writes only live keyframes and points (those in the map and not bad), atomically
// (temporary file, then rename) and never over an existing file unless `overwrite`.
// Loading reads the file in one bulk read, validates every count and size against the bytes
// that remain and the checksum before building anything, then restores ids, links and counters
// exactly (round trip: the loaded map equals the saved one field by field) and rebuilds the
// keyframe database from the vocabulary (KeyFrame::ComputeBow + KeyFrameDatabase::Add).
//
// Errors: a missing, truncated or corrupt file is a FileError naming the file and what is wrong;
// a file made with another descriptor type or another vocabulary is a ModelError, with another
// camera or sensor a SettingsError, each naming the file, the field and both values.
//
// Thread safety: SaveMapFile reads the map through its thread-safe accessors, but the caller
// should keep the map from changing meanwhile (stop or pause local mapping and loop closing and
// hold Map::update_mutex()), or the file may mix states. LoadMapFile fills a map nobody else
// uses yet.
#ifndef DFSLAM_MAP_MAP_IO_H_
#define DFSLAM_MAP_MAP_IO_H_

#include <cstdint>
#include <string>

#include "dfslam/geometry/camera.h"
#include "dfslam/map/map.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam {

// File identification: magic "DFSLAMAP" and the format version this code writes and reads.
constexpr char kMapFileMagic[9] = "DFSLAMAP";
constexpr uint32_t kMapFileVersion = 3;
// Oldest version read: 1 (no multi-map section: one map, id 0). Version 2 has no model section
// (the model is not checked on load).
constexpr uint32_t kOldestMapFileVersion = 1;

// What a map file must agree with: the run that saves it / the run that loads it.
struct MapFileContext {
  DescriptorType descriptor = DescriptorType::kOrb;  // descriptors of every keyframe
  SensorType sensor = SensorType::kMonocular;        // sensor of the run
  // Camera of the run. On load, intrinsics, distortion, bf and depth_map_factor must match;
  // width / height too unless the loading camera leaves them 0 (size taken from the images).
  Camera camera;
  const Vocabulary* vocabulary = nullptr;  // required; identified by size, k, L and a hash
  // The descriptor model of the run (version 3): FNV-1a 64 of the ONNX file's bytes
  // (ModelFileHash) and its path, for messages; 0 and "" for ORB. On load a map that records
  // another model hash is a ModelError naming the map, both model files and both hashes.
  uint64_t model_hash = 0;
  std::string model_path;
};

// Identity of a vocabulary as the file stores it.
struct VocabularyIdentity {
  uint64_t words = 0;
  uint64_t nodes = 0;
  int32_t branching = 0;
  int32_t depth = 0;
  uint64_t hash = 0;  // 64-bit FNV-1a of Vocabulary::Serialize()
};
VocabularyIdentity IdentifyVocabulary(const Vocabulary& vocabulary);

// What a load restored (also what a save wrote).
struct MapFileSummary {
  size_t num_keyframes = 0;
  size_t num_map_points = 0;
  size_t num_observations = 0;
  KeyFrameId next_keyframe_id = 0;
  MapPointId next_point_id = 0;
  size_t bytes = 0;  // file size
  Camera camera;     // the camera of the run that saved the file (header)
};

// Writes `map`. Throws FileError if `path` exists and !overwrite (the file is left unchanged),
// or when writing fails; InvalidArgument without a vocabulary or for keyframes whose descriptor
// type is not context.descriptor.
MapFileSummary SaveMapFile(const Map& map, const MapFileContext& context, const std::string& path,
                           bool overwrite = false);

// Reads `path` into `map`, which must be empty (no keyframes or points; InvalidArgument
// otherwise), and, when `database` is not null, adds every keyframe's BoW vector to it (the
// database should be empty and sized for context.vocabulary). On any error nothing is added to
// `map` or `database`. The map's id counters continue after the saved ones.
MapFileSummary LoadMapFile(const std::string& path, const MapFileContext& context, Map* map,
                           KeyFrameDatabase* database);

// What ReadMapFileForInspection found in the file's header.
struct MapFileInspection {
  DescriptorType descriptor = DescriptorType::kOrb;
  SensorType sensor = SensorType::kMonocular;
  Camera camera;     // the camera of the run that saved the file
  size_t bytes = 0;  // file size
  uint64_t model_hash = 0;  // version 3: the model of the run that saved it (0: none / older)
  std::string model_path;   // ... and its path as that run gave it
};

// For tools that only look at a map (dfslam_report): reads `path` into the empty `map` with
// every check of the file itself that LoadMapFile makes (preamble, size, checksum, counts,
// references), but nothing to agree with (no vocabulary, descriptor type, sensor or camera) and
// no BoW vectors. Throws FileError naming the file for a missing, truncated or corrupt file.
MapFileInspection ReadMapFileForInspection(const std::string& path, Map* map);

// The bytes SaveMapFile writes (for tests and checksums).
std::string SerializeMap(const Map& map, const MapFileContext& context);

}  // namespace dfslam

#endif  // DFSLAM_MAP_MAP_IO_H_
