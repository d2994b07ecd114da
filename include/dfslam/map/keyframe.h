// A keyframe: a Frame promoted into the map, with its id issued by the Map, a pose that the
// optimisers refine, keypoint -> map point associations, a node in the covisibility graph and
// in the spanning tree, and a BoW vector for the keyframe database.
//
// Ownership (docs/map.md): the Map owns keyframes through std::shared_ptr. A keyframe holds
// strong references to its map points and to its spanning-tree parent (so a bad keyframe's
// pose can always be chained to a live parent, as trajectory saving needs); every other link
// to a keyframe (covisibility, children, loop edges, map point observations) is a weak_ptr, so
// there are no reference cycles and dropping the Map frees everything nobody else holds.
// The immutable image data (FrameFeatures) is shared with the Frame it was made from.
//
// Thread safety: every method may be called from any thread. Three mutexes, as ORB-SLAM2:
//   pose mutex        - cam_from_world and the camera centre;
//   features mutex    - the map point associations;
//   connections mutex - covisibility weights, ordered covisibles, spanning tree, loop edges,
//                       the bad / not-erase flags;
//   bow mutex         - BoW / feature vector.
// A method holds at most one of its own mutexes at a time and never holds one while calling
// another keyframe or a map point, so there is no lock order to respect. Structural edits
// (UpdateConnections, SetBadFlag) should come from one thread at a time (local mapping, or loop
// closing while it holds Map::update_mutex()); concurrent readers are always safe.
#ifndef DFSLAM_MAP_KEYFRAME_H_
#define DFSLAM_MAP_KEYFRAME_H_

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/frame_features.h"
#include "dfslam/util/ids.h"
#include "dfslam/vocabulary/bow_vector.h"

namespace dfslam {

class Map;
class MapPoint;
class Vocabulary;

// Only the Map can make one, so only the Map issues keyframe and map point ids.
class MapIdKey {
 private:
  MapIdKey() {}
  friend class Map;
};

// Edges of the covisibility graph need at least this many shared map points (ORB-SLAM2: 15).
constexpr int kDefaultCovisibilityMinWeight = 15;

// What a saved keyframe needs besides its id (map_io.h restores keyframes from files).
struct KeyFrameRestoreData {
  uint64_t frame_index = 0;
  double timestamp = 0.0;
  SensorType sensor = SensorType::kMonocular;
  std::shared_ptr<const FrameFeatures> features;  // required
  Rigid3d cam_from_world;
};

class KeyFrame : public std::enable_shared_from_this<KeyFrame> {
 public:
  // Use Map::NewKeyFrame. The frame must have a pose; its map points, pose and BoW (if
  // computed) are copied, its FrameFeatures shared.
  KeyFrame(MapIdKey, KeyFrameId id, const Frame& frame);
  // Use Map::RestoreKeyFrame (map loading): no map points, no BoW, no links yet.
  KeyFrame(MapIdKey, KeyFrameId id, const KeyFrameRestoreData& data);
  KeyFrame(const KeyFrame&) = delete;
  KeyFrame& operator=(const KeyFrame&) = delete;

  // Immutable data (no locking).
  KeyFrameId id() const { return id_; }
  uint64_t frame_index() const { return frame_index_; }
  double timestamp() const { return timestamp_; }
  SensorType sensor() const { return sensor_; }
  const FrameFeatures& features() const { return *features_; }
  const Camera& camera() const { return features_->camera(); }
  int size() const { return features_->size(); }

  // The map (of the Map's multi-map store) this keyframe belongs to: set by Map::NewKeyFrame to
  // the active map, changed when its map is merged into another (Map::RelabelMap). Any thread.
  int map_id() const { return map_id_.load(); }
  void SetMapId(int map_id) { map_id_.store(map_id); }
  // Product of the scales of the map merges that moved this keyframe (1 until then): poses
  // stored relative to it before a merge (the tracker's frame records) are rescaled with it.
  double map_scale() const { return map_scale_.load(); }
  void SetMapScale(double scale) { map_scale_.store(scale); }

  // Pose.
  void SetPose(const Rigid3d& cam_from_world);
  Rigid3d cam_from_world() const;
  Rigid3d world_from_cam() const;
  Eigen::Vector3d CameraCenter() const;
  // World point behind keypoint i at its depth; nullopt without depth.
  std::optional<Eigen::Vector3d> UnprojectStereo(int i) const;
  // Median depth (camera z) of the associated map points (ORB-SLAM2 ComputeSceneMedianDepth
  // with q = 2); -1 without points.
  double SceneMedianDepth() const;

  // Map point associations (features mutex). Index i is a keypoint index. These edit only the
  // keyframe side: use Associate() (map_point.h) to link both ways.
  void AddMapPoint(int i, std::shared_ptr<MapPoint> point);
  void EraseMapPointMatch(int i);
  void EraseMapPointMatch(const MapPoint& point);  // every index holding `point`
  void ReplaceMapPointMatch(int i, std::shared_ptr<MapPoint> point);
  std::shared_ptr<MapPoint> GetMapPoint(int i) const;
  std::vector<std::shared_ptr<MapPoint>> MapPointMatches() const;  // one per keypoint, may be null
  // Distinct non-bad associated points, ordered by id.
  std::vector<std::shared_ptr<MapPoint>> MapPoints() const;
  // Points (non-bad) observed by at least min_observations keyframes (0: all).
  int TrackedMapPoints(int min_observations) const;

