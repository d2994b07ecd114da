// Textures for the synthetic renderer: a mip-mapped 8-bit image (1 or 3 channels) with
// trilinear and anisotropic filtering, and procedural generators with natural-image statistics
// (dead-leaves model with a 1/r^3 radius law plus multi-scale noise).
//
// Texture coordinates are in texels of level 0: (0, 0) is the corner of texel (0, 0), the centre
// of texel (i, j) is (i + 0.5, j + 0.5). Lookups outside the image clamp to the edge.
// A Texture is immutable after construction and may be sampled from any number of threads.
#ifndef DFSLAM_SYNTH_TEXTURE_H_
#define DFSLAM_SYNTH_TEXTURE_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dfslam::synth {

// Colour in [0, 1] per channel, RGB order (gray textures use only the first channel).
using Rgb = Eigen::Vector3f;

class Texture {
 public:
  Texture() = default;
  // Builds the mip chain from an 8-bit image (CV_8UC1 or CV_8UC3; 3-channel images are taken as
  // RGB order, not OpenCV's BGR: the caller converts). Throws InvalidArgument on other types.
  explicit Texture(const cv::Mat& level0);

  int width() const { return levels_.empty() ? 0 : levels_[0].width; }
  int height() const { return levels_.empty() ? 0 : levels_[0].height; }
  int channels() const { return channels_; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  bool empty() const { return levels_.empty(); }
  // Level `level` as an image (shares no memory with the texture).
  cv::Mat LevelImage(int level) const;

  // Filtered lookup at texel coordinates (s, t) with the screen-space footprint given by the
  // derivatives of (s, t) along the image x axis (ds_dx, dt_dx) and y axis (ds_dy, dt_dy), in
  // level-0 texels per pixel. Up to `max_anisotropy` trilinear taps along the footprint's major
  // axis (1: plain trilinear). Writes `channels()` values in [0, 1] to out[0..].
  void Sample(float s, float t, float ds_dx, float dt_dx, float ds_dy, float dt_dy,
              int max_anisotropy, float* out) const;
  // Bilinear lookup in one level (level clamped to the chain), values in [0, 1].
  void SampleBilinear(int level, float s, float t, float* out) const;

 private:
  struct Level {
    int width = 0;
    int height = 0;
    std::vector<uint8_t> data;  // row-major, channels_ values per texel
  };
  template <int C>
  void BilinearAt(int level, float s, float t, float* out) const;
  template <int C>
  void TrilinearAt(float s, float t, float lod, float* out) const;
  template <int C>
  void SampleImpl(float s, float t, float ds_dx, float dt_dx, float ds_dy, float dt_dy,
                  int max_anisotropy, float* out) const;

  int channels_ = 1;
  std::vector<Level> levels_;
};

// How a procedural surface texture looks. Lengths are in texels unless noted; albedo in [0, 1].
//
// The texture is the sum of
//  - a dead-leaves layer: discs and rotated rectangles with radii from a 1/r^3 law in
//    [min_radius, max_radius] painted back to front (scale-invariant, like natural images); a
//    leaf's albedo deviates from the base by ~contrast for leaves larger than contrast_knee and by
//    less (small_leaf_contrast * contrast) for small ones, as fine detail of real surfaces is
//    subtle;
//  - multi-scale value noise (blotches, optionally stretched along s for a wood / brushed look)
//    and a fine per-texel grain (paper, fabric, plaster);
//  - sparse strong structure: framed decals (photo-like blobs, text-like marks, or plain dark /
//    bright boards such as screens and whiteboards),
//    tape-like strips, skirting boards and doors, which give the few high-contrast edges and
//    corners real rooms have.
struct ProceduralTextureOptions {
  int width = 512;                       // texels
  int height = 512;                      // texels
  bool colour = false;                   // 3 channels (RGB) instead of 1
  Rgb base_colour{0.55f, 0.55f, 0.55f};  // mean albedo of the surface
  float contrast = 0.12f;                // std of large leaves' albedo around the base
  float small_leaf_contrast = 0.35f;  // contrast factor of leaves much smaller than contrast_knee
  float contrast_knee = 25.0f;        // leaf radius (texels) from which leaves get full contrast
  float colour_variation = 0.1f;      // chroma of the leaves relative to their luminance deviation
  float min_radius = 2.0f;            // smallest leaf radius (texels)
  float max_radius = 120.0f;          // largest leaf radius (texels)
  float coverage = 3.5f;          // painted leaf area / texture area (uncovered ~ exp(-coverage))
  float square_fraction = 0.3f;   // fraction of leaves that are rotated rectangles (not discs)
  float edge_softness = 0.6f;     // Gaussian blur of the leaf layer, texels (soft edges)
  float noise_amplitude = 0.04f;  // multi-scale value-noise amplitude (std, albedo units)
  float noise_finest_period = 4.0f;  // period of the finest noise octave (texels)
  float grain_stretch = 1.0f;        // >1 stretches the noise along s (wood / brushed look)
  float grain_amplitude = 0.02f;     // per-texel grain (std, albedo units)
  int num_decals = 0;                // framed decals: photo-like, text-like or plain boards
  float decal_contrast = 0.25f;      // contrast of the photo-like decals
  int num_strips = 0;                // tape-like strips (dark or bright, 1.5-5 cm wide)
  // Wall features, along the bottom edge of the texture (row 0 = t = 0 = floor level):
  int skirting_height = 0;    // a uniform skirting board of this many texels (0: none)
  int num_doors = 0;          // framed doors, 0.9 m x 2.05 m at texel_size (see door_scale)
  float door_scale = 300.0f;  // door width in texels (height 2.28 x width)
  bool Check(std::string* why) const;
};

// Renders a procedural texture (level 0 only, CV_8UC1 or CV_8UC3 in RGB order). Deterministic in
// (options, seed) on a given platform.
cv::Mat MakeProceduralTextureImage(const ProceduralTextureOptions& options, uint64_t seed);

// Reads an image file for use as a texture (gray if !colour, else RGB order) and resizes it to
// width x height texels. Throws FileError naming the file if it cannot be read.
cv::Mat LoadTextureImage(const std::string& path, bool colour, int width, int height);

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_TEXTURE_H_
