// The TFeat training patch file (.dfpatch, ReadPatchDataset in tools/make_patches/).
#include "fuzz_support.h"
#include "make_patches/patch_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  const std::string path = dfslam::fuzz::WriteInput(data, size, "input.dfpatch");
  dfslam::fuzz::ExpectCleanError(path, [&] { dfslam::ReadPatchDataset(path); });
  return 0;
}
