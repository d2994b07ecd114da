// Trajectory readers: TUM, EuRoC CSV and KITTI poses (ReadTrajectory), format detection, KITTI
// times.txt and poses + times (ReadKittiTrajectory). The first byte picks the reader.
#include "dfslam/io/trajectory_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  if (size == 0) return 0;
  const int choice = data[0] % 6;
  const std::string path = dfslam::fuzz::WriteInput(data + 1, size - 1, "trajectory.txt");
  dfslam::fuzz::ExpectCleanError(path, [&] {
    switch (choice) {
      case 0:
        dfslam::ReadTrajectory(path, dfslam::TrajectoryFormat::kTum);
        break;
      case 1:
        dfslam::ReadTrajectory(path, dfslam::TrajectoryFormat::kEuroc);
        break;
      case 2:
        dfslam::ReadTrajectory(path, dfslam::TrajectoryFormat::kKitti);
        break;
      case 3:
        dfslam::ReadTrajectory(path, dfslam::DetectTrajectoryFormat(path));
        break;
      case 4:
        dfslam::ReadKittiTimes(path);
        break;
      default: {
        // The same text as poses and as times: only a count match gets past the first checks.
        dfslam::ReadKittiTrajectory(path, path);
      }
    }
  });
  return 0;
}
