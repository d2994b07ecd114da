// Map files: round trip equality of everything the file holds, ids continuing after a load,
// the rebuilt keyframe database, and every way a file can be wrong (truncated, corrupted,
// other descriptor / vocabulary / camera / sensor, existing file).
#include "dfslam/map/map_io.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "map/map_test_support.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using map_testing::RandomFeatures;
using map_testing::TestCamera;
using map_testing::TestScales;

constexpr int kKeyFrames = 7;
constexpr int kKeypoints = 300;
constexpr int kPoints = 220;

// RandomFeatures with TFeat descriptors (random unit 128-D floats) instead of ORB ones.
Features WithType(Features f, DescriptorType type, uint32_t seed) {
  if (type == DescriptorType::kOrb) return f;
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  cv::Mat data(static_cast<int>(f.keypoints.size()), kTFeatDescriptorDims, CV_32FC1);
  for (int r = 0; r < data.rows; ++r) {
    for (int c = 0; c < data.cols; ++c) data.at<float>(r, c) = normal(rng);
    cv::normalize(data.row(r), data.row(r));
  }
  f.descriptors.type = DescriptorType::kTFeat;
  f.descriptors.data = data;
  return f;
}

std::unique_ptr<Vocabulary> TrainVocabulary(uint32_t seed,
                                            DescriptorType type = DescriptorType::kOrb) {
  std::vector<Descriptors> images;
  images.reserve(12);
  for (int i = 0; i < 12; ++i) {
    images.push_back(WithType(RandomFeatures(200, seed + i), type, seed + i).descriptors);
  }
  VocabularyTrainingOptions options;
  options.branching = 6;
  options.depth = 3;
  options.seed = seed;
  options.num_threads = 1;
  return Vocabulary::Train(type, images, options);
}

// Stereo-like keyframes (a third of the keypoints without depth) on a distorted camera, points
// seen by random subsets, connections and spanning tree from UpdateConnections, a loop edge, and
// one culled keyframe (so the file must hold only live objects).
void BuildMap(Map* map, DescriptorType type = DescriptorType::kOrb) {
  const Camera camera = TestCamera(/*distorted=*/true);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> depth(0.5, 6.0);
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  for (int k = 0; k < kKeyFrames; ++k) {
    const Features features = WithType(RandomFeatures(kKeypoints, 100 + k), type, 100 + k);
    std::vector<double> right_x(kKeypoints), depths(kKeypoints);
    for (int i = 0; i < kKeypoints; ++i) {
      depths[i] = i % 3 == 0 ? -1.0 : depth(rng);
      right_x[i] = features.keypoints[i].pt.x - camera.bf / depths[i];
    }
    Frame frame =
        Frame::Stereo(1000 + 3 * k, 0.5 + 0.1 * k, features, camera, TestScales(), right_x, depths);
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.05 * k + 0.01, Eigen::Vector3d(1, 2, 3).normalized()));
    frame.SetPose(Rigid3d(q, Eigen::Vector3d(0.1 * k, -0.02 * k, 0.3 + 1e-7 * k)));
    keyframes.push_back(map->NewKeyFrame(frame));
    map->AddKeyFrame(keyframes.back());
  }
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  std::vector<int> next_index(kKeyFrames, 0);
  for (int p = 0; p < kPoints; ++p) {
    // Each point is seen by 2..5 consecutive keyframes (wrapping), so covisibility varies.
    const int first = p % kKeyFrames;
    const int count = 2 + p % 4;
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made another map).
    const double z = 3.0 + coordinate(rng), y = coordinate(rng), x = coordinate(rng);
    auto point = map->NewMapPoint(Eigen::Vector3d(x, y, z), keyframes[first]);
    for (int c = 0; c < count; ++c) {
      const int k = (first + c) % kKeyFrames;
      Associate(keyframes[k], next_index[k]++, point);
    }
    map->AddMapPoint(point);
    point->ComputeDistinctiveDescriptor();
    point->UpdateNormalAndDepth();
    point->IncreaseVisible(p % 7);
    point->IncreaseFound(p % 3);
  }
  for (const auto& kf : keyframes) kf->UpdateConnections(/*min_weight=*/20);
  keyframes[0]->AddLoopEdge(keyframes[5]);
  keyframes[5]->AddLoopEdge(keyframes[0]);
  map->AddKeyFrameOrigin(keyframes[0]);
  ASSERT_TRUE(keyframes[3]->SetBadFlag());
  map->EraseKeyFrame(keyframes[3]->id());
  for (const auto& kf : map->KeyFrames()) kf->UpdateConnections(20);
  // Ids issued but never added must still not be reused after a load.
  map->NewMapPoint(Eigen::Vector3d::Zero(), keyframes[0]);
}

