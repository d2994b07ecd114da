#include "dfslam/io/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
using io_internal::FieldAsDouble;
using io_internal::FormatDouble;
using io_internal::TextLine;
using io_internal::ThrowLineError;

// Quaternion from the file; rejects (near) zero norms instead of normalising garbage.
Eigen::Quaterniond QuaternionOf(const std::string& path, const TextLine& line, double w, double x,
                                double y, double z) {
  const Eigen::Quaterniond q(w, x, y, z);
  if (!(q.norm() > 1e-6)) ThrowLineError(path, line.number, "quaternion has zero norm");
  return q.normalized();
}

void CheckColumns(const std::string& path, const TextLine& line, size_t got, size_t expected,
                  bool at_least, const std::string& layout) {
  if (at_least ? got >= expected : got == expected) return;
  ThrowLineError(path, line.number,
                 "expected " + std::string(at_least ? "at least " : "") + std::to_string(expected) +
                     " columns (" + layout + "), got " + std::to_string(got));
}

Trajectory ReadTum(const std::string& path) {
  Trajectory trajectory;
  for (const TextLine& line : io_internal::ReadDataLines(path, "TUM trajectory file")) {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    CheckColumns(path, line, f.size(), 8, false, "timestamp tx ty tz qx qy qz qw");
    double v[8];
    for (size_t i = 0; i < 8; ++i) v[i] = FieldAsDouble(path, line, f, i);
    io_internal::RequireIncreasing(path, line,
                                   trajectory.empty() ? 0.0 : trajectory.back().timestamp, v[0],
                                   !trajectory.empty());
    TimedPose pose;
    pose.timestamp = v[0];
    pose.world_from_cam = Rigid3d(QuaternionOf(path, line, v[7], v[4], v[5], v[6]),
                                  Eigen::Vector3d(v[1], v[2], v[3]));
    trajectory.push_back(pose);
  }
  return trajectory;
}

Trajectory ReadEuroc(const std::string& path) {
  Trajectory trajectory;
  int64_t previous_ns = 0;
  for (const TextLine& line : io_internal::ReadDataLines(path, "EuRoC trajectory file")) {
    const std::vector<std::string> f = io_internal::SplitOn(line.text, ',');
    CheckColumns(path, line, f.size(), 8, true, "timestamp [ns], p x y z, q w x y z");
    int64_t ns = 0;
    if (!io_internal::ParseInt64(f[0], &ns) || ns < 0) {
      ThrowLineError(path, line.number,
                     "expected a timestamp in integer nanoseconds, got '" + f[0] + "'");
    }
    if (!trajectory.empty() && ns <= previous_ns) {
      ThrowLineError(path, line.number,
                     "timestamp " + std::to_string(ns) + " ns does not increase (previous " +
                         std::to_string(previous_ns) + ")");
    }
    previous_ns = ns;
    double v[8];
    for (size_t i = 1; i < 8; ++i) v[i] = FieldAsDouble(path, line, f, i);
    TimedPose pose;
    pose.timestamp = NanosecondsToSeconds(ns);
    pose.world_from_cam = Rigid3d(QuaternionOf(path, line, v[4], v[5], v[6], v[7]),
                                  Eigen::Vector3d(v[1], v[2], v[3]));
    trajectory.push_back(pose);
  }
  return trajectory;
}

Trajectory ReadKitti(const std::string& path) {
  Trajectory trajectory;
  for (const TextLine& line : io_internal::ReadDataLines(path, "KITTI poses file")) {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    CheckColumns(path, line, f.size(), 12, false, "row-major 3x4 matrix [R | t]");
    Eigen::Matrix<double, 3, 4> m;
    for (int i = 0; i < 12; ++i)
      m(i / 4, i % 4) = FieldAsDouble(path, line, f, static_cast<size_t>(i));
    const Eigen::Matrix3d r = m.leftCols<3>();
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
        r.determinant() < 0.0) {
      ThrowLineError(path, line.number, "the left 3x3 block is not a rotation matrix");
    }
    TimedPose pose;
    pose.timestamp = static_cast<double>(trajectory.size());
    pose.world_from_cam = Rigid3d::FromMatrix3x4(m);
    trajectory.push_back(pose);
  }
  return trajectory;
}

std::string FormatTum(const Trajectory& trajectory) {
  std::ostringstream out;
  out << "# timestamp tx ty tz qx qy qz qw\n";
  for (const TimedPose& p : trajectory) {
    const Eigen::Vector3d& t = p.world_from_cam.translation;
    const Eigen::Quaterniond& q = p.world_from_cam.rotation;
    out << io_internal::FormatFixed(p.timestamp, 6) << ' ' << FormatDouble(t.x()) << ' '
        << FormatDouble(t.y()) << ' ' << FormatDouble(t.z()) << ' ' << FormatDouble(q.x()) << ' '
        << FormatDouble(q.y()) << ' ' << FormatDouble(q.z()) << ' ' << FormatDouble(q.w()) << '\n';
  }
  return out.str();
}

