#include "dfslam/synth/texture.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"

namespace dfslam::synth {
namespace {

constexpr float kInv255 = 1.0f / 255.0f;

inline int Clamp(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

}  // namespace

Texture::Texture(const cv::Mat& level0) {
  if (level0.empty() || level0.depth() != CV_8U ||
      (level0.channels() != 1 && level0.channels() != 3)) {
    throw InvalidArgument("Texture: expected a non-empty CV_8UC1 or CV_8UC3 image");
  }
  channels_ = level0.channels();
  Level base;
  base.width = level0.cols;
  base.height = level0.rows;
  base.data.resize(static_cast<size_t>(base.width) * base.height * channels_);
  for (int y = 0; y < base.height; ++y) {
    std::copy_n(level0.ptr<uint8_t>(y), static_cast<size_t>(base.width) * channels_,
                base.data.begin() + static_cast<size_t>(y) * base.width * channels_);
  }
  levels_.push_back(std::move(base));
  // 2x2 box filter down to 1x1; odd sizes clamp the last row/column.
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const Level& src = levels_.back();
    Level dst;
    dst.width = std::max(1, (src.width + 1) / 2);
    dst.height = std::max(1, (src.height + 1) / 2);
    dst.data.resize(static_cast<size_t>(dst.width) * dst.height * channels_);
    for (int y = 0; y < dst.height; ++y) {
      const int y0 = std::min(2 * y, src.height - 1), y1 = std::min(2 * y + 1, src.height - 1);
      for (int x = 0; x < dst.width; ++x) {
        const int x0 = std::min(2 * x, src.width - 1), x1 = std::min(2 * x + 1, src.width - 1);
        for (int c = 0; c < channels_; ++c) {
          auto at = [&](int xx, int yy) {
            return static_cast<int>(
                src.data[(static_cast<size_t>(yy) * src.width + xx) * channels_ + c]);
          };
          const int sum = at(x0, y0) + at(x1, y0) + at(x0, y1) + at(x1, y1);
          dst.data[(static_cast<size_t>(y) * dst.width + x) * channels_ + c] =
              static_cast<uint8_t>((sum + 2) / 4);
        }
      }
    }
    levels_.push_back(std::move(dst));
  }
}

cv::Mat Texture::LevelImage(int level) const {
  CHECK_GE(level, 0);
  CHECK_LT(level, num_levels());
  const Level& l = levels_[level];
  cv::Mat image(l.height, l.width, channels_ == 1 ? CV_8UC1 : CV_8UC3);
  for (int y = 0; y < l.height; ++y) {
    std::copy_n(l.data.begin() + static_cast<size_t>(y) * l.width * channels_,
                static_cast<size_t>(l.width) * channels_, image.ptr<uint8_t>(y));
  }
  return image;
}

namespace {

// The sampling kernels, with the channel count known at compile time (the renderer's hot path).
template <int C>
inline void BilinearKernel(const uint8_t* data, int width, int height, float scale, float s,
                           float t, float* out) {
  const float fs = s * scale - 0.5f, ft = t * scale - 0.5f;
  const float xf = std::floor(fs), yf = std::floor(ft);
  const float ax = fs - xf, ay = ft - yf;
  const int xi = static_cast<int>(xf), yi = static_cast<int>(yf);
  const int x0 = Clamp(xi, 0, width - 1), x1 = Clamp(xi + 1, 0, width - 1);
  const int y0 = Clamp(yi, 0, height - 1), y1 = Clamp(yi + 1, 0, height - 1);
  const uint8_t* r0 = data + static_cast<size_t>(y0) * width * C;
  const uint8_t* r1 = data + static_cast<size_t>(y1) * width * C;
  const float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
  for (int c = 0; c < C; ++c) {
    out[c] = kInv255 * (w00 * r0[x0 * C + c] + w10 * r0[x1 * C + c] + w01 * r1[x0 * C + c] +
                        w11 * r1[x1 * C + c]);
  }
}

}  // namespace

template <int C>
inline void Texture::BilinearAt(int level, float s, float t, float* out) const {
  const Level& l = levels_[level];
  BilinearKernel<C>(l.data.data(), l.width, l.height, 1.0f / static_cast<float>(1 << level), s, t,
                    out);
}

template <int C>
inline void Texture::TrilinearAt(float s, float t, float lod, float* out) const {
  const float max_lod = static_cast<float>(num_levels() - 1);
  lod = std::clamp(lod, 0.0f, max_lod);
  const int l0 = static_cast<int>(lod);
  const float f = lod - static_cast<float>(l0);
  BilinearAt<C>(l0, s, t, out);
  if (f > 1e-3f && l0 + 1 < num_levels()) {
    float upper[C];
    BilinearAt<C>(l0 + 1, s, t, upper);
    for (int c = 0; c < C; ++c) out[c] += f * (upper[c] - out[c]);
  }
}

template <int C>
void Texture::SampleImpl(float s, float t, float ds_dx, float dt_dx, float ds_dy, float dt_dy,
                         int max_anisotropy, float* out) const {
  const float len_x = std::sqrt(ds_dx * ds_dx + dt_dx * dt_dx);
  const float len_y = std::sqrt(ds_dy * ds_dy + dt_dy * dt_dy);
  const bool x_major = len_x >= len_y;
  const float major = x_major ? len_x : len_y;
  const float minor = std::max(x_major ? len_y : len_x, 1e-6f);
  int taps = 1;
  if (max_anisotropy > 1) {
    taps = std::min(max_anisotropy, static_cast<int>(std::ceil(major / minor - 1e-3f)));
    taps = std::max(taps, 1);
  }
  const float footprint = major / static_cast<float>(taps);
  const float lod = footprint > 1.0f ? std::log2(footprint) : 0.0f;
  if (taps == 1) {
    TrilinearAt<C>(s, t, lod, out);
    return;
  }
  const float ms = x_major ? ds_dx : ds_dy, mt = x_major ? dt_dx : dt_dy;
  float acc[C] = {};
  float tap[C];
  for (int i = 0; i < taps; ++i) {
    const float a = (static_cast<float>(i) + 0.5f) / static_cast<float>(taps) - 0.5f;
    TrilinearAt<C>(s + a * ms, t + a * mt, lod, tap);
    for (int c = 0; c < C; ++c) acc[c] += tap[c];
  }
  const float inv = 1.0f / static_cast<float>(taps);
  for (int c = 0; c < C; ++c) out[c] = acc[c] * inv;
}

void Texture::SampleBilinear(int level, float s, float t, float* out) const {
  level = Clamp(level, 0, num_levels() - 1);
  if (channels_ == 1) {
    BilinearAt<1>(level, s, t, out);
  } else {
    BilinearAt<3>(level, s, t, out);
  }
}

void Texture::Sample(float s, float t, float ds_dx, float dt_dx, float ds_dy, float dt_dy,
                     int max_anisotropy, float* out) const {
  DCHECK(!empty());
  if (channels_ == 1) {
    SampleImpl<1>(s, t, ds_dx, dt_dx, ds_dy, dt_dy, max_anisotropy, out);
  } else {
    SampleImpl<3>(s, t, ds_dx, dt_dx, ds_dy, dt_dy, max_anisotropy, out);
  }
}

bool ProceduralTextureOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (width <= 0 || height <= 0) return fail("texture width and height must be positive");
  if (!(min_radius > 0.0f) || !(max_radius >= min_radius)) {
    return fail("leaf radii must satisfy 0 < min_radius <= max_radius");
  }
  if (!(coverage > 0.0f) || coverage > 50.0f) return fail("coverage must be in (0, 50]");
  if (!(contrast >= 0.0f) || !(noise_amplitude >= 0.0f) || !(grain_amplitude >= 0.0f)) {
    return fail("contrast, noise and grain must be >= 0");
  }
  if (!(small_leaf_contrast >= 0.0f && small_leaf_contrast <= 1.0f))
    return fail("small_leaf_contrast must be in [0, 1]");
  if (!(contrast_knee > 0.0f)) return fail("contrast_knee must be > 0");
  if (!(square_fraction >= 0.0f && square_fraction <= 1.0f))
    return fail("square_fraction must be in [0, 1]");
  if (!(noise_finest_period >= 1.0f)) return fail("noise_finest_period must be >= 1 texel");
  if (!(grain_stretch >= 1.0f)) return fail("grain_stretch must be >= 1");
  if (num_decals < 0 || num_strips < 0 || num_doors < 0 || skirting_height < 0) {
    return fail("num_decals, num_strips, num_doors and skirting_height must be >= 0");
  }
  if (!(door_scale >= 8.0f)) return fail("door_scale must be >= 8 texels");
  if (!(edge_softness >= 0.0f)) return fail("edge_softness must be >= 0");
  return true;
}