MapFileContext ContextFor(const Vocabulary* vocabulary) {
  MapFileContext c;
  c.descriptor = DescriptorType::kOrb;
  c.sensor = SensorType::kStereo;
  c.camera = TestCamera(/*distorted=*/true);
  c.vocabulary = vocabulary;
  return c;
}

// Bit-exact equality (also tells 0.0 from -0.0 and compares NaN payloads).
bool SameBits(double a, double b) {
  uint64_t bits_a = 0, bits_b = 0;
  std::memcpy(&bits_a, &a, sizeof(double));
  std::memcpy(&bits_b, &b, sizeof(double));
  return bits_a == bits_b;
}

void ExpectSameKeyPoint(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  EXPECT_EQ(a.pt.x, b.pt.x);
  EXPECT_EQ(a.pt.y, b.pt.y);
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.angle, b.angle);
  EXPECT_EQ(a.response, b.response);
  EXPECT_EQ(a.octave, b.octave);
  EXPECT_EQ(a.class_id, b.class_id);
}

void ExpectSameDescriptors(const Descriptors& a, const Descriptors& b) {
  EXPECT_EQ(a.type, b.type);
  ASSERT_EQ(a.data.rows, b.data.rows);
  if (a.data.rows == 0) return;
  ASSERT_EQ(a.data.cols, b.data.cols);
  ASSERT_EQ(a.data.type(), b.data.type());
  EXPECT_EQ(cv::norm(a.data, b.data, cv::NORM_INF), 0.0);
}

std::vector<KeyFrameId> Ids(const std::vector<std::shared_ptr<KeyFrame>>& keyframes) {
  std::vector<KeyFrameId> ids;
  ids.reserve(keyframes.size());
  for (const auto& kf : keyframes) ids.push_back(kf->id());
  return ids;
}

void ExpectSameFeatures(const FrameFeatures& a, const FrameFeatures& b) {
  ASSERT_EQ(a.size(), b.size());
  for (int i = 0; i < a.size(); ++i) {
    ExpectSameKeyPoint(a.keypoints()[i], b.keypoints()[i]);
    ExpectSameKeyPoint(a.undistorted(i), b.undistorted(i));
    EXPECT_TRUE(SameBits(a.right_x(i), b.right_x(i)));
    EXPECT_TRUE(SameBits(a.depth(i), b.depth(i)));
  }
  ExpectSameDescriptors(a.descriptors(), b.descriptors());
  EXPECT_EQ(a.level_scales(), b.level_scales());
  EXPECT_EQ(a.grid_cols(), b.grid_cols());
  EXPECT_EQ(a.grid_rows(), b.grid_rows());
  EXPECT_EQ(a.camera().fx, b.camera().fx);
  EXPECT_EQ(a.camera().distortion, b.camera().distortion);
  EXPECT_EQ(a.camera().bf, b.camera().bf);
  EXPECT_EQ(a.FeaturesInArea(320, 240, 100), b.FeaturesInArea(320, 240, 100));
}

