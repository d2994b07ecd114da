// The image path of the readers: an image of any size and type handed to the System (RGB-D:
// with a depth image of any size and type), either built from raw bytes or decoded from the
// input as an image file by ReadDatasetImage (OpenCV's decoders). A System over a 64x48 camera
// and the tiny vocabulary (fuzz_support.h) is made once; every frame either tracks or is refused
// with a dfslam::Error.
#include <opencv2/core.hpp>

#include "dfslam/io/datasets.h"
#include "dfslam/system/system.h"
#include "fuzz_support.h"

namespace {

constexpr int kTypes[] = {CV_8UC1,  CV_8UC3,  CV_8UC4, CV_16UC1,
                          CV_32FC1, CV_64FC1, CV_8SC1, CV_16UC3};

std::string Settings() {
  return "%YAML:1.0\nCamera.fx: 50.0\nCamera.fy: 50.0\nCamera.cx: 31.5\nCamera.cy: 23.5\n"
         "Camera.k1: 0.0\nCamera.k2: 0.0\nCamera.p1: 0.0\nCamera.p2: 0.0\n"
         "Camera.width: 64\nCamera.height: 48\nCamera.fps: 30.0\nCamera.RGB: 1\nCamera.bf: 4.0\n"
         "ThDepth: 40.0\nDepthMapFactor: 5000.0\nORBextractor.nFeatures: 200\n"
         "ORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 3\nORBextractor.iniThFAST: 20\n"
         "ORBextractor.minThFAST: 7\nSystem.deterministic: 1\n";
}

dfslam::System& TheSystem() {
  static dfslam::System* system = [] {
    dfslam::fuzz::QuietLogging();
    dfslam::SystemOptions options;
    options.settings_path = dfslam::fuzz::WriteInput(Settings(), "image_settings.yaml");
    options.vocabulary_path = dfslam::fuzz::WriteInput(
        dfslam::fuzz::TinyVocabulary(dfslam::DescriptorType::kOrb).Serialize(), "image.dfvoc");
    options.sensor = dfslam::SensorType::kRgbd;
    options.loop_closing = false;
    return new dfslam::System(options);  // lives for the whole process
  }();
  return *system;
}

// An image of `type` and size from two bytes, its pixels the input's bytes repeated.
cv::Mat RawImage(const uint8_t* data, size_t size, uint8_t shape, uint8_t type) {
  // 0 in a nibble: the camera's 64 x 48; otherwise 6 .. 90 x 4 .. 60.
  const int width = (shape & 0x0f) == 0 ? 64 : (shape & 0x0f) * 6;
  const int height = (shape >> 4) == 0 ? 48 : (shape >> 4) * 4;
  cv::Mat image(height, width, kTypes[type % 8]);
  const size_t bytes = image.total() * image.elemSize();
  for (size_t i = 0; i < bytes; ++i) image.data[i] = size > 0 ? data[i % size] : 0;
  return image;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 4) return 0;
  static double timestamp = 0.0;
  dfslam::System& system = TheSystem();
  const uint8_t mode = data[0], shape = data[1], type = data[2], depth_type = data[3];
  data += 4;
  size -= 4;
  timestamp += 0.033;
  cv::Mat image;
  if (mode & 1) {  // a file: a decoding error must name it
    const std::string path = dfslam::fuzz::WriteInput(data, size, "frame.png");
    bool decoded = false;
    dfslam::fuzz::ExpectCleanError(path, [&] {
      image = dfslam::ReadDatasetImage(path, "image");
      decoded = true;
    });
    if (!decoded) return 0;
  } else {
    image = RawImage(data, size, shape, type);
  }
  const cv::Mat depth = RawImage(data, size, mode & 2 ? shape : 0, depth_type);
  // The System does not know files: its refusals name the call ("TrackRGBD: image: ...").
  dfslam::fuzz::ExpectCleanError("TrackRGBD", [&] { system.TrackRGBD(image, depth, timestamp); });
  if ((mode & 0xf0) == 0xf0) system.Reset();
  return 0;
}