namespace {

// Radius from the truncated 1/r^3 law by inverting its CDF.
float SampleRadius(Random& rng, float r_min, float r_max) {
  const double a = 1.0 / (static_cast<double>(r_min) * r_min);
  const double b = 1.0 / (static_cast<double>(r_max) * r_max);
  return static_cast<float>(1.0 / std::sqrt(a - rng.Uniform() * (a - b)));
}

// Mean leaf area for the truncated 1/r^3 law (disc of radius r).
double MeanLeafArea(double r_min, double r_max) {
  if (r_max <= r_min * 1.0001) return M_PI * r_min * r_min;
  const double mean_r2 =
      2.0 * r_min * r_min * std::log(r_max / r_min) / (1.0 - (r_min * r_min) / (r_max * r_max));
  return M_PI * mean_r2;
}

float Luminance(const Rgb& c) { return 0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2]; }

// Albedo of a leaf of radius r (gray textures use channel 0 only).
Rgb LeafColour(const ProceduralTextureOptions& o, float r, Random& rng) {
  const float size_factor =
      o.small_leaf_contrast + (1.0f - o.small_leaf_contrast) * std::min(1.0f, r / o.contrast_knee);
  // Heavy-ish tails: a few leaves are much brighter or darker than the rest, as in photographs.
  const float heavy = rng.Uniform() < 0.12 ? 2.2f : 1.0f;
  const float scale = o.contrast * size_factor;
  const float lum = scale * heavy * static_cast<float>(rng.Gaussian());
  Rgb c = o.base_colour + Rgb::Constant(lum);
  if (o.colour) {
    for (int k = 0; k < 3; ++k)
      c[k] += o.colour_variation * scale * static_cast<float>(rng.Gaussian());
  } else {
    c[0] = Luminance(o.base_colour) + lum;
  }
  return c.cwiseMax(0.02f).cwiseMin(0.98f);
}

