// Settings YAML reader (LoadSettings): cv::FileStorage parsing plus dfslam's key, type and range
// checks, for each sensor and for the sensor read from the file.
#include <optional>

#include "dfslam/io/settings.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  if (size == 0) return 0;
  // The first byte picks the sensor the run asks for (none, mono, stereo, RGB-D).
  const int choice = data[0] % 4;
  const std::string path = dfslam::fuzz::WriteInput(data + 1, size - 1, "settings.yaml");
  std::optional<dfslam::SensorType> sensor;
  if (choice > 0) sensor = static_cast<dfslam::SensorType>(choice - 1);
  dfslam::fuzz::ExpectCleanError(path, [&] { dfslam::LoadSettings(path, sensor); });
  return 0;
}
