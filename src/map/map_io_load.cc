// Map file reader (format: docs/map_format.md): one bulk read, preamble and checksum checks,
// then every record parsed into plain structs and every reference checked before the map is
// touched, then the map restored with its saved ids and links.
#include <cmath>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "dfslam/map/map_io.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "map/map_io_bytes.h"

namespace dfslam {

using map_io_internal::ByteReader;
using map_io_internal::Fnv1a64;

namespace {

constexpr size_t kPreambleBytes = 24;
constexpr size_t kChecksumBytes = 8;
// Smallest encodings of the repeated records, for the count checks.
constexpr size_t kMinKeyFrameBytes = 200;
constexpr size_t kMinPointBytes = 100;
constexpr size_t kKeyPointRecordBytes = 2 * 28 + 2 * 8 + 8;  // 2 keypoints, right_x, depth, point
constexpr size_t kIdBytes = 8;
constexpr size_t kIdWeightBytes = 12;

struct KeyFrameRecord {
  KeyFrameId id = kInvalidKeyFrameId;
  KeyFrameRestoreData data;
  std::vector<MapPointId> points;  // per keypoint; kInvalidMapPointId for none
  int min_weight = kDefaultCovisibilityMinWeight;
  bool awaits_first_connection = true;
  KeyFrameId parent = kInvalidKeyFrameId;
  std::vector<KeyFrameId> children, loop_edges;
  std::vector<std::pair<KeyFrameId, int>> weights;
};

struct PointRecord {
  MapPointId id = kInvalidMapPointId;
  KeyFrameId first_keyframe = kInvalidKeyFrameId;
  KeyFrameId reference = kInvalidKeyFrameId;
  Eigen::Vector3d position, normal;
  double min_distance = 0.0, max_distance = 0.0;
  int visible = 0, found = 0;
  Descriptors descriptor;
  std::vector<std::pair<KeyFrameId, int>> observations;
};

struct Header {
  DescriptorType descriptor = DescriptorType::kOrb;
  SensorType sensor = SensorType::kMonocular;
  VocabularyIdentity vocabulary;
  Camera camera;
  KeyFrameId next_keyframe_id = 0;
  MapPointId next_point_id = 0;
  uint64_t num_keyframes = 0, num_points = 0;
};

std::string Num(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

std::string Hex(uint64_t v) {
  std::ostringstream s;
  s << "0x" << std::hex << std::setw(16) << std::setfill('0') << v;
  return s.str();
}

// ---- Reading primitives -----------------------------------------------------------------------

Camera GetCamera(ByteReader* r) {
  Camera c;
  c.width = r->Get<int32_t>("camera width");
  c.height = r->Get<int32_t>("camera height");
  c.fx = r->Get<double>("camera fx");
  c.fy = r->Get<double>("camera fy");
  c.cx = r->Get<double>("camera cx");
  c.cy = r->Get<double>("camera cy");
  for (double& d : c.distortion) d = r->Get<double>("camera distortion");
  c.bf = r->Get<double>("camera bf");
  c.depth_map_factor = r->Get<double>("camera depth_map_factor");
  return c;
}

cv::KeyPoint GetKeyPoint(ByteReader* r) {
  cv::KeyPoint kp;
  kp.pt.x = r->Get<float>("keypoint x");
  kp.pt.y = r->Get<float>("keypoint y");
  kp.size = r->Get<float>("keypoint size");
  kp.angle = r->Get<float>("keypoint angle");
  kp.response = r->Get<float>("keypoint response");
  kp.octave = r->Get<int32_t>("keypoint octave");
  kp.class_id = r->Get<int32_t>("keypoint class_id");
  for (const float v : {kp.pt.x, kp.pt.y, kp.size, kp.angle, kp.response}) {
    if (!std::isfinite(v)) {
      r->Fail("keypoint", "has a non-finite coordinate, size, angle or response");
    }
  }
  return kp;
}

Rigid3d GetPose(ByteReader* r, const char* what) {
  double q[4], t[3];
  for (double& v : q) v = r->Get<double>(what);
  for (double& v : t) v = r->Get<double>(what);
  Rigid3d pose;  // assigned, not constructed: the constructor would re-normalise (not bit-exact)
  pose.rotation.coeffs() << q[0], q[1], q[2], q[3];
  pose.translation << t[0], t[1], t[2];
  const double norm = pose.rotation.norm();
  if (!(std::abs(norm - 1.0) < 1e-6) || !pose.translation.allFinite()) {
    r->Fail(what, "is not a rigid transform (|q| = " + Num(norm) + ")");
  }
  return pose;
}

Descriptors GetDescriptors(ByteReader* r, DescriptorType expected, const char* what) {
  Descriptors d;
  const uint8_t type = r->Get<uint8_t>(what);
  if (type != static_cast<uint8_t>(expected)) {
    r->Fail(what, "descriptor type " + std::to_string(type) + " differs from the header's " +
                      std::to_string(static_cast<int>(expected)));
  }
  d.type = expected;
  const size_t row_bytes =
      static_cast<size_t>(DescriptorCols(expected)) * (IsBinaryDescriptor(expected) ? 1 : 4);
  const uint64_t rows = r->GetCount(what, row_bytes);
  d.data.create(static_cast<int>(rows), DescriptorCols(expected), DescriptorMatType(expected));
  if (rows > 0) r->GetBytes(d.data.data, rows * row_bytes, what);
  return d;
}

std::vector<KeyFrameId> GetIds(ByteReader* r, const char* what) {
  std::vector<KeyFrameId> ids(r->GetCount(what, kIdBytes));
  for (auto& id : ids) id = r->Get<uint64_t>(what);
  return ids;
}

std::vector<std::pair<uint64_t, int>> GetIdInts(ByteReader* r, const char* what) {
  std::vector<std::pair<uint64_t, int>> out(r->GetCount(what, kIdWeightBytes));
  for (auto& [id, v] : out) {
    id = r->Get<uint64_t>(what);
    v = r->Get<int32_t>(what);
  }
  return out;
}

// ---- Records ----------------------------------------------------------------------------------

std::shared_ptr<const FrameFeatures> GetFeatures(ByteReader* r, DescriptorType descriptor,
                                                 std::vector<MapPointId>* points) {
  const Camera camera = GetCamera(r);
  FrameOptions options;
  options.grid_cols = r->Get<int32_t>("keyframe grid_cols");
  options.grid_rows = r->Get<int32_t>("keyframe grid_rows");
  std::vector<double> scales(r->GetCount("keyframe level scales", 8));
  for (double& s : scales) s = r->Get<double>("keyframe level scale");
  const uint64_t n = r->GetCount("keyframe keypoints", kKeyPointRecordBytes);
  Features features;
  std::vector<cv::KeyPoint> undistorted(n);
  std::vector<double> right_x(n), depth(n);
  features.keypoints.resize(n);
  points->resize(n);
  for (uint64_t i = 0; i < n; ++i) {
    features.keypoints[i] = GetKeyPoint(r);
    undistorted[i] = GetKeyPoint(r);
    right_x[i] = r->Get<double>("keypoint right_x");
    depth[i] = r->Get<double>("keypoint depth");
    (*points)[i] = r->Get<uint64_t>("keypoint map point");
  }
  features.descriptors = GetDescriptors(r, descriptor, "keyframe descriptors");
  if (static_cast<uint64_t>(features.descriptors.size()) != n) {
    r->Fail("keyframe descriptors", std::to_string(features.descriptors.size()) + " rows for " +
                                        std::to_string(n) + " keypoints");
  }
  std::shared_ptr<const FrameFeatures> out;
  try {
    out = std::make_shared<const FrameFeatures>(features, camera, std::move(scales),
                                                std::move(right_x), std::move(depth), options);
  } catch (const InvalidArgument& e) {
    r->Fail("keyframe features", e.what());
  }
  // The undistorted keypoints are recomputed from the camera; a different value means the file
  // does not describe what it claims (a build with other floating-point code may differ in ulps).
  for (uint64_t i = 0; i < n; ++i) {
    const cv::KeyPoint& a = out->undistorted(static_cast<int>(i));
    const cv::KeyPoint& b = undistorted[i];
    if (!(std::abs(a.pt.x - b.pt.x) < 1e-3f && std::abs(a.pt.y - b.pt.y) < 1e-3f)) {
      r->Fail("undistorted keypoint " + std::to_string(i),
              "does not match its distorted keypoint under the saved camera");
    }
  }
  return out;
}

KeyFrameRecord GetKeyFrame(ByteReader* r, DescriptorType descriptor) {
  KeyFrameRecord k;
  k.id = r->Get<uint64_t>("keyframe id");
  k.data.frame_index = r->Get<uint64_t>("keyframe frame index");
  k.data.timestamp = r->Get<double>("keyframe timestamp");
  const uint8_t sensor = r->Get<uint8_t>("keyframe sensor");
  if (sensor > static_cast<uint8_t>(SensorType::kRgbd)) {
    r->Fail("keyframe sensor", "unknown value " + std::to_string(sensor));
  }
  k.data.sensor = static_cast<SensorType>(sensor);
  k.data.cam_from_world = GetPose(r, "keyframe cam_from_world");
  k.data.features = GetFeatures(r, descriptor, &k.points);
  k.min_weight = r->Get<int32_t>("keyframe covisibility min weight");
  k.awaits_first_connection = r->Get<uint8_t>("keyframe first-connection flag") != 0;
  k.parent = r->Get<uint64_t>("keyframe parent");
  k.children = GetIds(r, "keyframe children");
  k.loop_edges = GetIds(r, "keyframe loop edges");
  k.weights = GetIdInts(r, "keyframe covisibility weights");
  return k;
}

PointRecord GetPoint(ByteReader* r, DescriptorType descriptor) {
  PointRecord p;
  p.id = r->Get<uint64_t>("map point id");
  p.first_keyframe = r->Get<uint64_t>("map point first keyframe");
  p.reference = r->Get<uint64_t>("map point reference keyframe");
  for (int i = 0; i < 3; ++i) p.position[i] = r->Get<double>("map point position");
  for (int i = 0; i < 3; ++i) p.normal[i] = r->Get<double>("map point normal");
  p.min_distance = r->Get<double>("map point min distance");
  p.max_distance = r->Get<double>("map point max distance");
  p.visible = r->Get<int32_t>("map point visible");
  p.found = r->Get<int32_t>("map point found");
  p.descriptor = GetDescriptors(r, descriptor, "map point descriptor");
  if (p.descriptor.size() > 1) r->Fail("map point descriptor", "more than one row");
  p.observations = GetIdInts(r, "map point observations");
  return p;
}

// ---- Header checks ----------------------------------------------------------------------------

// The preamble's version field (the caller has checked the preamble's length).
uint32_t FileVersion(const std::string& bytes) {
  uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  return version;
}

void CheckPreamble(const std::string& path, const std::string& bytes) {
  if (bytes.size() < kPreambleBytes + kChecksumBytes) {
    throw FileError(DescribeProblem(
        path, "",
        "is " + std::to_string(bytes.size()) + " bytes, too short for a map file (truncated)"));
  }
  if (std::memcmp(bytes.data(), kMapFileMagic, 8) != 0) {
    throw FileError(DescribeProblem(path, "magic", "is not a dfslam map file (no DFSLAMAP)"));
  }
  const uint32_t version = FileVersion(bytes);
  if (version < kOldestMapFileVersion || version > kMapFileVersion) {
    throw FileError(DescribeProblem(path, "version",
                                    "is " + std::to_string(version) + ", this build reads " +
                                        std::to_string(kOldestMapFileVersion) + " to " +
                                        std::to_string(kMapFileVersion)));
  }
  uint64_t size = 0;
  std::memcpy(&size, bytes.data() + 16, 8);
  if (size != bytes.size()) {
    throw FileError(DescribeProblem(path, "file size",
                                    "the header says " + std::to_string(size) +
                                        " bytes, the file has " + std::to_string(bytes.size()) +
                                        " (truncated or corrupt)"));
  }
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - kChecksumBytes, kChecksumBytes);
  const uint64_t computed = Fnv1a64(bytes.data(), bytes.size() - kChecksumBytes);
  if (stored != computed) {
    throw FileError(DescribeProblem(
        path, "checksum",
        "stored " + Hex(stored) + ", computed " + Hex(computed) + " (file corrupt)"));
  }
}

void CheckCameraField(const std::string& path, const std::string& field, double saved,
                      double current) {
  const double tolerance = 1e-9 * std::max(1.0, std::max(std::abs(saved), std::abs(current)));
  if (!(std::abs(saved - current) <= tolerance)) {
    throw SettingsError(DescribeProblem(
        path, "camera " + field,
        "the map was saved with " + Num(saved) + ", the current camera has " + Num(current)));
  }
}

void CheckCamera(const std::string& path, const Camera& saved, const Camera& current) {
  if (current.width > 0 || current.height > 0) {
    CheckCameraField(path, "width", saved.width, current.width);
    CheckCameraField(path, "height", saved.height, current.height);
  }
  CheckCameraField(path, "fx", saved.fx, current.fx);
  CheckCameraField(path, "fy", saved.fy, current.fy);
  CheckCameraField(path, "cx", saved.cx, current.cx);
  CheckCameraField(path, "cy", saved.cy, current.cy);
  const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int i = 0; i < 5; ++i) {
    CheckCameraField(path, names[i], saved.distortion[i], current.distortion[i]);
  }
  CheckCameraField(path, "bf", saved.bf, current.bf);
  CheckCameraField(path, "depth_map_factor", saved.depth_map_factor, current.depth_map_factor);
}

std::string Describe(const VocabularyIdentity& v) {
  return std::to_string(v.words) + " words, " + std::to_string(v.nodes) +
         " nodes, k=" + std::to_string(v.branching) + " L=" + std::to_string(v.depth) + ", hash " +
         Hex(v.hash);
}

// `context` null: the file is only inspected (ReadMapFileForInspection), nothing to agree with.
Header GetHeader(ByteReader* r, const MapFileContext* context) {
  const std::string& path = r->file();
  for (int i = 0; i < 3; ++i) r->Get<uint64_t>("preamble");  // magic, version, size: checked
  Header h;
  const uint8_t descriptor = r->Get<uint8_t>("descriptor type");
  if (descriptor > static_cast<uint8_t>(DescriptorType::kOnnx)) {
    r->Fail("descriptor type", "unknown value " + std::to_string(descriptor));
  }
  h.descriptor = static_cast<DescriptorType>(descriptor);
  const uint32_t cols = r->Get<uint32_t>("descriptor size");
  if (cols != static_cast<uint32_t>(DescriptorCols(h.descriptor))) {
    r->Fail("descriptor size", std::to_string(cols) + " does not fit the descriptor type");
  }
  if (context != nullptr && h.descriptor != context->descriptor) {
    throw ModelError(DescribeProblem(
        path, "descriptor type",
        std::string("the map holds ") + DescriptorTypeName(h.descriptor) +
            " descriptors, the run uses " + DescriptorTypeName(context->descriptor)));
  }
  const uint8_t sensor = r->Get<uint8_t>("sensor");
  if (sensor > static_cast<uint8_t>(SensorType::kRgbd)) {
    r->Fail("sensor", "unknown value " + std::to_string(sensor));
  }
  h.sensor = static_cast<SensorType>(sensor);
  if (context != nullptr && h.sensor != context->sensor) {
    throw SettingsError(DescribeProblem(path, "sensor",
                                        std::string("the map was built with ") +
                                            SensorTypeName(h.sensor) + ", the run uses " +
                                            SensorTypeName(context->sensor)));
  }
  h.vocabulary.words = r->Get<uint64_t>("vocabulary words");
  h.vocabulary.nodes = r->Get<uint64_t>("vocabulary nodes");
  h.vocabulary.branching = r->Get<int32_t>("vocabulary k");
  h.vocabulary.depth = r->Get<int32_t>("vocabulary L");
  h.vocabulary.hash = r->Get<uint64_t>("vocabulary hash");
  h.camera = GetCamera(r);
  h.next_keyframe_id = r->Get<uint64_t>("next keyframe id");
  h.next_point_id = r->Get<uint64_t>("next map point id");
  h.num_keyframes = r->GetCount("keyframe count", kMinKeyFrameBytes);
  h.num_points = r->GetCount("map point count", kMinPointBytes);
  if (context == nullptr) return h;
  const VocabularyIdentity current = IdentifyVocabulary(*context->vocabulary);
  if (h.vocabulary.words != current.words || h.vocabulary.nodes != current.nodes ||
      h.vocabulary.branching != current.branching || h.vocabulary.depth != current.depth ||
      h.vocabulary.hash != current.hash) {
    throw ModelError(DescribeProblem(path, "vocabulary",
                                     "the map was built with another vocabulary (" +
                                         Describe(h.vocabulary) + ") than the current one (" +
                                         Describe(current) + ")"));
  }
  CheckCamera(path, h.camera, context->camera);
  return h;
}

// ---- Reference checks -------------------------------------------------------------------------

struct ParsedMap {
  Header header;
  std::vector<KeyFrameRecord> keyframes;
  std::vector<PointRecord> points;
  std::vector<KeyFrameId> origins;
  // Multi-map store (version 2; version 1 files hold one map, id 0).
  int active_map = 0;
  int maps_created = 1;
  std::vector<int> map_ids;  // one per keyframe record
  // Descriptor model (version 3; 0 and "" in older files).
  uint64_t model_hash = 0;
  std::string model_path;
};

// Version 3's model section: the ONNX file hash and path of the run that saved the map.
void GetModel(ByteReader* r, ParsedMap* m) {
  m->model_hash = r->Get<uint64_t>("model hash");
  const uint64_t length = r->GetCount("model path length", 1);
  m->model_path.resize(length);
  r->GetBytes(m->model_path.data(), length, "model path");
}

// A map that records a model must have been made by the run's model.
void CheckModel(const std::string& path, const ParsedMap& m, const MapFileContext& context) {
  if (m.model_hash == 0 || m.model_hash == context.model_hash) return;
  throw ModelError(DescribeProblem(path, "model",
                                   "the map was built with the descriptors of model '" +
                                       m.model_path + "' (hash " + Hex(m.model_hash) +
                                       "), the run uses model '" + context.model_path + "' (hash " +
                                       Hex(context.model_hash) + ")"));
}

// Version 2's multi-map section: active map, maps created, one map id per keyframe record.
void GetMaps(ByteReader* r, ParsedMap* m) {
  m->active_map = r->Get<int32_t>("active map id");
  m->maps_created = r->Get<int32_t>("maps created");
  // Every map id is issued once; ids above the keyframe count + 1 cannot come from a run.
  const int64_t max_maps = static_cast<int64_t>(m->keyframes.size()) + 1;
  if (m->maps_created < 1 || m->maps_created > max_maps) {
    r->Fail("maps created", std::to_string(m->maps_created) + " outside [1, " +
                                std::to_string(max_maps) + "]");
  }
  if (m->active_map < 0 || m->active_map >= m->maps_created) {
    r->Fail("active map id", std::to_string(m->active_map) + " is not a map of the file");
  }
  m->map_ids.reserve(m->keyframes.size());
  for (size_t i = 0; i < m->keyframes.size(); ++i) {
    const int32_t id = r->Get<int32_t>("keyframe map id");
    if (id < 0 || id >= m->maps_created) {
      r->Fail("keyframe map id", std::to_string(id) + " is not a map of the file");
    }
    m->map_ids.push_back(id);
  }
}

void CheckReferences(const std::string& path, const ParsedMap& m) {
  auto fail = [&path](const std::string& what, const std::string& problem) {
    throw FileError(DescribeProblem(path, what, problem + " (file corrupt)"));
  };
  std::unordered_map<KeyFrameId, int> sizes;  // keyframe -> keypoints
  for (const auto& k : m.keyframes) {
    if (k.id >= m.header.next_keyframe_id) fail("keyframe id", "not below the next id");
    if (!sizes.emplace(k.id, k.data.features->size()).second) {
      fail("keyframe " + std::to_string(k.id), "appears twice");
    }
  }
  std::unordered_set<MapPointId> points;
  for (const auto& p : m.points) {
    if (p.id >= m.header.next_point_id) fail("map point id", "not below the next id");
    if (!points.insert(p.id).second) fail("map point " + std::to_string(p.id), "appears twice");
  }
  auto require_kf = [&](KeyFrameId id, const std::string& what) {
    if (sizes.count(id) == 0) fail(what, "refers to keyframe " + std::to_string(id) + ", absent");
  };
  for (const auto& k : m.keyframes) {
    const std::string name = "keyframe " + std::to_string(k.id);
    for (MapPointId id : k.points) {
      if (id != kInvalidMapPointId && points.count(id) == 0) {
        fail(name + " map points", "refers to map point " + std::to_string(id) + ", absent");
      }
    }
    if (k.parent != kInvalidKeyFrameId) require_kf(k.parent, name + " parent");
    for (KeyFrameId id : k.children) require_kf(id, name + " children");
    for (KeyFrameId id : k.loop_edges) require_kf(id, name + " loop edges");
    for (const auto& [id, w] : k.weights) require_kf(id, name + " covisibility");
  }
  for (const auto& p : m.points) {
    const std::string name = "map point " + std::to_string(p.id);
    require_kf(p.reference, name + " reference keyframe");
    for (const auto& [id, index] : p.observations) {
      require_kf(id, name + " observations");
      if (index < 0 || index >= sizes[id]) {
        fail(name + " observations", "keypoint index " + std::to_string(index) + " outside " +
                                         "keyframe " + std::to_string(id));
      }
    }
  }
  for (KeyFrameId id : m.origins) require_kf(id, "keyframe origins");
}

ParsedMap Parse(const std::string& path, const std::string& bytes, const MapFileContext* context) {
  CheckPreamble(path, bytes);
  ByteReader r(path, bytes.data(), bytes.size() - kChecksumBytes);
  ParsedMap m;
  m.header = GetHeader(&r, context);
  m.keyframes.reserve(m.header.num_keyframes);
  for (uint64_t i = 0; i < m.header.num_keyframes; ++i) {
    m.keyframes.push_back(GetKeyFrame(&r, m.header.descriptor));
  }
  m.points.reserve(m.header.num_points);
  for (uint64_t i = 0; i < m.header.num_points; ++i) {
    m.points.push_back(GetPoint(&r, m.header.descriptor));
  }
  m.origins = GetIds(&r, "keyframe origins");
  if (FileVersion(bytes) >= 2) GetMaps(&r, &m);
  if (FileVersion(bytes) >= 3) GetModel(&r, &m);
  if (r.remaining() != 0) {
    r.Fail("end of data", std::to_string(r.remaining()) + " unexpected bytes before the checksum");
  }
  CheckReferences(path, m);
  if (context != nullptr) CheckModel(path, m, *context);
  return m;
}

// ---- Building the map -------------------------------------------------------------------------

void Build(const ParsedMap& m, Map* map) {
  std::unordered_map<KeyFrameId, std::shared_ptr<KeyFrame>> keyframes;
  std::unordered_map<MapPointId, std::shared_ptr<MapPoint>> points;
  for (const auto& k : m.keyframes) keyframes[k.id] = map->RestoreKeyFrame(k.id, k.data);
  for (const auto& p : m.points) {
    auto point = map->RestoreMapPoint(p.id, p.first_keyframe, p.position, keyframes[p.reference]);
    point->RestoreState(p.normal, p.min_distance, p.max_distance, p.descriptor, p.visible, p.found);
    for (const auto& [kf, index] : p.observations) point->AddObservation(keyframes[kf], index);
    points[p.id] = std::move(point);
  }
  auto lookup = [&keyframes](const std::vector<KeyFrameId>& ids) {
    std::vector<std::shared_ptr<KeyFrame>> out;
    out.reserve(ids.size());
    for (KeyFrameId id : ids) out.push_back(keyframes[id]);
    return out;
  };
  for (const auto& k : m.keyframes) {
    const std::shared_ptr<KeyFrame>& kf = keyframes[k.id];
    for (size_t i = 0; i < k.points.size(); ++i) {
      if (k.points[i] != kInvalidMapPointId)
        kf->AddMapPoint(static_cast<int>(i), points[k.points[i]]);
    }
    std::vector<std::pair<std::shared_ptr<KeyFrame>, int>> weights;
    for (const auto& [id, w] : k.weights) weights.emplace_back(keyframes[id], w);
    kf->RestoreConnections(weights, k.min_weight);
    kf->RestoreTree(k.parent == kInvalidKeyFrameId ? nullptr : keyframes[k.parent],
                    lookup(k.children), lookup(k.loop_edges), k.awaits_first_connection);
  }
  for (size_t i = 0; i < m.keyframes.size() && i < m.map_ids.size(); ++i) {
    keyframes[m.keyframes[i].id]->SetMapId(m.map_ids[i]);
  }
  map->RestoreMaps(m.active_map, m.maps_created);
  for (const auto& k : m.keyframes) map->AddKeyFrame(keyframes[k.id]);
  for (const auto& p : m.points) map->AddMapPoint(points[p.id]);
  for (const auto& kf : lookup(m.origins)) map->AddKeyFrameOrigin(kf);
  map->RestoreNextIds(m.header.next_keyframe_id, m.header.next_point_id);
}

}  // namespace

