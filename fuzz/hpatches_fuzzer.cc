// HPatches homography files H_1_k (ReadHPatchesHomography, tools/hpatches_homography.h).
#include "fuzz_support.h"
#include "hpatches_homography.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dfslam::fuzz::WriteInput(data, size, "H_1_2");
  dfslam::fuzz::ExpectCleanError(path, [&] { dfslam::ReadHPatchesHomography(path); });
  return 0;
}
