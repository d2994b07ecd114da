#include "dfslam/io/map_id_io.h"

#include <cmath>
#include <sstream>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "io/text_util.h"

namespace dfslam {
namespace {
using io_internal::TextLine;
using io_internal::ThrowLineError;

// The id of one data line "<timestamp> <map_id>", after checking its timestamp against `pose`.
int ParseMapIdLine(const std::string& path, const TextLine& line, const TimedPose& pose,
                   bool check_timestamp) {
  const std::vector<std::string> f = io_internal::SplitWhitespace(line.text);
  if (f.size() != 2) {
    ThrowLineError(path, line.number,
                   "expected 2 columns (timestamp map_id), got " + std::to_string(f.size()) +
                       " in '" + line.text + "'");
  }
  const double timestamp = io_internal::FieldAsDouble(path, line, f, 0);
  int map_id = 0;
  if (!io_internal::ParseInt(f[1], &map_id) || map_id < 0) {
    ThrowLineError(path, line.number,
                   "column 2: expected a non-negative integer map id, got '" + f[1] + "'");
  }
  if (check_timestamp && !(std::abs(timestamp - pose.timestamp) <= kMapIdTimestampTolerance)) {
    std::ostringstream problem;
    problem.precision(17);
    problem << "timestamp " << f[0] << " differs from the trajectory's pose at this line ("
            << pose.timestamp << " s) by more than " << kMapIdTimestampTolerance << " s";
    ThrowLineError(path, line.number, problem.str());
  }
  return map_id;
}

}  // namespace

std::vector<int> ReadMapIds(const std::string& path, const Trajectory& trajectory,
                            TrajectoryFormat format) {
  const std::vector<TextLine> lines = io_internal::ReadDataLines(path, "map-id side file");
  const bool check_timestamps = format != TrajectoryFormat::kKitti;
  std::vector<int> map_ids;
  map_ids.reserve(trajectory.size());
  for (const TextLine& line : lines) {
    if (map_ids.size() == trajectory.size()) {
      ThrowLineError(path, line.number,
                     "more entries than the trajectory's " + std::to_string(trajectory.size()) +
                         " poses (one line per pose, in the trajectory's order)");
    }
    map_ids.push_back(ParseMapIdLine(path, line, trajectory[map_ids.size()], check_timestamps));
  }
  if (map_ids.size() != trajectory.size()) {
    const std::string problem = "the file has " + std::to_string(map_ids.size()) +
                                " entries but the trajectory " + std::to_string(trajectory.size()) +
                                " poses (one line per pose)";
    if (lines.empty()) throw DatasetError(DescribeProblem(path, "", "no data lines: " + problem));
    ThrowLineError(path, lines.back().number, "last entry: " + problem);
  }
  return map_ids;
}

std::string FormatMapIds(const Trajectory& trajectory, const std::vector<int>& map_ids) {
  CHECK_EQ(trajectory.size(), map_ids.size());
  std::ostringstream out;
  out << "# timestamp map_id\n";
  for (size_t i = 0; i < trajectory.size(); ++i) {
    CHECK_GE(map_ids[i], 0);
    out << io_internal::FormatFixed(trajectory[i].timestamp, 6) << ' ' << map_ids[i] << '\n';
  }
  return out.str();
}

void WriteMapIds(const std::string& path, const Trajectory& trajectory,
                 const std::vector<int>& map_ids) {
  WriteFileAtomically(path, FormatMapIds(trajectory, map_ids));
}

}  // namespace dfslam