void ExpectSameKeyFrame(const KeyFrame& a, const KeyFrame& b) {
  SCOPED_TRACE("keyframe " + std::to_string(a.id()));
  EXPECT_EQ(a.frame_index(), b.frame_index());
  EXPECT_TRUE(SameBits(a.timestamp(), b.timestamp()));
  EXPECT_EQ(a.sensor(), b.sensor());
  const Rigid3d pa = a.cam_from_world(), pb = b.cam_from_world();
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(SameBits(pa.rotation.coeffs()[i], pb.rotation.coeffs()[i]));
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(SameBits(pa.translation[i], pb.translation[i]));
  ExpectSameFeatures(a.features(), b.features());
  const auto ma = a.MapPointMatches(), mb = b.MapPointMatches();
  ASSERT_EQ(ma.size(), mb.size());
  for (size_t i = 0; i < ma.size(); ++i) {
    ASSERT_EQ(ma[i] == nullptr, mb[i] == nullptr) << i;
    if (ma[i] != nullptr) {
      EXPECT_EQ(ma[i]->id(), mb[i]->id());
    }
  }
  EXPECT_EQ(Ids(a.ConnectedKeyFrames()), Ids(b.ConnectedKeyFrames()));
  for (const auto& other : a.ConnectedKeyFrames()) {
    EXPECT_EQ(a.Weight(other->id()), b.Weight(other->id()));
  }
  EXPECT_EQ(a.OrderedCovisibleIds(), b.OrderedCovisibleIds());
  EXPECT_EQ(a.covisibility_min_weight(), b.covisibility_min_weight());
  EXPECT_EQ(a.awaits_first_connection(), b.awaits_first_connection());
  ASSERT_EQ(a.parent() == nullptr, b.parent() == nullptr);
  if (a.parent() != nullptr) {
    EXPECT_EQ(a.parent()->id(), b.parent()->id());
  }
  EXPECT_EQ(Ids(a.Children()), Ids(b.Children()));
  EXPECT_EQ(Ids(a.LoopEdges()), Ids(b.LoopEdges()));
  EXPECT_EQ(a.IsBad(), b.IsBad());
  EXPECT_TRUE(b.HasBow());
  EXPECT_EQ(a.bow(), b.bow());
  EXPECT_EQ(a.feature_vector(), b.feature_vector());
}

void ExpectSamePoint(const MapPoint& a, const MapPoint& b) {
  SCOPED_TRACE("map point " + std::to_string(a.id()));
  EXPECT_EQ(a.first_keyframe_id(), b.first_keyframe_id());
  EXPECT_EQ(a.reference_keyframe()->id(), b.reference_keyframe()->id());
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(SameBits(a.position()[i], b.position()[i]));
    EXPECT_TRUE(SameBits(a.normal()[i], b.normal()[i]));
  }
  EXPECT_TRUE(SameBits(a.MinDistance(), b.MinDistance()));
  EXPECT_TRUE(SameBits(a.MaxDistance(), b.MaxDistance()));
  EXPECT_EQ(a.PredictScale(2.0), b.PredictScale(2.0));
  EXPECT_EQ(a.visible(), b.visible());
  EXPECT_EQ(a.found(), b.found());
  EXPECT_EQ(a.NumObservations(), b.NumObservations());
  ExpectSameDescriptors(a.descriptor(), b.descriptor());
  const auto oa = a.Observations(), ob = b.Observations();
  ASSERT_EQ(oa.size(), ob.size());
  for (size_t i = 0; i < oa.size(); ++i) {
    EXPECT_EQ(oa[i].keyframe->id(), ob[i].keyframe->id());
    EXPECT_EQ(oa[i].index, ob[i].index);
  }
}

// Everything live in `a` equals `b` (which holds nothing else).
void ExpectSameMap(const Map& a, const Map& b) {
  EXPECT_EQ(a.NextKeyFrameId(), b.NextKeyFrameId());
  EXPECT_EQ(a.NextMapPointId(), b.NextMapPointId());
  std::vector<std::shared_ptr<KeyFrame>> live_keyframes;
  for (const auto& kf : a.KeyFrames()) {
    if (!kf->IsBad()) live_keyframes.push_back(kf);
  }
  std::vector<std::shared_ptr<MapPoint>> live_points;
  for (const auto& p : a.MapPoints()) {
    if (!p->IsBad()) live_points.push_back(p);
  }
  ASSERT_EQ(Ids(live_keyframes), Ids(b.KeyFrames()));
  ASSERT_EQ(live_points.size(), b.NumMapPoints());
  for (const auto& kf : live_keyframes) ExpectSameKeyFrame(*kf, *b.GetKeyFrame(kf->id()));
  for (const auto& p : live_points) {
    ASSERT_NE(b.GetMapPoint(p->id()), nullptr) << p->id();
    ExpectSamePoint(*p, *b.GetMapPoint(p->id()));
  }
  EXPECT_EQ(Ids(a.KeyFrameOrigins()), Ids(b.KeyFrameOrigins()));
  EXPECT_EQ(a.MaxKeyFrameId(), b.MaxKeyFrameId());
}

