// .dfvoc reader (Vocabulary::LoadAnyType): header, layout and tree checks. Inputs are re-sealed
// (file_bytes and checksum made consistent) so that mutations reach the structure checks; a
// vocabulary that loads is then used (Transform / Quantize / Score) on seeded descriptors.
#include <random>

#include "fuzz_support.h"

namespace {

dfslam::Descriptors Probe(dfslam::DescriptorType type) {
  dfslam::Descriptors d;
  d.type = type;
  std::mt19937 rng(3);
  if (type == dfslam::DescriptorType::kOrb) {
    d.data.create(8, dfslam::kOrbDescriptorBytes, CV_8UC1);
    for (int i = 0; i < d.data.rows * d.data.cols; ++i) d.data.data[i] = rng() & 0xff;
  } else {
    d.data.create(8, dfslam::kTFeatDescriptorDims, CV_32FC1);
    d.data.setTo(1.0f / std::sqrt(128.0f));
    d.data.at<float>(1, 3) = -0.5f;
  }
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dfslam::fuzz::QuietLogging();
  std::string bytes(reinterpret_cast<const char*>(data), size);
  dfslam::fuzz::ResealVocabulary(&bytes);
  const std::string path = dfslam::fuzz::WriteInput(bytes, "input.dfvoc");
  dfslam::fuzz::ExpectCleanError(path, [&] {
    const auto vocabulary = dfslam::Vocabulary::LoadAnyType(path);
    const dfslam::Descriptors probe = Probe(vocabulary->descriptor_type());
    dfslam::BowVector bow;
    dfslam::FeatureVector features;
    vocabulary->Transform(probe, &bow, &features, /*levels_up=*/1);
    vocabulary->Quantize(probe);
    vocabulary->Score(bow, bow);
    for (size_t w = 0; w < vocabulary->size(); w += 1 + vocabulary->size() / 4) {
      vocabulary->WordWeight(static_cast<dfslam::WordId>(w));
    }
  });
  return 0;
}
