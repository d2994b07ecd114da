// Shared pieces of the libFuzzer harnesses (docs/sanitizers.md, "Fuzzing"): the input written to
// a scratch file (the readers take paths), the rule every harness checks (a bad file is a
// dfslam::Error whose message names the file; anything else escapes and libFuzzer reports it),
// and the small vocabulary, camera and re-sealing that let the .dfvoc / .dfmap harnesses get
// past the checksums into the record parsers.
#ifndef DFSLAM_FUZZ_FUZZ_SUPPORT_H_
#define DFSLAM_FUZZ_FUZZ_SUPPORT_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dfslam/geometry/camera.h"
#include "dfslam/map/map_io.h"
#include "dfslam/util/error.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace dfslam::fuzz {

// This process's scratch folder (under /dev/shm when it exists), created on first use.
const std::string& ScratchDir();

// Writes `bytes` to ScratchDir()/name and returns the path.
std::string WriteInput(const std::string& bytes, const std::string& name);
std::string WriteInput(const uint8_t* data, size_t size, const std::string& name);

// Silences glog below ERROR (a log line per input would dominate the run time).
void QuietLogging();

// Runs `read`. A dfslam::Error is the expected end of a bad input, but its message must name
// `file` (the reader's path or folder); any other exception or a message without the file aborts
// the process, which libFuzzer records as a finding.
template <class Read>
void ExpectCleanError(const std::string& file, Read&& read) {
  try {
    read();
  } catch (const Error& e) {
    if (std::string(e.what()).find(file) == std::string::npos) {
      std::fprintf(stderr, "fuzz: error message does not name %s: %s\n", file.c_str(), e.what());
      std::abort();
    }
  }
}

// A small vocabulary (k = 3, L = 2) trained once per process from seeded random descriptors; the
// map harness loads against it, so a seed map made by make_seeds carries its identity.
const Vocabulary& TinyVocabulary(DescriptorType type);
// The camera and sensor of the seed map (MapFileContext of the map harness).
Camera SeedCamera();
MapFileContext SeedMapContext();

// Makes a .dfvoc image self-consistent again (file_bytes and checksum fields), so that mutated
// inputs reach the structure checks; inputs shorter than the header are left as they are.
void ResealVocabulary(std::string* bytes);
// The same for a .dfmap image (size field at byte 16, FNV-1a 64 in the last 8 bytes).
void ResealMap(std::string* bytes);

}  // namespace dfslam::fuzz

#endif  // DFSLAM_FUZZ_FUZZ_SUPPORT_H_