uint64_t Fnv(const std::string& bytes, size_t size) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < size; ++i) {
    h ^= static_cast<uint8_t>(bytes[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// Makes a (possibly edited) file image self-consistent again: size field and checksum, so the
// loader's inner bounds checks are reached.
std::string Reseal(std::string bytes) {
  const uint64_t size = bytes.size() + 8;
  std::memcpy(&bytes[16], &size, 8);
  const uint64_t checksum = Fnv(bytes, bytes.size());
  bytes.append(reinterpret_cast<const char*>(&checksum), 8);
  return bytes;
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

class MapIoTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    vocabulary_ = TrainVocabulary(3).release();
    map_ = new Map;
    BuildMap(map_);
    for (const auto& kf : map_->KeyFrames()) kf->ComputeBow(*vocabulary_);
  }
  static void TearDownTestSuite() {
    delete map_;
    delete vocabulary_;
  }
  // Expects `bytes` to be refused with a FileError and leaves the target map empty.
  void ExpectFileError(const std::string& bytes, const std::string& what) {
    const std::string path = dir_.File("bad.dfmap");
    WriteBytes(path, bytes);
    Map map;
    KeyFrameDatabase database(vocabulary_->size());
    try {
      LoadMapFile(path, ContextFor(vocabulary_), &map, &database);
      ADD_FAILURE() << what << ": loaded";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": not a FileError: " << e.what();
    }
    EXPECT_EQ(map.NumKeyFrames(), 0u) << what;
    EXPECT_EQ(map.NumMapPoints(), 0u) << what;
    EXPECT_EQ(database.size(), 0u) << what;
  }

  static Vocabulary* vocabulary_;
  static Map* map_;
  testing::TempDir dir_;
};

Vocabulary* MapIoTest::vocabulary_ = nullptr;
Map* MapIoTest::map_ = nullptr;

TEST_F(MapIoTest, RoundTripRestoresEverything) {
  const std::string path = dir_.File("map.dfmap");
  const MapFileSummary saved = SaveMapFile(*map_, ContextFor(vocabulary_), path);
  EXPECT_EQ(saved.num_keyframes, static_cast<size_t>(kKeyFrames - 1));  // one culled
  EXPECT_GT(saved.num_map_points, 150u);
  EXPECT_LT(saved.num_map_points, static_cast<size_t>(kPoints));  // culled keyframe's weak points

  Map loaded;
  KeyFrameDatabase database(vocabulary_->size());
  const MapFileSummary summary = LoadMapFile(path, ContextFor(vocabulary_), &loaded, &database);
  EXPECT_EQ(summary.num_keyframes, saved.num_keyframes);
  EXPECT_EQ(summary.num_map_points, saved.num_map_points);
  EXPECT_EQ(summary.num_observations, saved.num_observations);
  EXPECT_EQ(summary.bytes, saved.bytes);
  EXPECT_EQ(saved.next_keyframe_id, map_->NextKeyFrameId());
  EXPECT_EQ(saved.next_point_id, map_->NextMapPointId());
  EXPECT_EQ(summary.next_keyframe_id, saved.next_keyframe_id);
  EXPECT_EQ(summary.next_point_id, saved.next_point_id);
  EXPECT_GT(saved.num_observations, 2 * saved.num_map_points);
  ExpectSameMap(*map_, loaded);

  // Sanity of the fixture: the graph parts are really there.
  const auto kf0 = loaded.GetKeyFrame(0);
  EXPECT_EQ(Ids(kf0->LoopEdges()), std::vector<KeyFrameId>{5});
  EXPECT_FALSE(kf0->Children().empty());
  EXPECT_FALSE(kf0->OrderedCovisibleIds().empty());
  EXPECT_EQ(loaded.GetKeyFrame(3), nullptr);

  // Saving the loaded map gives the same bytes.
  EXPECT_TRUE(SerializeMap(loaded, ContextFor(vocabulary_)) == ReadFileToString(path));

  // The database was rebuilt: every keyframe is found as its own best place.
  EXPECT_EQ(database.size(), saved.num_keyframes);
  for (const auto& kf : loaded.KeyFrames()) {
    const auto candidates = database.DetectRelocalizationCandidates(kf->bow(), loaded);
    ASSERT_FALSE(candidates.empty());
    EXPECT_EQ(candidates.front().id, kf->id());
  }

  // New ids continue after the saved counters.
  Frame frame = Frame::Monocular(1, 0.0, RandomFeatures(10, 1), TestCamera(true), TestScales());
  frame.SetPose(Rigid3d());
  EXPECT_EQ(loaded.NewKeyFrame(frame)->id(), map_->NextKeyFrameId());
  EXPECT_EQ(loaded.NewMapPoint(Eigen::Vector3d::Zero(), kf0)->id(), map_->NextMapPointId() + 0);
}

TEST(MapIoTFeatTest, FloatDescriptorsRoundTrip) {
  const std::unique_ptr<Vocabulary> vocabulary = TrainVocabulary(7, DescriptorType::kTFeat);
  Map map;
  BuildMap(&map, DescriptorType::kTFeat);
  for (const auto& kf : map.KeyFrames()) kf->ComputeBow(*vocabulary);
  MapFileContext context = ContextFor(vocabulary.get());
  context.descriptor = DescriptorType::kTFeat;
  testing::TempDir dir;
  const std::string path = dir.File("tfeat.dfmap");
  SaveMapFile(map, context, path);
  Map loaded;
  KeyFrameDatabase database(vocabulary->size());
  LoadMapFile(path, context, &loaded, &database);
  ExpectSameMap(map, loaded);
  EXPECT_EQ(loaded.MapPoints().front()->descriptor().data.type(), CV_32FC1);
  EXPECT_TRUE(SerializeMap(loaded, context) == ReadFileToString(path));
  EXPECT_EQ(database.size(), loaded.NumKeyFrames());
  // Saving with the wrong descriptor type in the context is refused.
  MapFileContext orb = context;
  orb.descriptor = DescriptorType::kOrb;
  EXPECT_THROW(SerializeMap(map, orb), InvalidArgument);
  // Loading it into an ORB run is a ModelError naming both types.
  Map other;
  try {
    LoadMapFile(path, orb, &other, nullptr);
    ADD_FAILURE() << "loaded";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("tfeat descriptors, the run uses orb"), std::string::npos)
        << e.what();
  }
}

// Version 2's multi-map section (issue 15): map ids and the active map round-trip; a version 1
// file (no section) loads as one map with id 0; bad ids are refused.
TEST_F(MapIoTest, MultiMapStoreRoundTripsAndVersionOneStillLoads) {
  const std::string path = dir_.File("map.dfmap");
  SaveMapFile(*map_, ContextFor(vocabulary_), path);
  Map two;
  LoadMapFile(path, ContextFor(vocabulary_), &two, nullptr);
  const auto keyframes = two.KeyFrames();
  ASSERT_GE(keyframes.size(), 3u);
  for (const auto& kf : keyframes) EXPECT_EQ(kf->map_id(), 0);
  EXPECT_EQ(two.num_maps_created(), 1);
  keyframes.back()->SetMapId(1);
  two.RestoreMaps(/*active_map_id=*/1, /*maps_created=*/2);
  const std::string bytes = SerializeMap(two, ContextFor(vocabulary_));
  WriteBytes(dir_.File("two.dfmap"), bytes);
  Map loaded;
  LoadMapFile(dir_.File("two.dfmap"), ContextFor(vocabulary_), &loaded, nullptr);
  EXPECT_EQ(loaded.active_map_id(), 1);
  EXPECT_EQ(loaded.num_maps_created(), 2);
  EXPECT_EQ(loaded.GetKeyFrame(keyframes.back()->id())->map_id(), 1);
  EXPECT_EQ(loaded.GetKeyFrame(keyframes.front()->id())->map_id(), 0);
  EXPECT_EQ(loaded.NumKeyFramesOfMap(0), keyframes.size() - 1);

  // Version 1: the same bytes without the multi-map section (8 bytes + 4 per keyframe) and the
  // version-3 model section (16 bytes for an empty model path) before the checksum.
  const size_t model_section = 16;
  const size_t section = 8 + 4 * keyframes.size() + model_section;
  std::string v1 = bytes.substr(0, bytes.size() - 8 - section);
  const uint32_t one = 1;
  std::memcpy(&v1[8], &one, 4);
  WriteBytes(dir_.File("v1.dfmap"), Reseal(v1));
  Map old;
  LoadMapFile(dir_.File("v1.dfmap"), ContextFor(vocabulary_), &old, nullptr);
  EXPECT_EQ(old.NumKeyFrames(), keyframes.size());
  EXPECT_EQ(old.num_maps_created(), 1);
  EXPECT_EQ(old.GetKeyFrame(keyframes.back()->id())->map_id(), 0);

  // A map id outside the maps created, and an active map that is not one, are refused.
  std::string bad_id = bytes.substr(0, bytes.size() - 8);
  const int32_t seven = 7;
  std::memcpy(&bad_id[bad_id.size() - model_section - 4], &seven, 4);
  ExpectFileError(Reseal(bad_id), "keyframe map id 7");
  std::string bad_active = bytes.substr(0, bytes.size() - 8);
  std::memcpy(&bad_active[bad_active.size() - model_section - 4 * keyframes.size() - 8], &seven, 4);
  ExpectFileError(Reseal(bad_active), "active map 7");
  std::string bad_version = bytes.substr(0, bytes.size() - 8);
  const uint32_t four = 4;
  std::memcpy(&bad_version[8], &four, 4);
  ExpectFileError(Reseal(bad_version), "version 4");
}

// Version 3's model section (issue 20): a map remembers the hash and path of the ONNX model
// whose descriptors it holds; loading it with another model is a ModelError naming the map and
// both models; a version 2 file (no section) loads with any model.
TEST_F(MapIoTest, MapRemembersItsModelAndVersionTwoStillLoads) {
  MapFileContext saved = ContextFor(vocabulary_);
  saved.model_hash = 0x1234;
  saved.model_path = "models/first.onnx";
  const std::string bytes = SerializeMap(*map_, saved);
  const std::string path = dir_.File("model.dfmap");
  WriteBytes(path, bytes);
  Map same;
  LoadMapFile(path, saved, &same, nullptr);
  EXPECT_EQ(same.NumKeyFrames(), map_->NumKeyFrames());
  Map inspected;
  EXPECT_EQ(ReadMapFileForInspection(path, &inspected).model_path, "models/first.onnx");

  MapFileContext other = saved;
  other.model_hash = 0x5678;
  other.model_path = "models/second.onnx";
  Map refused;
  try {
    LoadMapFile(path, other, &refused, nullptr);
    ADD_FAILURE() << "a map of another model loaded";
  } catch (const ModelError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("models/first.onnx"), std::string::npos) << message;
    EXPECT_NE(message.find("models/second.onnx"), std::string::npos) << message;
  }
  EXPECT_EQ(refused.NumKeyFrames(), 0u);

  // Version 2: the same bytes without the model section.
  const size_t model_section = 16 + saved.model_path.size();
  std::string v2 = bytes.substr(0, bytes.size() - 8 - model_section);
  const uint32_t two = 2;
  std::memcpy(&v2[8], &two, 4);
  WriteBytes(dir_.File("v2.dfmap"), Reseal(v2));
  Map old;
  LoadMapFile(dir_.File("v2.dfmap"), other, &old, nullptr);
  EXPECT_EQ(old.NumKeyFrames(), map_->NumKeyFrames());
}