MapFileSummary LoadMapFile(const std::string& path, const MapFileContext& context, Map* map,
                           KeyFrameDatabase* database) {
  CHECK(map != nullptr);
  if (context.vocabulary == nullptr) {
    throw InvalidArgument(DescribeProblem(path, "MapFileContext.vocabulary", "is null"));
  }
  if (map->NumKeyFrames() > 0 || map->NumMapPoints() > 0) {
    throw InvalidArgument(DescribeProblem(path, "", "loading needs an empty map"));
  }
  RequireFile(path, "map file");
  const std::string bytes = ReadFileToString(path);
  const ParsedMap parsed = Parse(path, bytes, &context);
  Build(parsed, map);
  MapFileSummary summary;
  for (const auto& kf : map->KeyFrames()) {
    kf->ComputeBow(*context.vocabulary);
    if (database != nullptr) database->Add(kf->id(), kf->bow());
  }
  summary.num_keyframes = parsed.keyframes.size();
  summary.num_map_points = parsed.points.size();
  for (const auto& p : parsed.points) summary.num_observations += p.observations.size();
  summary.next_keyframe_id = map->NextKeyFrameId();
  summary.next_point_id = map->NextMapPointId();
  summary.bytes = bytes.size();
  summary.camera = parsed.header.camera;
  LOG(INFO) << "Loaded map " << path << ": " << summary.num_keyframes << " keyframes, "
            << summary.num_map_points << " points";
  return summary;
}

MapFileInspection ReadMapFileForInspection(const std::string& path, Map* map) {
  CHECK(map != nullptr);
  if (map->NumKeyFrames() > 0 || map->NumMapPoints() > 0) {
    throw InvalidArgument(DescribeProblem(path, "", "loading needs an empty map"));
  }
  RequireFile(path, "map file");
  const std::string bytes = ReadFileToString(path);
  const ParsedMap parsed = Parse(path, bytes, nullptr);
  Build(parsed, map);
  MapFileInspection inspection;
  inspection.descriptor = parsed.header.descriptor;
  inspection.sensor = parsed.header.sensor;
  inspection.model_hash = parsed.model_hash;
  inspection.model_path = parsed.model_path;
  inspection.camera = parsed.header.camera;
  inspection.bytes = bytes.size();
  return inspection;
}

}  // namespace dfslam
