// dfslam_fuzz_seeds OUT_DIR: writes the generated seed files of the fuzz corpora (small valid
// inputs that the shipped files are too large to serve as: a 2 MB .dfvoc or ONNX makes every
// libFuzzer execution slow): OUT_DIR/<target>/<name>. scripts/fuzz.sh calls it.
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "dfslam/map/frame.h"
#include "dfslam/map/map.h"
#include "dfslam/map/map_point.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "fuzz_support.h"
#include "make_patches/patch_dataset.h"
#include "map/map_test_support.h"
#include "onnx_seed.h"

namespace dfslam::fuzz {
namespace {

// Three stereo keyframes over a 64x48 camera with 24 keypoints each, 16 points seen by two or
// three of them, connections, a loop edge and an origin: every record kind of the format.
std::string SeedMap() {
  const MapFileContext context = SeedMapContext();
  const Camera& camera = context.camera;
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  constexpr int kKeypoints = 24;
  for (int k = 0; k < 3; ++k) {
    const Features features = map_testing::RandomFeatures(kKeypoints, 40 + k, 8, 64, 48);
    std::vector<double> right_x(kKeypoints), depth(kKeypoints);
    for (int i = 0; i < kKeypoints; ++i) {
      depth[i] = i % 3 == 0 ? -1.0 : 1.0 + 0.1 * i;
      right_x[i] = features.keypoints[i].pt.x - camera.bf / depth[i];
    }
    Frame frame =
        Frame::Stereo(10 + k, 0.1 * k, features, camera, map_testing::TestScales(), right_x, depth);
    frame.SetPose(Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * k, 0, 0)));
    keyframes.push_back(map.NewKeyFrame(frame));
    map.AddKeyFrame(keyframes.back());
  }
  for (int p = 0; p < 16; ++p) {
    auto point = map.NewMapPoint(Eigen::Vector3d(0.1 * p - 0.8, 0.05 * p, 2.0), keyframes[p % 3]);
    for (int c = 0; c < 2 + p % 2; ++c) Associate(keyframes[(p + c) % 3], p, point);
    map.AddMapPoint(point);
    point->ComputeDistinctiveDescriptor();
    point->UpdateNormalAndDepth();
  }
  for (const auto& kf : keyframes) kf->UpdateConnections(/*min_weight=*/2);
  keyframes[0]->AddLoopEdge(keyframes[2]);
  keyframes[2]->AddLoopEdge(keyframes[0]);
  map.AddKeyFrameOrigin(keyframes[0]);
  return SerializeMap(map, context);
}

PatchDataset SeedPatches() {
  PatchDataset d;
  d.patches.assign(4 * 32 * 32, 0);
  for (size_t i = 0; i < d.patches.size(); ++i) d.patches[i] = static_cast<uint8_t>(i * 7);
  for (int i = 0; i < 4; ++i) {
    PatchRecord r;
    r.point_id = i / 2;
    r.scene_id = 0;
    r.view_id = static_cast<int16_t>(i % 2);
    r.x = 10.0f + i;
    r.y = 12.0f;
    d.records.push_back(r);
  }
  d.sources = {"seed.png"};
  d.num_points = 2;
  d.num_scenes = 1;
  return d;
}

// Image target inputs: 4 control bytes (fuzz/image_fuzzer.cc), then pixels or an encoded file.
std::string ImageSeed(bool encoded) {
  cv::Mat image(48, 64, CV_8UC1);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) image.at<uint8_t>(y, x) = ((x / 8 + y / 8) % 2) * 200 + 20;
  }
  std::string bytes =
      encoded ? std::string("\x01\x00\x00\x03", 4) : std::string("\x00\x00\x00\x03", 4);
  if (encoded) {
    std::vector<uint8_t> png;
    cv::imencode(".png", image, png);
    return bytes + std::string(png.begin(), png.end());
  }
  return bytes + std::string(reinterpret_cast<const char*>(image.data), image.total());
}

// A seed the reader refuses fuzzes only the checks before the refusal: after a format change the
// map seed was refused at its header (vocabulary hash), and the map target's coverage fell from
// about 2,500 edges to 338 without any finding. Each seed of a versioned format must load.
void CheckSeedLoads(const std::string& path, const char* what, void (*load)(const std::string&)) {
  try {
    load(path);
  } catch (const Error& e) {
    std::fprintf(stderr, "dfslam_fuzz_seeds: the %s seed %s does not load: %s\n", what,
                 path.c_str(), e.what());
    std::exit(1);
  }
}

void LoadSeedMap(const std::string& path) {
  const MapFileContext context = SeedMapContext();
  Map map;
  KeyFrameDatabase database(context.vocabulary->size());
  LoadMapFile(path, context, &map, &database);
}

void LoadSeedVocabulary(const std::string& path) { Vocabulary::LoadAnyType(path); }

void Write(const std::string& dir, const std::string& name, const std::string& bytes) {
  std::filesystem::create_directories(dir);
  std::FILE* f = std::fopen((dir + "/" + name).c_str(), "wb");
  if (f == nullptr || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
    std::perror((dir + "/" + name).c_str());
    std::exit(1);
  }
  std::fclose(f);
}

}  // namespace
}  // namespace dfslam::fuzz

int main(int argc, char** argv) {
  using namespace dfslam::fuzz;  // NOLINT: a thin main()
  if (argc != 2 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr, "usage: dfslam_fuzz_seeds OUT_DIR  (writes OUT_DIR/<target>/<seed>)\n");
    return argc == 2 ? 0 : 2;
  }
  QuietLogging();
  const std::string out = argv[1];
  Write(out + "/vocabulary", "tiny_orb.dfvoc",
        TinyVocabulary(dfslam::DescriptorType::kOrb).Serialize());
  Write(out + "/vocabulary", "tiny_tfeat.dfvoc",
        TinyVocabulary(dfslam::DescriptorType::kTFeat).Serialize());
  Write(out + "/map", "tiny.dfmap", SeedMap());
  CheckSeedLoads(out + "/vocabulary/tiny_orb.dfvoc", "vocabulary", LoadSeedVocabulary);
  CheckSeedLoads(out + "/vocabulary/tiny_tfeat.dfvoc", "vocabulary", LoadSeedVocabulary);
  CheckSeedLoads(out + "/map/tiny.dfmap", "map", LoadSeedMap);
  Write(out + "/onnx", "small_tfeat_graph.onnx", SmallTFeatGraph());
  Write(out + "/image", "checkerboard_raw", ImageSeed(false));
  Write(out + "/image", "checkerboard_png", ImageSeed(true));
  const std::string patches = ScratchDir() + "/seed.dfpatch";
  dfslam::WritePatchDataset(SeedPatches(), patches);
  std::filesystem::create_directories(out + "/patch_dataset");
  std::filesystem::copy_file(patches, out + "/patch_dataset/tiny.dfpatch",
                             std::filesystem::copy_options::overwrite_existing);
  std::filesystem::remove_all(ScratchDir());
  return 0;
}