TEST_F(MapIoTest, TruncatedFilesAreFileErrors) {
  const std::string bytes = SerializeMap(*map_, ContextFor(vocabulary_));
  // Plain truncation (size field and checksum then disagree), at many offsets.
  for (size_t cut = 0; cut < bytes.size(); cut += 1 + cut / 8) {
    ExpectFileError(bytes.substr(0, cut), "cut at " + std::to_string(cut));
  }
  // Truncation behind a resealed size and checksum: the parser's own bounds checks must stop it.
  for (size_t cut = 24; cut + 8 < bytes.size(); cut += 1 + cut / 6) {
    ExpectFileError(Reseal(bytes.substr(0, cut)), "resealed cut at " + std::to_string(cut));
  }
}

TEST_F(MapIoTest, CorruptFilesAreFileErrors) {
  const std::string bytes = SerializeMap(*map_, ContextFor(vocabulary_));
  for (size_t at = 0; at < bytes.size(); at += 1 + at / 4) {
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x5a);
    ExpectFileError(flipped, "flipped byte " + std::to_string(at));
  }
  // A flip inside the data names the checksum.
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 1;
  const std::string path = dir_.File("flipped.dfmap");
  WriteBytes(path, flipped);
  Map map;
  try {
    LoadMapFile(path, ContextFor(vocabulary_), &map, nullptr);
    ADD_FAILURE() << "loaded";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  // Huge counts behind a valid checksum: refused without allocating (keyframe count at byte 174,
  // point count at 182: preamble 24, descriptor 5, sensor 1, vocabulary 32, camera 96, ids 16).
  for (size_t offset : {174u, 182u}) {
    std::string huge = bytes.substr(0, bytes.size() - 8);
    const uint64_t count = uint64_t{1} << 60;
    std::memcpy(&huge[offset], &count, 8);
    ExpectFileError(Reseal(huge), "huge count at " + std::to_string(offset));
  }
  ExpectFileError(std::string("not a map file at all, but long enough to hold a header"), "text");
}

