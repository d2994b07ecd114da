// Helpers for the map tests: synthetic features, cameras and keyframes.
#ifndef DFSLAM_TESTS_MAP_MAP_TEST_SUPPORT_H_
#define DFSLAM_TESTS_MAP_MAP_TEST_SUPPORT_H_

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/geometry/camera.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/keyframe.h"
#include "dfslam/map/map.h"

namespace dfslam::map_testing {

inline Camera TestCamera(bool distorted = false) {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = 500.0;
  c.fy = 505.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.bf = 40.0;  // 8 cm baseline
  c.depth_map_factor = 5000.0;
  if (distorted) c.distortion = {{0.12, -0.25, 0.001, -0.0015, 0.05}};
  return c;
}

inline std::vector<double> TestScales(int levels = 8, double factor = 1.2) {
  std::vector<double> s(levels);
  for (int l = 0; l < levels; ++l) s[l] = std::pow(factor, l);
  return s;
}

// n keypoints at random positions and levels with random ORB descriptors (seeded).
inline Features RandomFeatures(int n, uint32_t seed, int levels = 8, int width = 640,
                               int height = 480) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(0.0f, static_cast<float>(width) - 0.01f);
  std::uniform_real_distribution<float> uy(0.0f, static_cast<float>(height) - 0.01f);
  std::uniform_int_distribution<int> level(0, levels - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  Features f;
  f.descriptors.type = DescriptorType::kOrb;
  f.descriptors.data.create(n, kOrbDescriptorBytes, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    // One draw per declarator, in the order GCC evaluated them as constructor arguments (right
    // to left; clang goes left to right, which made other keypoints).
    const int octave = level(rng);
    const float y = uy(rng), x = ux(rng);
    cv::KeyPoint kp(x, y, 31.0f, 0.0f, 1.0f, octave);
    f.keypoints.push_back(kp);
    for (int b = 0; b < kOrbDescriptorBytes; ++b) {
      f.descriptors.data.at<uint8_t>(i, b) = static_cast<uint8_t>(byte(rng));
    }
  }
  return f;
}

// A keyframe at `cam_from_world` over n random monocular features.
inline std::shared_ptr<KeyFrame> MakeKeyFrame(Map& map, int n, uint32_t seed,
                                              const Rigid3d& cam_from_world = Rigid3d()) {
  Frame frame =
      Frame::Monocular(seed, seed * 0.1, RandomFeatures(n, seed), TestCamera(), TestScales());
  frame.SetPose(cam_from_world);
  auto kf = map.NewKeyFrame(frame);
  map.AddKeyFrame(kf);
  return kf;
}

}  // namespace dfslam::map_testing

#endif  // DFSLAM_TESTS_MAP_MAP_TEST_SUPPORT_H_
