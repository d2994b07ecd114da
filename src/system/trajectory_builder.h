// Private helpers of the System: saved trajectories from the tracker's frame records and from
// the map's keyframes.
#ifndef DFSLAM_SRC_SYSTEM_TRAJECTORY_BUILDER_H_
#define DFSLAM_SRC_SYSTEM_TRAJECTORY_BUILDER_H_

#include <optional>
#include <vector>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/geometry/trajectory.h"
#include "dfslam/map/map.h"
#include "dfslam/tracking/tracker.h"

namespace dfslam::system_internal {

// cam_from_world of a recorded frame: cam_from_reference * reference_cam_from_world, where a
// bad (culled) reference is replaced by its spanning-tree parent with
// cam_from_reference * reference->cam_from_parent(), repeated until a live keyframe (ORB-SLAM2
// SaveTrajectoryTUM). nullopt for a record without reference or not in state kOk.
std::optional<Rigid3d> RecordCamFromWorld(const FrameRecord& record);

// world_from_cam of every tracked record, in record order (timestamps as recorded).
Trajectory TrajectoryFromRecords(const std::vector<FrameRecord>& records);

// The map id (KeyFrame::map_id of the live reference) of every pose TrajectoryFromRecords gives,
// in the same order.
std::vector<int> MapIdsFromRecords(const std::vector<FrameRecord>& records);

// world_from_cam of every non-bad keyframe of the map, ordered by timestamp.
Trajectory KeyFrameTrajectoryOf(const Map& map);

}  // namespace dfslam::system_internal

#endif  // DFSLAM_SRC_SYSTEM_TRAJECTORY_BUILDER_H_