// Fuzz finding (fuzz/regressions/map/keypoint_nan_grid_cell.dfmap): a NaN keypoint coordinate
// reached the keyframe's feature grid, where its cell was a NaN cast to int (undefined
// behaviour; UBSan aborted). Non-finite keypoint values are a FileError now. The first keypoint
// x of the first keyframe record is at byte 455: counts end at 190, then id, frame index and
// timestamp 24, sensor 1, pose 56, camera 96, grid 8, scale count 8 + 8 scales 64, keypoint
// count 8.
TEST_F(MapIoTest, NonFiniteKeypointsAreFileErrors) {
  const std::string sealed = SerializeMap(*map_, ContextFor(vocabulary_));
  const std::string bytes = sealed.substr(0, sealed.size() - 8);
  float x = 0.0f;
  std::memcpy(&x, &bytes[455], 4);
  ASSERT_TRUE(x >= 0.0f && x < 640.0f) << "file layout changed: " << x;
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(),
                          std::numeric_limits<float>::infinity()}) {
    std::string edited = bytes;
    std::memcpy(&edited[455], &bad, 4);
    ExpectFileError(Reseal(edited), "keypoint x " + std::to_string(bad));
  }
}

// Fuzz finding: a keyframe's grid size (at bytes 367 and 371: counts end at 190, then 24 + 1 +
// 56 + 96) was only checked to be >= 1, so a file asking for 100000 x 100000 cells made the
// loader allocate and clear hundreds of GB (the fuzzer timed out in memset). FrameOptions::Check
// now bounds both by 1024.
TEST_F(MapIoTest, HugeKeyFrameGridsAreFileErrors) {
  const std::string sealed = SerializeMap(*map_, ContextFor(vocabulary_));
  const std::string bytes = sealed.substr(0, sealed.size() - 8);
  int32_t cols = 0, rows = 0;
  std::memcpy(&cols, &bytes[367], 4);
  std::memcpy(&rows, &bytes[371], 4);
  ASSERT_EQ(cols, FrameOptions{}.grid_cols) << "file layout changed";
  ASSERT_EQ(rows, FrameOptions{}.grid_rows) << "file layout changed";
  std::string edited = bytes;
  const int32_t huge = 100000;
  std::memcpy(&edited[367], &huge, 4);
  std::memcpy(&edited[371], &huge, 4);
  ExpectFileError(Reseal(edited), "grid 100000 x 100000");
}

