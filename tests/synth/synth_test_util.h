// Helpers shared by the synth tests: small hand-made scenes and cached suite sequences (building
// a suite scene generates its textures, so each one is built once per test binary).
#ifndef DFSLAM_TESTS_SYNTH_SYNTH_TEST_UTIL_H_
#define DFSLAM_TESTS_SYNTH_SYNTH_TEST_UTIL_H_

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>

#include "dfslam/synth/scene.h"
#include "dfslam/synth/sequence.h"

namespace dfslam::synth::testing {

// A suite sequence as the suite defines it, built once and kept for the whole binary.
inline const SyntheticSequence& CachedSequence(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<SyntheticSequence>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(name);
  if (it == cache.end())
    it = cache.emplace(name, std::make_unique<SyntheticSequence>(GetSuiteSequence(name))).first;
  return *it->second;
}

// A gray texture of constant `value` with an optional square of `marker_value` covering texels
// [c - half, c + half) in both axes.
inline std::shared_ptr<const Texture> MarkerTexture(int size, uint8_t value, int centre, int half,
                                                    uint8_t marker_value) {
  cv::Mat image(size, size, CV_8UC1, cv::Scalar(value));
  if (half > 0)
    image(cv::Rect(centre - half, centre - half, 2 * half, 2 * half)).setTo(marker_value);
  return std::make_shared<const Texture>(image);
}

// A scene of one square quad of side size * texel in the plane z = distance (world), facing -z,
// lit uniformly (radiance = albedo).
inline Scene SingleQuadScene(std::shared_ptr<const Texture> texture, double texel,
                             double distance) {
  Scene scene;
  scene.ambient = 1.0;
  Quad q;
  const double side = texture->width() * texel;
  q.origin = Eigen::Vector3d(-side / 2, -side / 2, distance);
  q.axis_s = Eigen::Vector3d::UnitX();
  q.axis_t = Eigen::Vector3d::UnitY();
  q.size_s = q.size_t = side;
  q.texel_size = texel;
  q.texture = 0;
  scene.quads.push_back(q);
  scene.textures.push_back(std::move(texture));
  scene.free_space = AlignedBox{Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)};
  scene.bounds = scene.free_space;
  return scene;
}

}  // namespace dfslam::synth::testing

#endif  // DFSLAM_TESTS_SYNTH_SYNTH_TEST_UTIL_H_
