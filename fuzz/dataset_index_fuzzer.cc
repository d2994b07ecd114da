// Dataset index and calibration readers: TUM rgb.txt / association files, EuRoC cam0 data.csv
// (through EurocReader on a scratch mav0/ folder) and sensor.yaml, KITTI times.txt (through
// KittiReader on a scratch sequence folder). The first byte picks the reader.
#include <filesystem>

#include "dfslam/io/datasets.h"
#include "fuzz_support.h"

namespace {

// A scratch folder holding `file` (relative) with the input, and the empty folders next to it.
std::string Layout(const uint8_t* data, size_t size, const std::string& root,
                   const std::string& file, const std::string& empty_dir) {
  const std::string dir = dfslam::fuzz::ScratchDir() + "/" + root;
  std::filesystem::create_directories(std::filesystem::path(dir + "/" + file).parent_path());
  if (!empty_dir.empty()) std::filesystem::create_directories(dir + "/" + empty_dir);
  dfslam::fuzz::WriteInput(data, size, root + "/" + file);
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  if (size == 0) return 0;
  const int choice = data[0] % 6;
  ++data;
  --size;
  if (choice <= 1) {
    const std::string path = dfslam::fuzz::WriteInput(data, size, "rgb.txt");
    dfslam::fuzz::ExpectCleanError(path, [&] {
      if (choice == 0) dfslam::ReadTumFileList(path);
      if (choice == 1) dfslam::ReadTumAssociations(path);
    });
  } else if (choice <= 3) {
    const std::string path = dfslam::fuzz::WriteInput(data, size, "sensor.yaml");
    dfslam::fuzz::ExpectCleanError(path, [&] {
      if (choice == 2) dfslam::ReadEurocCameraSensor(path);
      if (choice == 3) dfslam::ReadEurocBodyFromSensor(path);
    });
  } else if (choice == 4) {
    const std::string dir = Layout(data, size, "euroc", "mav0/cam0/data.csv", "mav0/cam0/data");
    dfslam::fuzz::ExpectCleanError(dir, [&] { dfslam::EurocReader reader(dir, false); });
  } else {
    const std::string dir = Layout(data, size, "kitti", "times.txt", "image_0");
    dfslam::fuzz::ExpectCleanError(dir, [&] { dfslam::KittiReader reader(dir, false); });
  }
  return 0;
}
