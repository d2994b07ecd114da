#include "make_patches/patch_dataset.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "dfslam/feature/patch.h"
#include "dfslam/util/error.h"

namespace dfslam {
namespace {

template <typename T>
void Put(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T, typename F>
void PutColumn(std::ofstream& file, const std::vector<PatchRecord>& records, F field) {
  std::vector<T> column(records.size());
  for (size_t i = 0; i < records.size(); ++i) column[i] = field(records[i]);
  file.write(reinterpret_cast<const char*>(column.data()),
             static_cast<std::streamsize>(column.size() * sizeof(T)));
}

void CheckConsistent(const PatchDataset& dataset, const std::string& path) {
  const size_t n = dataset.records.size();
  if (dataset.patches.size() != n * kPatchPixels) {
    throw InvalidArgument(DescribeProblem(path, "patches", "size is not num_patches * 1024"));
  }
  for (size_t i = 0; i < n; ++i) {
    const PatchRecord& r = dataset.records[i];
    if (r.point_id < 0 || r.point_id >= dataset.num_points ||
        (i > 0 && r.point_id < dataset.records[i - 1].point_id)) {
      throw InvalidArgument(DescribeProblem(path, "point_id", "not sorted or out of range"));
    }
    if (r.source_id < 0 || r.source_id >= static_cast<int>(dataset.sources.size())) {
      throw InvalidArgument(DescribeProblem(path, "source_id", "out of range"));
    }
  }
}

// Reads exactly `bytes` bytes or throws naming `field`.
void ReadExactly(std::ifstream& file, void* dst, size_t bytes, const std::string& path,
                 const char* field) {
  file.read(static_cast<char*>(dst), static_cast<std::streamsize>(bytes));
  if (static_cast<size_t>(file.gcount()) != bytes) {
    throw FileError(DescribeProblem(path, field, "file is truncated"));
  }
}

// Bytes per patch in the file: the 32x32 pixels and the record columns (point, source, scene,
// view, octave, x, y, angle).
constexpr uint64_t kBytesPerPatch = kPatchPixels + 3 * 4 + 2 * 2 + 3 * 4;

// Refuses counts that the rest of the file cannot hold, before anything is allocated for them (a
// hostile num_patches made the reader allocate terabytes).
void CheckCountsFit(const std::string& path, uint64_t num_patches, uint32_t num_sources,
                    std::ifstream& file) {
  const std::streampos here = file.tellg();
  file.seekg(0, std::ios::end);
  const uint64_t left = static_cast<uint64_t>(file.tellg() - here);
  file.seekg(here);
  if (num_patches > left / kBytesPerPatch) {
    throw FileError(DescribeProblem(
        path, "num_patches",
        std::to_string(num_patches) + " patches need " + std::to_string(kBytesPerPatch) +
            " bytes each, the file has " + std::to_string(left) + " after the header"));
  }
  // Each source name takes at least its 4-byte length.
  if (num_sources > (left - num_patches * kBytesPerPatch) / 4) {
    throw FileError(DescribeProblem(
        path, "num_sources",
        std::to_string(num_sources) + " source names cannot fit in the rest of the file"));
  }
}

template <typename T, typename F>
void GetColumn(std::ifstream& file, std::vector<PatchRecord>* records, const std::string& path,
               const char* field, F assign) {
  std::vector<T> column(records->size());
  ReadExactly(file, column.data(), column.size() * sizeof(T), path, field);
  for (size_t i = 0; i < column.size(); ++i) assign(&(*records)[i], column[i]);
}

}  // namespace

void WritePatchDataset(const PatchDataset& dataset, const std::string& path) {
  CheckConsistent(dataset, path);
  std::string header;
  header.append(kPatchFileMagic, 8);
  Put<uint32_t>(&header, kPatchFileVersion);
  Put<uint32_t>(&header, kPatchSize);
  Put<uint64_t>(&header, static_cast<uint64_t>(dataset.num_patches()));
  Put<uint64_t>(&header, static_cast<uint64_t>(dataset.num_points));
  Put<uint32_t>(&header, static_cast<uint32_t>(dataset.sources.size()));
  Put<uint32_t>(&header, static_cast<uint32_t>(dataset.num_scenes));
  header.resize(kPatchFileHeaderBytes, '\0');

  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    if (!file) throw FileError(DescribeProblem(tmp, "", "cannot open for writing"));
    file.write(header.data(), static_cast<std::streamsize>(header.size()));
    file.write(reinterpret_cast<const char*>(dataset.patches.data()),
               static_cast<std::streamsize>(dataset.patches.size()));
    const auto& rec = dataset.records;
    PutColumn<int32_t>(file, rec, [](const PatchRecord& r) { return r.point_id; });
    PutColumn<int32_t>(file, rec, [](const PatchRecord& r) { return r.source_id; });
    PutColumn<int32_t>(file, rec, [](const PatchRecord& r) { return r.scene_id; });
    PutColumn<int16_t>(file, rec, [](const PatchRecord& r) { return r.view_id; });
    PutColumn<int16_t>(file, rec, [](const PatchRecord& r) { return r.octave; });
    std::vector<float> geometry;
    geometry.reserve(rec.size() * 3);
    for (const PatchRecord& r : rec) geometry.insert(geometry.end(), {r.x, r.y, r.angle});
    file.write(reinterpret_cast<const char*>(geometry.data()),
               static_cast<std::streamsize>(geometry.size() * sizeof(float)));
    std::string names;
    for (const std::string& s : dataset.sources) {
      Put<uint32_t>(&names, static_cast<uint32_t>(s.size()));
      names += s;
    }
    file.write(names.data(), static_cast<std::streamsize>(names.size()));
    file.flush();
    if (!file) throw FileError(DescribeProblem(tmp, "", "write failed (disk full?)"));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw FileError(DescribeProblem(path, "", "cannot rename the temporary file into place"));
  }
}

PatchDataset ReadPatchDataset(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw FileError(DescribeProblem(path, "", "cannot open patch file"));
  char header[kPatchFileHeaderBytes];
  ReadExactly(file, header, sizeof(header), path, "header");
  if (std::memcmp(header, kPatchFileMagic, 8) != 0) {
    throw FileError(DescribeProblem(path, "magic", "not a DFPATCH1 patch file"));
  }
  uint32_t version, patch_size, num_sources, num_scenes;
  uint64_t num_patches, num_points;
  std::memcpy(&version, header + 8, 4);
  std::memcpy(&patch_size, header + 12, 4);
  std::memcpy(&num_patches, header + 16, 8);
  std::memcpy(&num_points, header + 24, 8);
  std::memcpy(&num_sources, header + 32, 4);
  std::memcpy(&num_scenes, header + 36, 4);
  if (version != kPatchFileVersion) {
    throw FileError(DescribeProblem(path, "version", "expected 1, got " + std::to_string(version)));
  }
  if (patch_size != static_cast<uint32_t>(kPatchSize)) {
    throw FileError(DescribeProblem(path, "patch_size", "expected 32"));
  }
  CheckCountsFit(path, num_patches, num_sources, file);
  PatchDataset dataset;
  dataset.num_points = static_cast<int64_t>(num_points);
  dataset.num_scenes = static_cast<int32_t>(num_scenes);
  dataset.patches.resize(num_patches * kPatchPixels);
  ReadExactly(file, dataset.patches.data(), dataset.patches.size(), path, "patches");
  dataset.records.resize(num_patches);
  auto* rec = &dataset.records;
  GetColumn<int32_t>(file, rec, path, "point_id", [](PatchRecord* r, int32_t v) { r->point_id = v; });
  GetColumn<int32_t>(file, rec, path, "source_id", [](PatchRecord* r, int32_t v) { r->source_id = v; });
  GetColumn<int32_t>(file, rec, path, "scene_id", [](PatchRecord* r, int32_t v) { r->scene_id = v; });
  GetColumn<int16_t>(file, rec, path, "view_id", [](PatchRecord* r, int16_t v) { r->view_id = v; });
  GetColumn<int16_t>(file, rec, path, "octave", [](PatchRecord* r, int16_t v) { r->octave = v; });
  std::vector<float> geometry(num_patches * 3);
  ReadExactly(file, geometry.data(), geometry.size() * sizeof(float), path, "geometry");
  for (size_t i = 0; i < num_patches; ++i) {
    dataset.records[i].x = geometry[3 * i];
    dataset.records[i].y = geometry[3 * i + 1];
    dataset.records[i].angle = geometry[3 * i + 2];
  }
  for (uint32_t s = 0; s < num_sources; ++s) {
    uint32_t length = 0;
    ReadExactly(file, &length, 4, path, "source name length");
    if (length > 4096) throw FileError(DescribeProblem(path, "source name", "too long"));
    std::string name(length, '\0');
    ReadExactly(file, name.data(), length, path, "source name");
    dataset.sources.push_back(name);
  }
  try {
    CheckConsistent(dataset, path);
  } catch (const InvalidArgument& e) {
    throw FileError(e.what());
  }
  return dataset;
}

}  // namespace dfslam
