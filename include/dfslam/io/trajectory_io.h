// Trajectory files in the three formats the evaluation tools (evo, TUM's scripts, the KITTI
// devkit) read. Poses are world_from_cam (camera or body pose in the world frame).
//
//   TUM:   "t tx ty tz qx qy qz qw" per line, t in seconds, '#' comment lines.
//   EuRoC: CSV "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],
//          q_RS_y [],q_RS_z []"; the reader accepts extra columns (velocities, biases of the
//          ground truth) and ignores them.
//   KITTI: 12 numbers per line, the row-major 3x4 matrix [R | t]; no timestamps (the reader
//          assigns timestamp = line index, or takes them from a times.txt).
//
// Readers throw FileError (missing/unreadable file) and DatasetError (malformed line, wrong
// column count, timestamps not strictly increasing), naming the file and line. Writers print
// enough digits to round-trip exactly and write atomically; they throw FileError.
#ifndef DFSLAM_IO_TRAJECTORY_IO_H_
#define DFSLAM_IO_TRAJECTORY_IO_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/trajectory.h"

namespace dfslam {

enum class TrajectoryFormat { kTum, kEuroc, kKitti };

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format);
void WriteTrajectory(const std::string& path, const Trajectory& trajectory,
                     TrajectoryFormat format);

// By content of the first data line: comma-separated with an integer first field -> EuRoC;
// 8 space-separated numbers -> TUM; 12 -> KITTI. Throws FileError / DatasetError if undecidable.
TrajectoryFormat DetectTrajectoryFormat(const std::string& path);

// "tum" / "euroc" / "kitti" (case-insensitive).
std::optional<TrajectoryFormat> ParseTrajectoryFormat(const std::string& name);
const char* TrajectoryFormatName(TrajectoryFormat format);

// A KITTI poses file with the timestamps of a KITTI times.txt (one per line, same count).
Trajectory ReadKittiTrajectory(const std::string& poses_path, const std::string& times_path);

// Reads a KITTI times.txt: one timestamp in seconds per line, strictly increasing.
std::vector<double> ReadKittiTimes(const std::string& path);

// Text of a trajectory in `format` (what WriteTrajectory writes).
std::string FormatTrajectory(const Trajectory& trajectory, TrajectoryFormat format);

// Conversions between EuRoC nanosecond timestamps and seconds, in extended precision:
// NanosecondsToSeconds gives the nearest double, and NanosecondsToSeconds(SecondsToNanoseconds(t))
// == t for Unix-epoch times. A double resolves only 238 ns at 1.4e9 s, so for such times
// SecondsToNanoseconds(NanosecondsToSeconds(ns)) is within 119 ns of ns (exact below ~1e6 s).
double NanosecondsToSeconds(int64_t ns);
int64_t SecondsToNanoseconds(double seconds);

}  // namespace dfslam

#endif  // DFSLAM_IO_TRAJECTORY_IO_H_
