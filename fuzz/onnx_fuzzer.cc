// ONNX model reader: the protobuf wire parser (onnx_model.cc) and the TFeat graph checks
// (ParseTFeatOnnx), on the bytes in memory.
#include "dfslam/feature/tfeat_model.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const std::string path = "fuzz_input.onnx";
  dfslam::fuzz::ExpectCleanError(path, [&] { dfslam::ParseTFeatOnnx(bytes, path); });
  return 0;
}