  // Covisibility graph (connections mutex). UpdateConnections counts the map points this keyframe
  // shares with every other keyframe, stores every count as a weight (here and, symmetrically,
  // in the other keyframe) and keeps as covisibility edges the keyframes with weight >= min_weight,
  // or the single best one if none reaches it. On the first call that finds an older (smaller id)
  // keyframe sharing points, the older one sharing the most (ties: smaller id) becomes the
  // spanning-tree parent (ORB-SLAM2 takes the best covisible; at insertion all are older).
  void UpdateConnections(int min_weight = kDefaultCovisibilityMinWeight);
  void AddConnection(const std::shared_ptr<KeyFrame>& other, int weight);
  void EraseConnection(KeyFrameId other);
  // Edges, most shared points first (ties: smaller id first).
  std::vector<std::shared_ptr<KeyFrame>> OrderedCovisibles() const;
  std::vector<std::shared_ptr<KeyFrame>> BestCovisibles(int n) const;
  std::vector<std::shared_ptr<KeyFrame>> CovisiblesByWeight(int min_weight) const;
  // Every keyframe sharing at least one point (not only edges), ordered by id.
  std::vector<std::shared_ptr<KeyFrame>> ConnectedKeyFrames() const;
  std::vector<KeyFrameId> OrderedCovisibleIds() const;
  // Shared map points with `other` as last counted; 0 if unconnected.
  int Weight(KeyFrameId other) const;

  // Spanning tree and loop edges (connections mutex).
  std::shared_ptr<KeyFrame> parent() const;
  void ChangeParent(const std::shared_ptr<KeyFrame>& parent);
  void AddChild(const std::shared_ptr<KeyFrame>& child);
  void EraseChild(KeyFrameId child);
  std::vector<std::shared_ptr<KeyFrame>> Children() const;  // ordered by id
  bool HasChild(KeyFrameId child) const;
  void AddLoopEdge(const std::shared_ptr<KeyFrame>& other);
  std::vector<std::shared_ptr<KeyFrame>> LoopEdges() const;  // ordered by id

  // Bad flag. SetNotErase protects the keyframe (loop closing uses it while it works);
  // SetErase lifts the protection and carries out a SetBadFlag requested meanwhile.
  void SetNotErase();
  void SetErase();
  // Culls the keyframe: unless protected or the spanning-tree root (no parent), erases it from
  // its covisibles and its map points, reconnects its children to the best covisible parent
  // candidate (its parent, then re-parented siblings, as ORB-SLAM2), remembers cam_from_parent
  // and marks it bad. Returns true if it is now bad. The caller then removes it from the Map
  // (Map::EraseKeyFrame) and the keyframe database.
  bool SetBadFlag();
  bool IsBad() const;
  // This keyframe's pose relative to its parent when it was culled.
  Rigid3d cam_from_parent() const;

  // ---- Saving and restoring (map_io.h only) ----
  // Edge threshold of the last UpdateConnections, and whether the first connection (which
  // picks the spanning-tree parent) is still to come.
  int covisibility_min_weight() const;
  bool awaits_first_connection() const;
  // Replaces every covisibility weight (keyframe, shared points) and the edge threshold, and
  // re-sorts the edges; touches no other keyframe (the loader restores each side itself).
  void RestoreConnections(const std::vector<std::pair<std::shared_ptr<KeyFrame>, int>>& weights,
                          int min_weight);
  // Sets the spanning-tree parent (may be null), children and loop edges as saved, without
  // touching the other keyframes; loop edges protect the keyframe as AddLoopEdge does.
  void RestoreTree(const std::shared_ptr<KeyFrame>& parent,
                   const std::vector<std::shared_ptr<KeyFrame>>& children,
                   const std::vector<std::shared_ptr<KeyFrame>>& loop_edges,
                   bool awaits_first_connection);

  // BoW for the keyframe database (bow mutex). ComputeBow is a no-op when already computed
  // (e.g. copied from the Frame).
  void ComputeBow(const Vocabulary& vocabulary, int levels_up = kDefaultFeatureVectorLevelsUp);
  bool HasBow() const;
  BowVector bow() const;
  FeatureVector feature_vector() const;

 private:
  struct Link {
    std::weak_ptr<KeyFrame> keyframe;
    int weight = 0;
  };
  void UpdateBestCovisiblesLocked();
  void ReparentChildren(const std::shared_ptr<KeyFrame>& parent,
                        std::vector<std::shared_ptr<KeyFrame>> remaining);

  const KeyFrameId id_;
  const uint64_t frame_index_;
  const double timestamp_;
  const SensorType sensor_;
  const std::shared_ptr<const FrameFeatures> features_;
  std::atomic<int> map_id_{0};
  std::atomic<double> map_scale_{1.0};

  mutable std::mutex mutex_pose_;
  Rigid3d cam_from_world_;
  Rigid3d world_from_cam_;

  mutable std::mutex mutex_features_;
  std::vector<std::shared_ptr<MapPoint>> map_points_;

  mutable std::mutex mutex_connections_;
  std::map<KeyFrameId, Link> weights_;   // everything sharing >= 1 point
  std::vector<KeyFrameId> ordered_ids_;  // edges, best first
  std::vector<std::weak_ptr<KeyFrame>> ordered_;
  std::vector<int> ordered_weights_;
  int min_weight_ = kDefaultCovisibilityMinWeight;
  bool first_connection_ = true;
  std::shared_ptr<KeyFrame> parent_;
  std::map<KeyFrameId, std::weak_ptr<KeyFrame>> children_;
  std::map<KeyFrameId, std::weak_ptr<KeyFrame>> loop_edges_;
  bool not_erase_ = false;
  bool to_be_erased_ = false;
  bool bad_ = false;
  Rigid3d cam_from_parent_;

  mutable std::mutex mutex_bow_;
  bool has_bow_ = false;
  BowVector bow_;
  FeatureVector feature_vector_;
};

}  // namespace dfslam

#endif  // DFSLAM_MAP_KEYFRAME_H_
