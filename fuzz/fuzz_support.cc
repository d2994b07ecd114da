#include "fuzz_support.h"

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <vector>

#include "dfslam/util/logging.h"
#include "map/map_io_bytes.h"
#include "vocabulary/vocabulary_file.h"

namespace dfslam::fuzz {
namespace {

// Seeded random descriptors of `type` (ORB bytes, or unit 128-D floats).
Descriptors RandomDescriptors(DescriptorType type, int rows, uint32_t seed) {
  std::mt19937 rng(seed);
  Descriptors d;
  d.type = type;
  if (type == DescriptorType::kOrb) {
    d.data.create(rows, kOrbDescriptorBytes, CV_8UC1);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int i = 0; i < d.data.rows * d.data.cols; ++i) d.data.data[i] = byte(rng);
    return d;
  }
  d.data.create(rows, kTFeatDescriptorDims, CV_32FC1);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < d.data.cols; ++c) d.data.at<float>(r, c) = normal(rng);
    cv::normalize(d.data.row(r), d.data.row(r));
  }
  return d;
}

std::unique_ptr<Vocabulary> TrainTiny(DescriptorType type) {
  std::vector<Descriptors> images;
  for (uint32_t i = 0; i < 4; ++i) images.push_back(RandomDescriptors(type, 30, 7 + i));
  VocabularyTrainingOptions options;
  options.branching = 3;
  options.depth = 2;
  options.seed = 5;
  options.num_threads = 1;
  return Vocabulary::Train(type, images, options);
}

}  // namespace

const std::string& ScratchDir() {
  static const std::string dir = [] {
    const std::filesystem::path base = std::filesystem::is_directory("/dev/shm")
                                           ? "/dev/shm"
                                           : std::filesystem::temp_directory_path();
    const std::filesystem::path d = base / ("dfslam_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  return dir;
}

std::string WriteInput(const std::string& bytes, const std::string& name) {
  const std::string path = ScratchDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) std::abort();  // the scratch folder itself failed: not a finding of the reader
  return path;
}

std::string WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  return WriteInput(std::string(reinterpret_cast<const char*>(data), size), name);
}

void QuietLogging() {
  static const bool done = [] {
    FLAGS_minloglevel = google::GLOG_ERROR;
    FLAGS_logtostderr = true;
    return true;
  }();
  (void)done;
}

const Vocabulary& TinyVocabulary(DescriptorType type) {
  static const std::unique_ptr<Vocabulary> orb = TrainTiny(DescriptorType::kOrb);
  static const std::unique_ptr<Vocabulary> tfeat = TrainTiny(DescriptorType::kTFeat);
  return type == DescriptorType::kOrb ? *orb : *tfeat;
}

Camera SeedCamera() {
  Camera c;
  c.width = 64;
  c.height = 48;
  c.fx = 50.0;
  c.fy = 51.0;
  c.cx = 31.5;
  c.cy = 23.5;
  c.bf = 4.0;
  c.depth_map_factor = 5000.0;
  c.distortion = {{0.1, -0.2, 0.001, -0.001, 0.02}};
  return c;
}

MapFileContext SeedMapContext() {
  MapFileContext context;
  context.descriptor = DescriptorType::kOrb;
  context.sensor = SensorType::kStereo;
  context.camera = SeedCamera();
  context.vocabulary = &TinyVocabulary(DescriptorType::kOrb);
  return context;
}

void ResealVocabulary(std::string* bytes) {
  using vocabulary_internal::FileHeader;
  if (bytes->size() < sizeof(FileHeader)) return;
  const uint64_t size = bytes->size();
  std::memcpy(&(*bytes)[offsetof(FileHeader, file_bytes)], &size, sizeof(size));
  const uint64_t checksum = vocabulary_internal::ImageChecksum(
      reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size());
  std::memcpy(&(*bytes)[offsetof(FileHeader, checksum)], &checksum, sizeof(checksum));
}

void ResealMap(std::string* bytes) {
  constexpr size_t kSizeOffset = 16, kChecksumBytes = 8;
  if (bytes->size() < kSizeOffset + 8 + kChecksumBytes) return;
  const uint64_t size = bytes->size();
  std::memcpy(&(*bytes)[kSizeOffset], &size, sizeof(size));
  const uint64_t checksum = map_io_internal::Fnv1a64(bytes->data(), bytes->size() - kChecksumBytes);
  std::memcpy(&(*bytes)[bytes->size() - kChecksumBytes], &checksum, sizeof(checksum));
}

}  // namespace dfslam::fuzz