TEST_F(MapIoTest, MismatchedRunsAreClearErrors) {
  const std::string path = dir_.File("map.dfmap");
  SaveMapFile(*map_, ContextFor(vocabulary_), path);
  auto expect_error = [&](const MapFileContext& context, auto type_tag,
                          const std::vector<std::string>& words) {
    using ErrorType = decltype(type_tag);
    Map map;
    try {
      LoadMapFile(path, context, &map, nullptr);
      ADD_FAILURE() << "loaded";
    } catch (const ErrorType& e) {
      for (const auto& w : words) {
        EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
      }
    }
    EXPECT_EQ(map.NumKeyFrames(), 0u);
  };
  MapFileContext tfeat = ContextFor(vocabulary_);
  tfeat.descriptor = DescriptorType::kTFeat;
  expect_error(tfeat, ModelError(""), {path, "descriptor type", "orb", "tfeat"});

  const std::unique_ptr<Vocabulary> other = TrainVocabulary(99);
  expect_error(ContextFor(other.get()), ModelError(""), {path, "vocabulary", "hash"});

  MapFileContext camera = ContextFor(vocabulary_);
  camera.camera.fx = 501.25;
  expect_error(camera, SettingsError(""), {path, "camera fx", "500", "501.25"});
  camera = ContextFor(vocabulary_);
  camera.camera.distortion[1] = 0.0;
  expect_error(camera, SettingsError(""), {path, "camera k2"});
  camera = ContextFor(vocabulary_);
  camera.camera.width = 320;
  expect_error(camera, SettingsError(""), {path, "camera width", "640", "320"});
  // A camera without a size yet (taken from the first image) is accepted.
  camera.camera.width = camera.camera.height = 0;
  Map map;
  EXPECT_NO_THROW(LoadMapFile(path, camera, &map, nullptr));

  MapFileContext rgbd = ContextFor(vocabulary_);
  rgbd.sensor = SensorType::kRgbd;
  expect_error(rgbd, SettingsError(""), {path, "sensor", "stereo", "rgbd"});
}

