// The map-id side file of a trajectory written by a run with several maps (docs/datasets.md,
// "Map-id side files"): which map each pose of the trajectory file belongs to. Each map has its
// own world frame (and, monocular, its own scale), so the evaluation aligns each map separately.
//
//   # timestamp map_id
//   1305031102.175304 0
//   1305031102.211214 0
//   1305031109.475337 1
//
// One data line per pose of the trajectory, in the same order; '#' comment lines and blank lines
// are ignored. The timestamp is the pose's, in seconds (for a KITTI trajectory, the frame's
// timestamp from times.txt); map_id is a non-negative integer.
#ifndef DFSLAM_IO_MAP_ID_IO_H_
#define DFSLAM_IO_MAP_ID_IO_H_

#include <string>
#include <vector>

#include "dfslam/geometry/trajectory.h"
#include "dfslam/io/trajectory_io.h"

namespace dfslam {

// Largest |timestamp in the side file - timestamp of the trajectory's pose| accepted (seconds).
inline constexpr double kMapIdTimestampTolerance = 1e-6;

// The map id of every pose of `trajectory` (read from a file of `format`), from the side file at
// `path`. The timestamps are checked against the trajectory's unless `format` is kKitti (KITTI
// pose files have none; the reader numbers the poses). Throws FileError (missing or unreadable
// file) and DatasetError naming the file and line: a malformed line, a negative or non-integer
// id, a timestamp that differs from the pose's by more than kMapIdTimestampTolerance, or more or
// fewer lines than the trajectory has poses.
std::vector<int> ReadMapIds(const std::string& path, const Trajectory& trajectory,
                            TrajectoryFormat format);

// The side file's text for `trajectory` and its `map_ids` (same size; CHECK-fails otherwise),
// timestamps written to round-trip exactly; WriteMapIds writes it atomically (FileError).
std::string FormatMapIds(const Trajectory& trajectory, const std::vector<int>& map_ids);
void WriteMapIds(const std::string& path, const Trajectory& trajectory,
                 const std::vector<int>& map_ids);

}  // namespace dfslam

#endif  // DFSLAM_IO_MAP_ID_IO_H_