// Paints one leaf (disc or rotated rectangle with half sides r and r * aspect) into a CV_8UC1 or
// CV_8UC3 image (8-bit keeps the memory traffic of large textures low).
template <int C>
void PaintLeaf(cv::Mat& img, float cx, float cy, float r, bool rectangle, float angle, float aspect,
               const Rgb& colour) {
  using Pixel = cv::Vec<uint8_t, C>;
  const float half_w = r, half_h = rectangle ? r * aspect : r;
  const float reach = rectangle ? std::sqrt(half_w * half_w + half_h * half_h) : r;
  const int x0 = std::max(0, static_cast<int>(std::floor(cx - reach)));
  const int x1 = std::min(img.cols - 1, static_cast<int>(std::ceil(cx + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(cy - reach)));
  const int y1 = std::min(img.rows - 1, static_cast<int>(std::ceil(cy + reach)));
  const float ca = std::cos(angle), sa = std::sin(angle);
  Pixel value;
  for (int c = 0; c < C; ++c) value[c] = cv::saturate_cast<uint8_t>(255.0f * colour[c]);
  for (int y = y0; y <= y1; ++y) {
    Pixel* row = img.ptr<Pixel>(y);
    const float dy = static_cast<float>(y) + 0.5f - cy;
    if (!rectangle) {  // disc: the covered span of this row directly
      const float h2 = r * r - dy * dy;
      if (h2 < 0.0f) continue;
      const float h = std::sqrt(h2);
      const int xa = std::max(x0, static_cast<int>(std::ceil(cx - h - 0.5f)));
      const int xb = std::min(x1, static_cast<int>(std::floor(cx + h - 0.5f)));
      for (int x = xa; x <= xb; ++x) row[x] = value;
      continue;
    }
    for (int x = x0; x <= x1; ++x) {
      const float dx = static_cast<float>(x) + 0.5f - cx;
      const float u = ca * dx + sa * dy, v = -sa * dx + ca * dy;
      if (std::abs(u) <= half_w && std::abs(v) <= half_h) row[x] = value;
    }
  }
}

void Paint(cv::Mat& img, float cx, float cy, float r, bool rectangle, float angle, float aspect,
           const Rgb& colour) {
  if (img.channels() == 3) {
    PaintLeaf<3>(img, cx, cy, r, rectangle, angle, aspect, colour);
  } else {
    PaintLeaf<1>(img, cx, cy, r, rectangle, angle, aspect, colour);
  }
}

void PaintDeadLeaves(const ProceduralTextureOptions& o, Random& rng, cv::Mat& img) {
  const float r_max =
      std::min(o.max_radius, 0.5f * static_cast<float>(std::max(img.cols, img.rows)));
  const float r_min = std::min(o.min_radius, r_max);
  const float margin = 0.25f * r_max;
  const double domain = (img.cols + 2.0 * margin) * (img.rows + 2.0 * margin);
  const auto count = static_cast<int64_t>(o.coverage * domain / MeanLeafArea(r_min, r_max));
  for (int64_t i = 0; i < count; ++i) {
    const float r = SampleRadius(rng, r_min, r_max);
    const float cx = static_cast<float>(rng.Uniform(-margin, img.cols + margin));
    const float cy = static_cast<float>(rng.Uniform(-margin, img.rows + margin));
    const bool rectangle = rng.Uniform() < o.square_fraction;
    const float angle = static_cast<float>(rng.Uniform(0.0, M_PI));
    const float aspect = static_cast<float>(rng.Uniform(0.25, 1.0));
    Paint(img, cx, cy, r, rectangle, angle, aspect, LeafColour(o, r, rng));
  }
}

// Fractal value noise built coarse to fine (each octave upsampled and added to the next finer
// one), octave amplitude ~ sqrt(period); zero mean, std ~ amplitude. One channel.
cv::Mat MultiScaleNoise(const ProceduralTextureOptions& o, cv::RNG& cvrng, int width, int height) {
  const float p0 = o.noise_finest_period;
  const int gw = static_cast<int>(std::ceil(width / (p0 * o.grain_stretch))) + 3;
  const int gh = static_cast<int>(std::ceil(height / p0)) + 3;
  int octaves = 1;
  while (p0 * static_cast<float>(1 << octaves) <
             0.5f * static_cast<float>(std::max(width, height)) &&
         octaves < 14) {
    ++octaves;
  }
  double norm = 0.0;
  for (int l = 0; l < octaves; ++l) norm += static_cast<double>(1 << l);
  const double a0 = o.noise_amplitude / std::sqrt(norm);
  cv::Mat grid;
  for (int l = octaves - 1; l >= 0; --l) {
    const cv::Size size(std::max(2, gw >> l) + 2, std::max(2, gh >> l) + 2);
    cv::Mat octave(size, CV_32F);
    cvrng.fill(octave, cv::RNG::NORMAL, 0.0, a0 * std::sqrt(static_cast<double>(1 << l)));
    if (!grid.empty()) {
      cv::Mat up;
      cv::resize(grid, up, size, 0, 0, cv::INTER_CUBIC);
      octave += up;
    }
    grid = octave;
  }
  cv::Mat noise;
  cv::resize(grid, noise, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  return noise;
}

// "Text": a light sheet with lines of dark word-like marks.
void PaintText(cv::Mat& img, const cv::Rect& area, Random& rng) {
  const float paper = static_cast<float>(rng.Uniform(0.8, 0.95));
  const float ink = static_cast<float>(rng.Uniform(0.1, 0.4));
  img(area).setTo(cv::Scalar::all(255.0 * paper));
  const int line = rng.UniformInt(4, 10), margin = std::max(3, area.width / 12);
  for (int y = area.y + margin; y + line < area.y + area.height - margin;
       y += line + rng.UniformInt(line, 2 * line)) {
    for (int x = area.x + margin; x < area.x + area.width - margin;) {
      const int word = std::min(rng.UniformInt(line, 6 * line), area.x + area.width - margin - x);
      if (word > 2) img(cv::Rect(x, y, word, line)).setTo(cv::Scalar::all(255.0 * ink));
      x += word + rng.UniformInt(line / 2, line);
    }
  }
}

void PaintDecals(const ProceduralTextureOptions& o, Random& rng, cv::Mat& img) {
  for (int d = 0; d < o.num_decals; ++d) {
    const int min_dim = std::min(img.cols, img.rows);
    const int w = static_cast<int>(rng.Uniform(0.1, 0.3) * min_dim);
    const int h = static_cast<int>(w * rng.Uniform(0.6, 1.4));
    if (w < 24 || h < 24 || w >= img.cols || h >= img.rows) continue;
    const int x = rng.UniformInt(0, img.cols - w - 1);
    const int y = rng.UniformInt(0, img.rows - h - 1);
    const int border = std::max(3, w / 30);
    const float frame = rng.Uniform() < 0.5 ? static_cast<float>(rng.Uniform(0.05, 0.2))
                                            : static_cast<float>(rng.Uniform(0.75, 0.9));
    img(cv::Rect(x, y, w, h)).setTo(cv::Scalar::all(255.0 * frame));
    const cv::Rect inside(x + border, y + border, w - 2 * border, h - 2 * border);
    const double kind = rng.Uniform();
    if (kind < 0.25) {
      PaintText(img, inside, rng);
      continue;
    }
    if (kind < 0.55) {  // a board: screen, blackboard, whiteboard or mirror-like plain panel
      const double v = rng.Uniform() < 0.6 ? rng.Uniform(0.03, 0.12) : rng.Uniform(0.9, 0.98);
      img(inside).setTo(cv::Scalar::all(255.0 * v));
      continue;
    }
    ProceduralTextureOptions photo = o;  // photo-like content: smooth blobs of stronger contrast
    photo.width = inside.width;
    photo.height = inside.height;
    photo.num_decals = photo.num_strips = photo.num_doors = photo.skirting_height = 0;
    photo.contrast = o.decal_contrast;
    photo.small_leaf_contrast = 0.3f;
    photo.base_colour = Rgb::Constant(static_cast<float>(rng.Uniform(0.3, 0.65)));
    if (o.colour) {
      for (int k = 0; k < 3; ++k)
        photo.base_colour[k] += static_cast<float>(rng.Uniform(-0.12, 0.12));
    }
    photo.min_radius = 5.0f;
    photo.max_radius = std::max(photo.min_radius, 0.4f * inside.width);
    photo.contrast_knee = 0.1f * inside.width;
    photo.colour_variation = 0.35f;
    photo.edge_softness = 2.0f;
    photo.noise_amplitude = 0.08f;
    photo.grain_amplitude = 0.005f;
    photo.grain_stretch = 1.0f;
    const cv::Mat content = MakeProceduralTextureImage(photo, rng.engine()());
    content.copyTo(img(inside));
  }
}

// Tape-like strips: dark or bright bands, some dark ones with bright marks (as on EuRoC's floor).
void PaintStrips(const ProceduralTextureOptions& o, Random& rng, cv::Mat& img) {
  for (int k = 0; k < o.num_strips; ++k) {
    const float half_len = static_cast<float>(rng.Uniform(50.0, 250.0));
    const float half_width = static_cast<float>(rng.Uniform(2.5, 8.5));
    const float cx = static_cast<float>(rng.Uniform(0.0, img.cols)),
                cy = static_cast<float>(rng.Uniform(0.0, img.rows));
    const float angle = static_cast<float>(rng.Uniform(0.0, M_PI));
    const bool dark = rng.Uniform() < 0.7;
    const float v = dark ? static_cast<float>(rng.Uniform(0.04, 0.12))
                         : static_cast<float>(rng.Uniform(0.85, 0.95));
    Paint(img, cx, cy, half_len, true, angle, half_width / half_len, Rgb::Constant(v));
    if (!dark || rng.Uniform() < 0.5) continue;
    const int marks = static_cast<int>(half_len / 12.0f);
    for (int m = 0; m < marks; ++m) {
      const float a = static_cast<float>(rng.Uniform(-0.9, 0.9)) * half_len;
      const float b = static_cast<float>(rng.Uniform(-0.5, 0.5)) * half_width;
      const float mx = cx + a * std::cos(angle) - b * std::sin(angle);
      const float my = cy + a * std::sin(angle) + b * std::cos(angle);
      const float size = static_cast<float>(rng.Uniform(0.4, 0.8)) * half_width;
      Paint(img, mx, my, size, true, static_cast<float>(rng.Uniform(0.0, M_PI)), 0.4f,
            Rgb::Constant(0.9f));
    }
  }
}

// Doors (a frame, a leaf with two recessed panels and a handle) standing on row 0, then the
// skirting board along row 0 between them.
void PaintWallFeatures(const ProceduralTextureOptions& o, Random& rng, cv::Mat& img) {
  const int w = static_cast<int>(o.door_scale), h = static_cast<int>(2.28f * o.door_scale);
  std::vector<cv::Rect> doors;
  for (int k = 0; k < o.num_doors && w + 20 < img.cols && h < img.rows; ++k) {
    const cv::Rect door(rng.UniformInt(10, img.cols - w - 10), 0, w, h);
    bool overlaps = false;
    for (const cv::Rect& d : doors)
      overlaps |= (d & cv::Rect(door.x - 20, 0, door.width + 40, h)).area() > 0;
    if (overlaps) continue;
    doors.push_back(door);
    const double frame = rng.Uniform() < 0.5 ? rng.Uniform(0.08, 0.25) : rng.Uniform(0.8, 0.92);
    const double leaf = rng.Uniform() < 0.5 ? rng.Uniform(0.2, 0.4) : rng.Uniform(0.55, 0.75);
    const int f = std::max(3, w / 16);
    img(door).setTo(cv::Scalar::all(255.0 * frame));
    const cv::Rect inner(door.x + f, 0, w - 2 * f, h - f);
    img(inner).setTo(cv::Scalar::all(255.0 * leaf));
    const double panel = std::clamp(leaf + (rng.Uniform() < 0.5 ? -0.08 : 0.08), 0.0, 1.0);
    const int pw = inner.width - 2 * f;
    img(cv::Rect(inner.x + f, f * 2, pw, inner.height / 2 - 3 * f))
        .setTo(cv::Scalar::all(255.0 * panel));
    img(cv::Rect(inner.x + f, inner.height / 2 + f, pw, inner.height / 2 - 3 * f))
        .setTo(cv::Scalar::all(255.0 * panel));
    const int hx = rng.Uniform() < 0.5 ? inner.x + f / 2 : inner.x + inner.width - 3 * f / 2;
    img(cv::Rect(hx, inner.height / 2 - f / 2, f, f))
        .setTo(cv::Scalar::all(255.0 * (leaf > 0.5 ? 0.1 : 0.9)));
  }
  if (o.skirting_height <= 0) return;
  const double board = rng.Uniform() < 0.5 ? rng.Uniform(0.08, 0.25) : rng.Uniform(0.8, 0.92);
  const int sh = std::min(o.skirting_height, img.rows);
  for (int x = 0; x < img.cols; ++x) {
    bool in_door = false;
    for (const cv::Rect& d : doors) in_door |= x >= d.x && x < d.x + d.width;
    if (!in_door) img(cv::Rect(x, 0, 1, sh)).setTo(cv::Scalar::all(255.0 * board));
  }
}

}  // namespace

cv::Mat MakeProceduralTextureImage(const ProceduralTextureOptions& options, uint64_t seed) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("ProceduralTextureOptions: " + why);
  Random rng(seed);
  cv::RNG cvrng(rng.engine()());
  const Rgb& b = options.base_colour;
  const int channels = options.colour ? 3 : 1;
  const cv::Scalar base = options.colour ? cv::Scalar(255.0 * b[0], 255.0 * b[1], 255.0 * b[2])
                                         : cv::Scalar::all(255.0 * Luminance(b));
  cv::Mat img(options.height, options.width, CV_MAKETYPE(CV_8U, channels), base);
  PaintDeadLeaves(options, rng, img);
  if (options.edge_softness > 0.0f)
    cv::GaussianBlur(img, img, cv::Size(0, 0), options.edge_softness);
  PaintDecals(options, rng, img);
  PaintStrips(options, rng, img);
  PaintWallFeatures(options, rng, img);
  // Noise and grain are luminance: the same offset on every channel.
  const cv::Mat noise = MultiScaleNoise(options, cvrng, options.width, options.height);
  cv::Mat grain;
  if (options.grain_amplitude > 0.0f) {
    grain.create(options.height, options.width, CV_32F);
    cvrng.fill(grain, cv::RNG::NORMAL, 0.0, options.grain_amplitude);
  }
  for (int y = 0; y < img.rows; ++y) {
    uint8_t* row = img.ptr<uint8_t>(y);
    const float* n = noise.ptr<float>(y);
    const float* g = grain.empty() ? nullptr : grain.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) {
      const float offset = 255.0f * (n[x] + (g != nullptr ? g[x] : 0.0f));
      for (int c = 0; c < channels; ++c) {
        row[x * channels + c] =
            cv::saturate_cast<uint8_t>(static_cast<float>(row[x * channels + c]) + offset);
      }
    }
  }
  return img;
}

cv::Mat LoadTextureImage(const std::string& path, bool colour, int width, int height) {
  cv::Mat image = cv::imread(path, colour ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  if (image.empty()) {
    throw FileError(
        DescribeProblem(path, "", "cannot read texture image (missing or not an image)"));
  }
  if (colour) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
  if (width <= 0 || height <= 0) throw InvalidArgument("LoadTextureImage: size must be positive");
  cv::Mat resized;
  const bool shrink = width < image.cols && height < image.rows;
  cv::resize(image, resized, cv::Size(width, height), 0, 0,
             shrink ? cv::INTER_AREA : cv::INTER_CUBIC);
  return resized;
}

}  // namespace dfslam::synth