TEST_F(MapIoTest, SavingRefusesExistingFilesUnlessOverwrite) {
  const std::string path = dir_.File("existing.dfmap");
  testing::WriteTextFile(path, "precious");
  EXPECT_THROW(SaveMapFile(*map_, ContextFor(vocabulary_), path), FileError);
  EXPECT_EQ(ReadFileToString(path), "precious");
  SaveMapFile(*map_, ContextFor(vocabulary_), path, /*overwrite=*/true);
  EXPECT_TRUE(ReadFileToString(path) == SerializeMap(*map_, ContextFor(vocabulary_)));
  // No temporary file is left behind.
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_.path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1u);
}

TEST_F(MapIoTest, LoadingNeedsAnEmptyMapAndAnExistingFile) {
  const std::string path = dir_.File("map.dfmap");
  SaveMapFile(*map_, ContextFor(vocabulary_), path);
  Map loaded;
  LoadMapFile(path, ContextFor(vocabulary_), &loaded, nullptr);
  EXPECT_THROW(LoadMapFile(path, ContextFor(vocabulary_), &loaded, nullptr), InvalidArgument);
  Map empty;
  EXPECT_THROW(LoadMapFile(dir_.File("missing.dfmap"), ContextFor(vocabulary_), &empty, nullptr),
               FileError);
}

}  // namespace
}  // namespace dfslam
