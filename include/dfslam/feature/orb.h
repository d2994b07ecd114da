// ORB descriptor: steered BRIEF with 256 binary tests on the Gaussian-smoothed pyramid level
// (7x7 kernel, sigma 2), over a 31x31 patch rotated by the keypoint angle.
//
// The test pattern is our own: 256 point pairs LEARNED on the training photographs with the ORB
// paper's greedy rBRIEF search (tools/dfslam_learn_orb_pattern; command, images and seed in the
// header of src/feature/orb_pattern.cc and in docs/orb_pattern.md), committed as a constant table
// (OrbPattern()). GenerateBriefPattern() (random BRIEF "G II") is kept as the reference
// baseline the learned table is measured against. Bit k of the descriptor (byte
// k / 8, bit k % 8, least significant first) is 1 iff I(p1_k) < I(p2_k), where p = R(angle) *
// pattern point, rounded to the nearest pixel, around the keypoint's rounded level position.
#ifndef DFSLAM_FEATURE_ORB_H_
#define DFSLAM_FEATURE_ORB_H_

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "dfslam/feature/descriptor_computer.h"

namespace dfslam {

// One binary test: compare the smoothed intensity at (x1, y1) and at (x2, y2), in pixels
// relative to the keypoint (x right, y down), before rotation.
struct BriefPair {
  int8_t x1, y1, x2, y2;
};

constexpr int kOrbPatternPairs = 256;           // 256 tests = 32 bytes
constexpr int kOrbPatternRadius = 15;           // every point lies in the disc of this radius
constexpr uint64_t kOrbPatternSeed = 20240611;  // seed of the random G II baseline pattern

// The committed learned table (see docs/orb_pattern.md for how it was made).
const std::array<BriefPair, kOrbPatternPairs>& OrbPattern();

// BRIEF G II sampling: both points of a pair are drawn independently from an isotropic
// Gaussian with sigma^2 = S^2 / 25 (S = 2 * radius + 1, the patch size), rounded to pixels,
// with rejection of points outside the disc of `radius` (so any rotation stays inside the
// S x S patch), of pairs whose two points coincide and of repeated pairs (in either order).
// Deterministic and portable: mt19937_64 (fixed by the C++ standard) plus Box-Muller.
std::vector<BriefPair> GenerateBriefPattern(uint64_t seed, int num_pairs, int radius);

class OrbDescriptorComputer : public DescriptorComputer {
 public:
  DescriptorType type() const override { return DescriptorType::kOrb; }
  // Keypoints: level-0 positions and octaves as KeypointDetector makes them; angle in degrees.
  // A keypoint whose octave is not a level of `pyramid` is an InvalidArgument. Keypoints near
  // the border are handled (the smoothed level is padded by reflection).
  Descriptors Compute(const ImagePyramid& pyramid,
                      const std::vector<cv::KeyPoint>& keypoints) override;
};

std::unique_ptr<DescriptorComputer> CreateOrbDescriptor();

}  // namespace dfslam

#endif  // DFSLAM_FEATURE_ORB_H_