std::string FormatEuroc(const Trajectory& trajectory) {
  std::ostringstream out;
  out << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
         "q_RS_z []\n";
  for (const TimedPose& p : trajectory) {
    const Eigen::Vector3d& t = p.world_from_cam.translation;
    const Eigen::Quaterniond& q = p.world_from_cam.rotation;
    out << SecondsToNanoseconds(p.timestamp) << ',' << FormatDouble(t.x()) << ','
        << FormatDouble(t.y()) << ',' << FormatDouble(t.z()) << ',' << FormatDouble(q.w()) << ','
        << FormatDouble(q.x()) << ',' << FormatDouble(q.y()) << ',' << FormatDouble(q.z()) << '\n';
  }
  return out.str();
}

std::string FormatKitti(const Trajectory& trajectory) {
  std::ostringstream out;
  for (const TimedPose& p : trajectory) {
    const Eigen::Matrix<double, 3, 4> m = p.world_from_cam.ToMatrix3x4();
    for (int i = 0; i < 12; ++i) out << (i ? " " : "") << FormatDouble(m(i / 4, i % 4));
    out << '\n';
  }
  return out.str();
}

}  // namespace

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return ReadTum(path);
    case TrajectoryFormat::kEuroc:
      return ReadEuroc(path);
    case TrajectoryFormat::kKitti:
      return ReadKitti(path);
  }
  return {};
}

std::string FormatTrajectory(const Trajectory& trajectory, TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return FormatTum(trajectory);
    case TrajectoryFormat::kEuroc:
      return FormatEuroc(trajectory);
    case TrajectoryFormat::kKitti:
      return FormatKitti(trajectory);
  }
  return {};
}

void WriteTrajectory(const std::string& path, const Trajectory& trajectory,
                     TrajectoryFormat format) {
  WriteFileAtomically(path, FormatTrajectory(trajectory, format));
}

TrajectoryFormat DetectTrajectoryFormat(const std::string& path) {
  const std::vector<TextLine> lines = io_internal::ReadDataLines(path, "trajectory file");
  if (lines.empty()) {
    throw DatasetError(
        DescribeProblem(path, "", "cannot detect the trajectory format: no data lines"));
  }
  const TextLine& line = lines.front();
  if (line.text.find(',') != std::string::npos) {
    const std::vector<std::string> f = io_internal::SplitOn(line.text, ',');
    int64_t ns = 0;
    if (f.size() >= 8 && io_internal::ParseInt64(f[0], &ns)) return TrajectoryFormat::kEuroc;
  } else {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    if (f.size() == 8) return TrajectoryFormat::kTum;
    if (f.size() == 12) return TrajectoryFormat::kKitti;
  }
  ThrowLineError(path, line.number,
                 "cannot detect the trajectory format: expected 8 space-separated numbers (TUM), "
                 "12 (KITTI) or comma-separated values starting with integer nanoseconds (EuRoC)");
}

std::optional<TrajectoryFormat> ParseTrajectoryFormat(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (lower == "tum") return TrajectoryFormat::kTum;
  if (lower == "euroc") return TrajectoryFormat::kEuroc;
  if (lower == "kitti") return TrajectoryFormat::kKitti;
  return std::nullopt;
}

const char* TrajectoryFormatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kEuroc:
      return "euroc";
    case TrajectoryFormat::kKitti:
      return "kitti";
  }
  return "unknown";
}

std::vector<double> ReadKittiTimes(const std::string& path) {
  std::vector<double> times;
  for (const TextLine& line : io_internal::ReadDataLines(path, "KITTI times file")) {
    const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
    CheckColumns(path, line, f.size(), 1, false, "timestamp in seconds");
    const double t = FieldAsDouble(path, line, f, 0);
    io_internal::RequireIncreasing(path, line, times.empty() ? 0.0 : times.back(), t,
                                   !times.empty());
    times.push_back(t);
  }
  return times;
}

Trajectory ReadKittiTrajectory(const std::string& poses_path, const std::string& times_path) {
  Trajectory trajectory = ReadKitti(poses_path);
  const std::vector<double> times = ReadKittiTimes(times_path);
  if (times.size() != trajectory.size()) {
    throw DatasetError(DescribeProblem(poses_path, "",
                                       std::to_string(trajectory.size()) + " poses but " +
                                           times_path + " has " + std::to_string(times.size()) +
                                           " timestamps"));
  }
  for (size_t i = 0; i < times.size(); ++i) trajectory[i].timestamp = times[i];
  return trajectory;
}

double NanosecondsToSeconds(int64_t ns) {
  // Long double division then one rounding to double: the nearest double to ns / 1e9 on x86-64
  // (80-bit) and aarch64 (128-bit).
  return static_cast<double>(static_cast<long double>(ns) / 1e9L);
}

int64_t SecondsToNanoseconds(double seconds) {
  return static_cast<int64_t>(std::llround(static_cast<long double>(seconds) * 1e9L));
}

}  // namespace dfslam
