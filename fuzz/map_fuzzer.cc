// .dfmap reader (LoadMapFile) against the seed context (fuzz_support.h): preamble, header,
// keyframe and map point records, reference checks, the rebuilt map and keyframe database.
// Inputs are re-sealed (size field and checksum) so that mutations reach the record parsers.
#include "dfslam/map/map.h"
#include "dfslam/vocabulary/keyframe_database.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  std::string bytes(reinterpret_cast<const char*>(data), size);
  dfslam::fuzz::ResealMap(&bytes);
  const std::string path = dfslam::fuzz::WriteInput(bytes, "input.dfmap");
  const dfslam::MapFileContext context = dfslam::fuzz::SeedMapContext();
  dfslam::fuzz::ExpectCleanError(path, [&] {
    dfslam::Map map;
    dfslam::KeyFrameDatabase database(context.vocabulary->size());
    dfslam::LoadMapFile(path, context, &map, &database);
  });
  return 0;
}
