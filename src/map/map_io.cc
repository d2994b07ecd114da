// Map file writer and reader (format: docs/map_format.md). The reader parses the whole file
// into plain records and checks every reference before it creates a single keyframe, so a bad
// file leaves the map and the database untouched.
#include "dfslam/map/map_io.h"

#include <cstring>
#include <filesystem>
#include <unordered_set>
#include <utility>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "map/map_io_bytes.h"

namespace dfslam {

using map_io_internal::ByteWriter;
using map_io_internal::Fnv1a64;

namespace {

static_assert(sizeof(double) == 8 && sizeof(float) == 4, "IEEE-754 sizes expected");

// Offset of the file size in the preamble: magic (8), version (4), reserved (4), size (8).
constexpr size_t kFileSizeOffset = 16;
// Offset of the next keyframe / map point ids: preamble 24, descriptor 5, sensor 1, vocabulary
// 32, camera 96.
constexpr size_t kNextIdsOffset = 158;
constexpr size_t kChecksumBytes = 8;

bool IsLittleEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// ---- Writing ----------------------------------------------------------------------------------

void PutCamera(const Camera& c, ByteWriter* w) {
  w->Put<int32_t>(c.width);
  w->Put<int32_t>(c.height);
  for (double v : {c.fx, c.fy, c.cx, c.cy}) w->Put(v);
  for (double v : c.distortion) w->Put(v);
  w->Put(c.bf);
  w->Put(c.depth_map_factor);
}

void PutKeyPoint(const cv::KeyPoint& kp, ByteWriter* w) {
  for (float v : {kp.pt.x, kp.pt.y, kp.size, kp.angle, kp.response}) w->Put(v);
  w->Put<int32_t>(kp.octave);
  w->Put<int32_t>(kp.class_id);
}

void PutPose(const Rigid3d& pose, ByteWriter* w) {
  const Eigen::Vector4d q = pose.rotation.coeffs();  // x, y, z, w
  for (int i = 0; i < 4; ++i) w->Put(q[i]);
  for (int i = 0; i < 3; ++i) w->Put(pose.translation[i]);
}

void PutDescriptorRows(const Descriptors& d, ByteWriter* w) {
  w->Put<uint8_t>(static_cast<uint8_t>(d.type));
  w->Put<uint64_t>(static_cast<uint64_t>(d.data.rows));
  const size_t row_bytes = static_cast<size_t>(d.data.cols) * d.data.elemSize();
  for (int r = 0; r < d.data.rows; ++r) w->PutBytes(d.data.ptr(r), row_bytes);
}

void PutIds(const std::vector<KeyFrameId>& ids, ByteWriter* w) {
  w->Put<uint64_t>(ids.size());
  for (KeyFrameId id : ids) w->Put<uint64_t>(id);
}

// The keyframes and points a file holds: live (in the map, not bad).
struct LiveSet {
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  std::vector<std::shared_ptr<MapPoint>> points;
  // Each point's reference keyframe as collected (another thread may change it meanwhile).
  std::vector<KeyFrameId> point_references;
  std::unordered_set<KeyFrameId> keyframe_ids;
  std::unordered_set<MapPointId> point_ids;
};

LiveSet CollectLive(const Map& map) {
  LiveSet live;
  for (auto& kf : map.KeyFrames()) {
    if (kf->IsBad()) continue;
    live.keyframe_ids.insert(kf->id());
    live.keyframes.push_back(std::move(kf));
  }
  for (auto& p : map.MapPoints()) {
    if (p->IsBad()) continue;
    const std::shared_ptr<KeyFrame> ref = p->reference_keyframe();
    if (ref == nullptr || live.keyframe_ids.count(ref->id()) == 0) continue;
    live.point_ids.insert(p->id());
    live.point_references.push_back(ref->id());
    live.points.push_back(std::move(p));
  }
  return live;
}

std::vector<KeyFrameId> LiveIds(const std::vector<std::shared_ptr<KeyFrame>>& keyframes,
                                const LiveSet& live) {
  std::vector<KeyFrameId> ids;
  for (const auto& kf : keyframes) {
    if (live.keyframe_ids.count(kf->id()) > 0) ids.push_back(kf->id());
  }
  return ids;
}

void PutKeyFrame(const KeyFrame& kf, const LiveSet& live, ByteWriter* w) {
  const FrameFeatures& f = kf.features();
  w->Put<uint64_t>(kf.id());
  w->Put<uint64_t>(kf.frame_index());
  w->Put(kf.timestamp());
  w->Put<uint8_t>(static_cast<uint8_t>(kf.sensor()));
  PutPose(kf.cam_from_world(), w);
  PutCamera(f.camera(), w);
  w->Put<int32_t>(f.grid_cols());
  w->Put<int32_t>(f.grid_rows());
  w->Put<uint64_t>(f.level_scales().size());
  for (double s : f.level_scales()) w->Put(s);
  const std::vector<std::shared_ptr<MapPoint>> matches = kf.MapPointMatches();
  w->Put<uint64_t>(static_cast<uint64_t>(f.size()));
  for (int i = 0; i < f.size(); ++i) {
    PutKeyPoint(f.keypoints()[i], w);
    PutKeyPoint(f.undistorted(i), w);
    w->Put(f.right_x(i));
    w->Put(f.depth(i));
    const auto& p = matches[static_cast<size_t>(i)];
    w->Put<uint64_t>(p != nullptr && live.point_ids.count(p->id()) > 0 ? p->id()
                                                                       : kInvalidMapPointId);
  }
  PutDescriptorRows(f.descriptors(), w);
  // Graph: covisibility weights, spanning tree, loop edges.
  w->Put<int32_t>(kf.covisibility_min_weight());
  w->Put<uint8_t>(kf.awaits_first_connection() ? 1 : 0);
  const std::shared_ptr<KeyFrame> parent = kf.parent();
  const bool parent_live = parent != nullptr && live.keyframe_ids.count(parent->id()) > 0;
  if (parent != nullptr && !parent_live) {
    LOG(WARNING) << "map file: keyframe " << kf.id() << " has a culled parent; saved as a root";
  }
  w->Put<uint64_t>(parent_live ? parent->id() : kInvalidKeyFrameId);
  PutIds(LiveIds(kf.Children(), live), w);
  PutIds(LiveIds(kf.LoopEdges(), live), w);
  std::vector<std::pair<KeyFrameId, int>> weights;
  for (const auto& other : kf.ConnectedKeyFrames()) {
    if (live.keyframe_ids.count(other->id()) > 0) weights.emplace_back(other->id(), 0);
  }
  for (auto& [id, weight] : weights) weight = kf.Weight(id);
  w->Put<uint64_t>(weights.size());
  for (const auto& [id, weight] : weights) {
    w->Put<uint64_t>(id);
    w->Put<int32_t>(weight);
  }
}

// Returns the number of observations written.
size_t PutMapPoint(const MapPoint& p, KeyFrameId reference, const LiveSet& live, ByteWriter* w) {
  w->Put<uint64_t>(p.id());
  w->Put<uint64_t>(p.first_keyframe_id());
  w->Put<uint64_t>(reference);
  const Eigen::Vector3d position = p.position(), normal = p.normal();
  for (int i = 0; i < 3; ++i) w->Put(position[i]);
  for (int i = 0; i < 3; ++i) w->Put(normal[i]);
  w->Put(p.MinDistance());
  w->Put(p.MaxDistance());
  w->Put<int32_t>(p.visible());
  w->Put<int32_t>(p.found());
  PutDescriptorRows(p.descriptor(), w);
  std::vector<Observation> observations;
  for (auto& obs : p.Observations()) {
    if (live.keyframe_ids.count(obs.keyframe->id()) > 0) observations.push_back(std::move(obs));
  }
  w->Put<uint64_t>(observations.size());
  for (const Observation& obs : observations) {
    w->Put<uint64_t>(obs.keyframe->id());
    w->Put<int32_t>(obs.index);
  }
  return observations.size();
}

void PutHeader(const Map& map, const MapFileContext& context, const LiveSet& live, ByteWriter* w) {
  w->PutBytes(kMapFileMagic, 8);
  w->Put<uint32_t>(kMapFileVersion);
  w->Put<uint32_t>(0);  // reserved
  w->Put<uint64_t>(0);  // file size, filled in at the end
  w->Put<uint8_t>(static_cast<uint8_t>(context.descriptor));
  w->Put<uint32_t>(static_cast<uint32_t>(DescriptorCols(context.descriptor)));
  w->Put<uint8_t>(static_cast<uint8_t>(context.sensor));
  const VocabularyIdentity v = IdentifyVocabulary(*context.vocabulary);
  w->Put<uint64_t>(v.words);
  w->Put<uint64_t>(v.nodes);
  w->Put<int32_t>(v.branching);
  w->Put<int32_t>(v.depth);
  w->Put<uint64_t>(v.hash);
  PutCamera(context.camera, w);
  w->Put<uint64_t>(map.NextKeyFrameId());
  w->Put<uint64_t>(map.NextMapPointId());
  w->Put<uint64_t>(live.keyframes.size());
  w->Put<uint64_t>(live.points.size());
}

}  // namespace

VocabularyIdentity IdentifyVocabulary(const Vocabulary& vocabulary) {
  VocabularyIdentity id;
  id.words = vocabulary.size();
  id.nodes = vocabulary.num_nodes();
  id.branching = vocabulary.branching();
  id.depth = vocabulary.depth();
  const std::string image = vocabulary.Serialize();
  id.hash = Fnv1a64(image.data(), image.size());
  return id;
}

namespace {

// The file image and, when `summary` is not null, what it holds (counted from the same snapshot).
std::string Serialize(const Map& map, const MapFileContext& context, MapFileSummary* summary) {
  CHECK(IsLittleEndian()) << "map files are written little-endian";
  if (context.vocabulary == nullptr) {
    throw InvalidArgument(DescribeProblem("", "MapFileContext.vocabulary", "is null"));
  }
  const LiveSet live = CollectLive(map);
  for (const auto& kf : live.keyframes) {
    if (kf->features().descriptor_type() != context.descriptor) {
      throw InvalidArgument(DescribeProblem(
          "", "keyframe " + std::to_string(kf->id()),
          std::string("has ") + DescriptorTypeName(kf->features().descriptor_type()) +
              " descriptors, the run uses " + DescriptorTypeName(context.descriptor)));
    }
  }
  ByteWriter w;
  PutHeader(map, context, live, &w);
  for (const auto& kf : live.keyframes) PutKeyFrame(*kf, live, &w);
  size_t observations = 0;
  for (size_t i = 0; i < live.points.size(); ++i) {
    observations += PutMapPoint(*live.points[i], live.point_references[i], live, &w);
  }
  PutIds(LiveIds(map.KeyFrameOrigins(), live), &w);
  // Version 2: the multi-map store (docs/map_format.md).
  w.Put<int32_t>(map.active_map_id());
  w.Put<int32_t>(map.num_maps_created());
  for (const auto& kf : live.keyframes) w.Put<int32_t>(kf->map_id());
  // Version 3: the descriptor model (docs/map_format.md).
  w.Put<uint64_t>(context.model_hash);
  w.Put<uint64_t>(context.model_path.size());
  w.PutBytes(context.model_path.data(), context.model_path.size());
  w.PutAt<uint64_t>(kFileSizeOffset, w.size() + kChecksumBytes);
  w.Put<uint64_t>(Fnv1a64(w.bytes().data(), w.size()));
  if (summary != nullptr) {
    summary->num_keyframes = live.keyframes.size();
    summary->num_map_points = live.points.size();
    summary->num_observations = observations;
    std::memcpy(&summary->next_keyframe_id, &w.bytes()[kNextIdsOffset], 8);
    std::memcpy(&summary->next_point_id, &w.bytes()[kNextIdsOffset + 8], 8);
    summary->bytes = w.size();
    summary->camera = context.camera;
  }
  return std::move(w.bytes());
}

}  // namespace

std::string SerializeMap(const Map& map, const MapFileContext& context) {
  return Serialize(map, context, nullptr);
}

MapFileSummary SaveMapFile(const Map& map, const MapFileContext& context, const std::string& path,
                           bool overwrite) {
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(path, ec)) {
    throw FileError(DescribeProblem(path, "",
                                    "exists; refusing to overwrite the map file "
                                    "(pass overwrite to replace it)"));
  }
  MapFileSummary summary;
  WriteFileAtomically(path, Serialize(map, context, &summary));
  LOG(INFO) << "Saved map " << path << ": " << summary.num_keyframes << " keyframes, "
            << summary.num_map_points << " points, " << summary.bytes << " bytes";
  return summary;
}

}  // namespace dfslam
