// Realism check: rendered frames must give FAST corner counts (ORB-SLAM's thresholds 20 and 7)
// and a gradient-magnitude distribution in the range of real EuRoC frames. The real numbers are
// committed in tests/data/realism_reference.txt (with how they were measured and the tolerance
// band); this test renders frames from the suite and compares.
#include "dfslam/synth/realism.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "dfslam/synth/sequence.h"
#include "testing/test_support.h"
#include "tests/synth/synth_test_util.h"

namespace dfslam::synth {
namespace {

// key -> numbers of tests/data/realism_reference.txt.
std::map<std::string, std::vector<double>> ReadReference() {
  const std::string path = dfslam::testing::SourceDir() + "/tests/data/realism_reference.txt";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::map<std::string, std::vector<double>> ref;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string key;
    ss >> key;
    double v;
    while (ss >> v) ref[key].push_back(v);
  }
  return ref;
}

struct Band {
  double fast20_lo, fast20_hi, fast7_lo, fast7_hi;
  double p50_lo, p50_hi, p90_lo, p90_hi, p99_lo, p99_hi;
  double frame_min_fast7;
};

Band MakeBand(const std::map<std::string, std::vector<double>>& ref) {
  const double fl = ref.at("band_fast").at(0), fh = ref.at("band_fast").at(1);
  const double gl = ref.at("band_gradient").at(0), gh = ref.at("band_gradient").at(1);
  const double f20 = ref.at("fast20").at(0), f7 = ref.at("fast7").at(0);
  const double p50 = ref.at("grad_p50").at(0), p90 = ref.at("grad_p90").at(0),
               p99 = ref.at("grad_p99").at(0);
  return {fl * f20,
          fh * f20,
          fl * f7,
          fh * f7,
          gl * p50,
          gh * p50,
          gl * p90,
          gh * p90,
          gl * p99,
          gh * p99,
          ref.at("frame_min_fast7").at(0) * f7};
}

class Realism : public ::testing::TestWithParam<std::string> {};

TEST_P(Realism, RenderedFramesAreInTheRangeOfRealFrames) {
  const auto ref = ReadReference();
  ASSERT_FALSE(ref.empty());
  const Band band = MakeBand(ref);
  const SyntheticSequence& seq = testing::CachedSequence(GetParam());
  const Camera& cam = seq.spec().camera;
  const double area_scale = (752.0 * 480.0) / (cam.width * cam.height);
  std::vector<ImageStatistics> stats;
  const int samples = 6;
  for (int k = 0; k < samples; ++k) {
    const int i = (k * seq.num_frames()) / samples + 3;
    ImageStatistics s = ComputeImageStatistics(seq.RenderFrame(i).image);
    s.fast20 = static_cast<int>(std::lround(s.fast20 * area_scale));
    s.fast7 = static_cast<int>(std::lround(s.fast7 * area_scale));
    EXPECT_GE(s.fast7, band.frame_min_fast7)
        << GetParam() << " frame " << i << ": " << FormatStatistics(s);
    stats.push_back(s);
  }
  const ImageStatistics m = MeanStatistics(stats);
  const std::string what = GetParam() + " (mean of " + std::to_string(samples) +
                           " frames, counts per 752x480): " + FormatStatistics(m);
  std::printf("[realism] %s\n", what.c_str());
  EXPECT_GE(m.fast20, band.fast20_lo) << what;
  EXPECT_LE(m.fast20, band.fast20_hi) << what;
  EXPECT_GE(m.fast7, band.fast7_lo) << what;
  EXPECT_LE(m.fast7, band.fast7_hi) << what;
  EXPECT_GE(m.gradient_p50, band.p50_lo) << what;
  EXPECT_LE(m.gradient_p50, band.p50_hi) << what;
  EXPECT_GE(m.gradient_p90, band.p90_lo) << what;
  EXPECT_LE(m.gradient_p90, band.p90_hi) << what;
  EXPECT_GE(m.gradient_p99, band.p99_lo) << what;
  EXPECT_LE(m.gradient_p99, band.p99_hi) << what;
}

// The sequences without deliberate degradations (blur, exposure jumps) of both camera types.
INSTANTIATE_TEST_SUITE_P(Suite, Realism,
                         ::testing::Values("tum_handheld", "tum_loop", "tum_rotation", "euroc_loop",
                                           "euroc_corridor"));

// The band must not pass anything: a noise-only image and a smooth image are rejected.
TEST(RealismBand, RejectsNoiseAndFlatImages) {
  const Band band = MakeBand(ReadReference());
  cv::Mat noise(480, 752, CV_8UC1);
  cv::RNG(1).fill(noise, cv::RNG::UNIFORM, 0, 256);
  const ImageStatistics n = ComputeImageStatistics(noise);
  EXPECT_TRUE(n.fast20 > band.fast20_hi || n.gradient_p50 > band.p50_hi) << FormatStatistics(n);
  cv::Mat flat(480, 752, CV_8UC1, cv::Scalar(128));
  cv::RNG(2).fill(flat, cv::RNG::NORMAL, 128, 1.5);
  const ImageStatistics f = ComputeImageStatistics(flat);
  EXPECT_LT(f.fast20, band.fast20_lo) << FormatStatistics(f);
  EXPECT_LT(f.gradient_p99, band.p99_lo) << FormatStatistics(f);
}

// When the real frames are present, the committed reference is what the code measures on them
// (guards against a change of the measurement).
TEST(RealismReference, MatchesTheRealFramesWhenAvailable) {
  const auto data = dfslam::testing::SharedDataDir();
  if (!data) GTEST_SKIP() << "shared data folder absent: the committed reference is used as is";
  const std::string folder = *data + "/euroc_v1_01_micro/mav0/cam0/data";
  if (!std::filesystem::is_directory(folder)) GTEST_SKIP() << "no " << folder;
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(folder))
    files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<ImageStatistics> stats;
  for (size_t i = 0; i < files.size(); i += 10)
    stats.push_back(ComputeImageStatistics(cv::imread(files[i], cv::IMREAD_GRAYSCALE)));
  const auto ref = ReadReference();
  for (const ImageStatistics& s : stats) {
    EXPECT_GE(s.fast20, ref.at("fast20")[1]);
    EXPECT_LE(s.fast20, ref.at("fast20")[2]);
    EXPECT_GE(s.fast7, ref.at("fast7")[1]);
    EXPECT_LE(s.fast7, ref.at("fast7")[2]);
    EXPECT_GE(s.gradient_p90, ref.at("grad_p90")[1] - 0.01);
    EXPECT_LE(s.gradient_p90, ref.at("grad_p90")[2] + 0.01);
  }
}

}  // namespace
}  // namespace dfslam::synth
