// The map: owns every keyframe and map point (std::shared_ptr, indexed by id), issues their ids,
// and answers covisibility queries for the keyframe database.
//
//   Map map;
//   auto kf = map.NewKeyFrame(frame);              // id issued, not yet in the map
//   map.AddKeyFrame(kf);
//   auto p = map.NewMapPoint(position, kf);
//   Associate(kf, i, p); map.AddMapPoint(p);
//
// Ids: each Map counts its own keyframe and map point ids from 0, increasing, never reused (not
// even after Clear()), independent of every other Map. Erasing only removes the map's reference:
// objects stay alive (and valid, usually flagged bad) while other threads hold them.
//
// Thread safety: every method may be called from any thread; one mutex guards the containers
// and is never held while calling into a keyframe or point. update_mutex() is the separate,
// coarse lock that loop correction and global BA hold while they move many poses and points;
// the tracker takes it for its map-changing steps so it never sees a half-corrected map
// (ORB-SLAM2 mMutexMapUpdate).
#ifndef DFSLAM_MAP_MAP_H_
#define DFSLAM_MAP_MAP_H_

#include <Eigen/Core>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map_point.h"
#include "dfslam/util/ids.h"
#include "dfslam/vocabulary/keyframe_database.h"

namespace dfslam {

class Map : public CovisibilityProvider {
 public:
  Map() = default;
  Map(const Map&) = delete;
  Map& operator=(const Map&) = delete;

  // Make objects with fresh ids; they are not in the map until Add*.
  std::shared_ptr<KeyFrame> NewKeyFrame(const Frame& frame);
  std::shared_ptr<MapPoint> NewMapPoint(const Eigen::Vector3d& position_in_world,
                                        const std::shared_ptr<KeyFrame>& reference);

  // CHECK-fails on null or on an id this map did not issue. Adding twice is a no-op.
  void AddKeyFrame(const std::shared_ptr<KeyFrame>& keyframe);
  void AddMapPoint(const std::shared_ptr<MapPoint>& point);
  // No-ops for unknown ids.
  void EraseKeyFrame(KeyFrameId id);
  void EraseMapPoint(MapPointId id);

  std::shared_ptr<KeyFrame> GetKeyFrame(KeyFrameId id) const;  // null if absent
  std::shared_ptr<MapPoint> GetMapPoint(MapPointId id) const;  // null if absent
  std::vector<std::shared_ptr<KeyFrame>> KeyFrames() const;    // ordered by id
  std::vector<std::shared_ptr<MapPoint>> MapPoints() const;    // ordered by id
  size_t NumKeyFrames() const;
  size_t NumMapPoints() const;
  // Largest id of a keyframe ever added (kInvalidKeyFrameId before the first).
  KeyFrameId MaxKeyFrameId() const;

  // The points the tracker matched in its local map (for display).
  void SetReferenceMapPoints(std::vector<std::shared_ptr<MapPoint>> points);
  std::vector<std::shared_ptr<MapPoint>> ReferenceMapPoints() const;

  // First keyframes of each map origin (ORB-SLAM2 mvpKeyFrameOrigins).
  void AddKeyFrameOrigin(const std::shared_ptr<KeyFrame>& keyframe);
  std::vector<std::shared_ptr<KeyFrame>> KeyFrameOrigins() const;

  // Counter of big changes (loop closure, global BA), so viewers/trackers can notice them.
  void InformBigChange() { big_changes_.fetch_add(1); }
  int BigChangeIndex() const { return big_changes_.load(); }

  // Multi-map store (ORB-SLAM3's atlas, inside one Map): every keyframe carries the id of the map
  // it belongs to (KeyFrame::map_id). New keyframes join the active map. StartNewMap() makes a
  // new, empty active map (the keyframes of the others stay, inactive: tracking, relocalization
  // and local mapping work on the active map; place recognition may merge an inactive one back)
  // and returns its id; ids count from 0 and are never reused until Clear().
  int active_map_id() const { return active_map_id_.load(); }
  int StartNewMap();
  void SetActiveMap(int map_id);  // map_id must have been issued
  int num_maps_created() const { return next_map_id_.load(); }
  // Merges map `from` into map `into`: every keyframe of `from` gets map id `into` (the caller
  // has moved their poses and points into `into`'s frame), `from`'s origin stops being an origin
  // (KeyFrameOrigins), and `into` becomes active if `from` was. Counted by num_merges().
  void RelabelMap(int from, int into);
  int num_merges() const { return merges_.load(); }
  // Live keyframes of one map, ordered by id.
  std::vector<std::shared_ptr<KeyFrame>> KeyFramesOfMap(int map_id) const;
  size_t NumKeyFramesOfMap(int map_id) const;

  // Drops every keyframe, point, origin and reference point and the multi-map store (back to
  // map 0); id counters keep counting.
  void Clear();

  std::mutex& update_mutex() const { return update_mutex_; }

  // ---- Restoring a saved map (used only by the map file loader, map_io.h) -------------------
  // The ids the next NewKeyFrame / NewMapPoint will issue (the saver writes them).
  KeyFrameId NextKeyFrameId() const;
  MapPointId NextMapPointId() const;
  // Makes a keyframe / map point with a saved id (not yet in the map: Add* it) and raises the
  // id counter past it, so ids issued afterwards never collide. CHECK-fails on an invalid id.
  std::shared_ptr<KeyFrame> RestoreKeyFrame(KeyFrameId id, const KeyFrameRestoreData& data);
  std::shared_ptr<MapPoint> RestoreMapPoint(MapPointId id, KeyFrameId first_keyframe_id,
                                            const Eigen::Vector3d& position_in_world,
                                            const std::shared_ptr<KeyFrame>& reference);
  // Raises (never lowers) the id counters to the saved ones.
  void RestoreNextIds(KeyFrameId next_keyframe_id, MapPointId next_point_id);
  // The multi-map store of a loaded map (active map id, maps made so far).
  void RestoreMaps(int active_map_id, int maps_created);

  // CovisibilityProvider (for the KeyFrameDatabase).
  std::vector<KeyFrameId> BestCovisibles(KeyFrameId id, int n) const override;
  bool IsConnected(KeyFrameId a, KeyFrameId b) const override;

 private:
  mutable std::mutex mutex_;
  mutable std::mutex update_mutex_;
  KeyFrameId next_keyframe_id_ = 0;
  MapPointId next_point_id_ = 0;
  KeyFrameId max_keyframe_id_ = kInvalidKeyFrameId;
  std::map<KeyFrameId, std::shared_ptr<KeyFrame>> keyframes_;
  std::map<MapPointId, std::shared_ptr<MapPoint>> points_;
  std::vector<std::shared_ptr<MapPoint>> reference_points_;
  std::vector<std::shared_ptr<KeyFrame>> origins_;
  std::atomic<int> big_changes_{0};
  std::atomic<int> active_map_id_{0};
  std::atomic<int> next_map_id_{1};
  std::atomic<int> merges_{0};
};

}  // namespace dfslam

#endif  // DFSLAM_MAP_MAP_H_
