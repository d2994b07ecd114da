#include "dfslam/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "synth/seed.h"

namespace dfslam::synth {
namespace {

using Eigen::Vector3d;

// What a surface is, which decides the look of its procedural texture.
enum class Material { kWall, kFloor, kCeiling, kObject };

struct SurfaceRecipe {
  Quad quad;
  Material material = Material::kWall;
};

// Scene under construction: quads with their materials, before textures exist.
struct Builder {
  std::vector<SurfaceRecipe> surfaces;
  std::vector<AlignedBox> occupied;  // object footprints (for non-overlapping placement)

  void Add(const Vector3d& origin, const Vector3d& s, const Vector3d& t, double size_s,
           double size_t, Material material) {
    SurfaceRecipe r;
    r.quad.origin = origin;
    r.quad.axis_s = s.normalized();
    r.quad.axis_t = t.normalized();
    r.quad.size_s = size_s;
    r.quad.size_t = size_t;
    r.material = material;
    surfaces.push_back(r);
  }

  // An axis-aligned block; `bottom` adds the downward face (for blocks off the floor).
  void AddBlock(const Vector3d& lo, const Vector3d& hi, bool bottom, bool top = true) {
    const Vector3d d = hi - lo;
    const Vector3d x = Vector3d::UnitX(), y = Vector3d::UnitY(), z = Vector3d::UnitZ();
    Add(lo, x, z, d.x(), d.z(), Material::kObject);                                // y = lo face
    Add(Vector3d(lo.x(), hi.y(), lo.z()), x, z, d.x(), d.z(), Material::kObject);  // y = hi face
    Add(lo, y, z, d.y(), d.z(), Material::kObject);                                // x = lo face
    Add(Vector3d(hi.x(), lo.y(), lo.z()), y, z, d.y(), d.z(), Material::kObject);  // x = hi face
    if (top) Add(Vector3d(lo.x(), lo.y(), hi.z()), x, y, d.x(), d.y(), Material::kObject);
    if (bottom) Add(lo, x, y, d.x(), d.y(), Material::kObject);
  }

  bool Overlaps(const AlignedBox& box, double gap) const {
    for (const AlignedBox& o : occupied) {
      if ((box.min.array() - gap < o.max.array()).all() &&
          (box.max.array() + gap > o.min.array()).all()) {
        return true;
      }
    }
    return false;
  }
};

// A closed box of walls [0, size]: floor, ceiling and four walls, each split into panels of at
// most `panel` metres along its length so that every panel gets its own texture.
void AddEnclosure(Builder& b, const Vector3d& size, double panel) {
  const Vector3d x = Vector3d::UnitX(), y = Vector3d::UnitY(), z = Vector3d::UnitZ();
  const int nx = std::max(1, static_cast<int>(std::ceil(size.x() / panel)));
  const double px = size.x() / nx;
  for (int i = 0; i < nx; ++i) {
    const double x0 = i * px;
    b.Add(Vector3d(x0, 0, 0), x, y, px, size.y(), Material::kFloor);
    b.Add(Vector3d(x0, 0, size.z()), x, y, px, size.y(), Material::kCeiling);
    b.Add(Vector3d(x0, 0, 0), x, z, px, size.z(), Material::kWall);
    b.Add(Vector3d(x0, size.y(), 0), x, z, px, size.z(), Material::kWall);
  }
  b.Add(Vector3d(0, 0, 0), y, z, size.y(), size.z(), Material::kWall);
  b.Add(Vector3d(size.x(), 0, 0), y, z, size.y(), size.z(), Material::kWall);
}

// A table: top slab plus four legs.
void AddTable(Builder& b, const Vector3d& lo, const Vector3d& hi) {
  const double top = 0.04, leg = 0.05;
  b.AddBlock(Vector3d(lo.x(), lo.y(), hi.z() - top), hi, /*bottom=*/true);
  for (int i = 0; i < 4; ++i) {
    const double lx = (i & 1) ? hi.x() - leg : lo.x();
    const double ly = (i & 2) ? hi.y() - leg : lo.y();
    b.AddBlock(Vector3d(lx, ly, 0), Vector3d(lx + leg, ly + leg, hi.z() - top), false, false);
  }
}

// Places objects inside `band` metres of the side walls of the enclosure [0, size] (all four walls
// for a room, only the long walls for a corridor). Returns the number placed.
int PlaceObjects(Builder& b, const Vector3d& size, double band, int count, bool corridor,
                 Random& rng) {
  int placed = 0;
  for (int attempt = 0; attempt < 40 * count && placed < count; ++attempt) {
    const int kind =
        rng.UniformInt(0, corridor ? 2 : 3);  // 0 box, 1 cabinet, 2 pillar/stack, 3 table
    double w = rng.Uniform(0.35, 0.9), d = rng.Uniform(0.3, band), h = rng.Uniform(0.3, 0.9);
    if (kind == 1) {
      w = rng.Uniform(0.6, 1.2);
      d = rng.Uniform(0.3, std::min(0.5, band));
      h = rng.Uniform(1.2, std::min(2.0, size.z() - 0.3));
    } else if (kind == 2) {
      w = rng.Uniform(0.25, 0.45);
      d = std::min(w, band);
      h = corridor ? size.z() : rng.Uniform(0.9, 1.5);
    } else if (kind == 3) {
      w = rng.Uniform(0.8, 1.4);
      d = rng.Uniform(0.6, std::min(0.8, band));
      h = 0.74;
    }
    // Which wall: 0 y = 0, 1 y = max, 2 x = 0, 3 x = max (corridors: only the long walls).
    const int wall = rng.UniformInt(0, corridor ? 1 : 3);
    const bool along_x = wall < 2;
    const double length = along_x ? size.x() : size.y();
    const double margin = corridor ? 1.0 : 0.05;
    if (w + 2 * margin > length) continue;
    const double pos = rng.Uniform(margin, length - margin - w);
    const double gap = rng.Uniform(0.0, 0.06);  // distance from the wall
    Vector3d lo, hi;
    if (along_x) {
      const double y0 = wall == 0 ? gap : size.y() - gap - d;
      lo = Vector3d(pos, y0, 0);
      hi = Vector3d(pos + w, y0 + d, h);
    } else {
      const double x0 = wall == 2 ? gap : size.x() - gap - d;
      lo = Vector3d(x0, pos, 0);
      hi = Vector3d(x0 + d, pos + w, h);
    }
    AlignedBox box{lo, hi};
    if (b.Overlaps(box, 0.05)) continue;
    b.occupied.push_back(box);
    if (kind == 3) {
      AddTable(b, lo, hi);
    } else {
      b.AddBlock(lo, hi, false, /*top=*/hi.z() < size.z() - 1e-6);
      if (kind == 0 && rng.Uniform() < 0.4) {  // a smaller box stacked on top
        // Two draws, one per declarator, in the order GCC evaluated them as arguments of one
        // constructor (right to left; clang goes left to right, which rendered other scenes).
        const double inset_y = rng.Uniform(0.02, 0.1), inset_x = rng.Uniform(0.02, 0.1);
        const Vector3d inset(inset_x, inset_y, 0.0);
        const Vector3d top_lo(lo.x() + inset.x(), lo.y() + inset.y(), hi.z());
        const Vector3d top_hi(hi.x() - inset.y(), hi.y() - inset.x(),
                              hi.z() + rng.Uniform(0.2, 0.5));
        if ((top_hi - top_lo).minCoeff() > 0.1) b.AddBlock(top_lo, top_hi, false);
      }
    }
    ++placed;
  }
  return placed;
}

ProceduralTextureOptions MaterialLook(Material m, bool colour, bool corridor, double contrast_scale,
                                      Random& rng) {
  ProceduralTextureOptions o;
  o.colour = colour;
  const auto u = [&rng](double lo, double hi) { return static_cast<float>(rng.Uniform(lo, hi)); };
  float base = 0.5f;
  switch (m) {
    case Material::kWall:
      base = u(0.4, 0.78);
      o.contrast = u(0.035, 0.08);
      o.noise_amplitude = u(0.04, 0.08);
      o.max_radius = u(40, 160);
      o.num_decals = corridor ? rng.UniformInt(0, 2) : rng.UniformInt(2, 6);
      o.skirting_height = rng.Uniform() < 0.9 ? rng.UniformInt(20, 40) : 0;
      o.num_doors = rng.Uniform() < 0.5 ? 1 : 0;
      break;
    case Material::kFloor:
      base = u(0.4, 0.6);
      o.contrast = u(0.06, 0.12);
      o.max_radius = u(30, 150);
      o.grain_stretch = rng.Uniform() < 0.5 ? u(3, 8) : 1.0f;
      o.noise_amplitude = u(0.03, 0.06);
      o.num_strips = corridor ? rng.UniformInt(3, 8) : rng.UniformInt(12, 24);
      break;
    case Material::kCeiling:
      base = u(0.7, 0.85);
      o.contrast = u(0.03, 0.06);
      o.max_radius = u(80, 300);
      o.num_decals = rng.UniformInt(0, 1);
      break;
    case Material::kObject:
      base = rng.Uniform() < 0.4 ? u(0.08, 0.2) : u(0.35, 0.85);
      o.contrast = u(0.08, 0.18);
      o.max_radius = u(20, 120);
      o.square_fraction = u(0.3, 0.8);
      o.num_decals = rng.Uniform() < 0.4 ? 1 : 0;
      o.num_strips = rng.UniformInt(0, 2);
      break;
  }
  o.contrast *= static_cast<float>(contrast_scale);
  o.grain_amplitude = u(0.01, 0.025) * static_cast<float>(contrast_scale);
  o.min_radius = u(3.0, 6.0);
  o.small_leaf_contrast = u(0.15, 0.3);
  // A tint per surface (only visible in colour scenes): muted walls, more colourful objects.
  const float sat = m == Material::kObject ? 0.12f : 0.04f;
  o.base_colour = Rgb(base + u(-sat, sat), base + u(-sat, sat), base + u(-sat, sat));
  o.base_colour = o.base_colour.cwiseMax(0.05f).cwiseMin(0.95f);
  return o;
}

void AddLights(Scene& scene, const Vector3d& size, bool corridor) {
  const double z = size.z() - 0.15;
  if (corridor) {
    for (double x = 1.5; x < size.x(); x += 3.0) {
      scene.lights.push_back({Vector3d(x, size.y() / 2, z), 1.0, 1.5});
    }
  } else {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        scene.lights.push_back(
            {Vector3d((0.27 + 0.46 * i) * size.x(), (0.27 + 0.46 * j) * size.y(), z), 1.0, 1.5});
      }
    }
  }
  // Normalise: irradiance 1 on the floor below the middle of the scene.
  const Vector3d probe(size.x() / 2, size.y() / 2, 0.0);
  double e = 0.0;
  for (const PointLight& l : scene.lights) {
    const Vector3d d = l.position - probe;
    e += std::max(0.0, d.normalized().z()) / (d.squaredNorm() + l.falloff * l.falloff);
  }
  const double scale = (1.0 - scene.ambient) / std::max(e, 1e-9);
  for (PointLight& l : scene.lights) l.intensity = scale;
}

}  // namespace

Vector3d Quad::ClosestPoint(const Vector3d& point) const {
  const Vector3d d = point - origin;
  const double a = std::clamp(d.dot(axis_s), 0.0, size_s);
  const double b = std::clamp(d.dot(axis_t), 0.0, size_t);
  return origin + a * axis_s + b * axis_t;
}

double Scene::DistanceToGeometry(const Vector3d& point) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Quad& q : quads) best = std::min(best, (q.ClosestPoint(point) - point).norm());
  return best;
}

double Scene::Irradiance(const Vector3d& point, const Vector3d& normal) const {
  double e = ambient;
  for (const PointLight& l : lights) {
    const Vector3d d = l.position - point;
    const double d2 = d.squaredNorm();
    const double cos_theta = normal.dot(d) / std::sqrt(std::max(d2, 1e-12));
    if (cos_theta > 0.0) e += l.intensity * cos_theta / (d2 + l.falloff * l.falloff);
  }
  return e;
}

bool SceneOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(texel_size >= 0.0005 && texel_size <= 0.05))
    return fail("texel_size must be in [0.5 mm, 5 cm]");
  const Vector3d& s = type == SceneType::kRoom ? room_size : corridor_size;
  if (!(s.minCoeff() >= 1.5) || s.maxCoeff() > 100.0)
    return fail("scene dimensions must be in [1.5, 100] m");
  if (num_objects < 0 || num_objects > 200) return fail("num_objects must be in [0, 200]");
  if (!(clearance > 0.05)) return fail("clearance must be > 5 cm");
  if (!(contrast_scale >= 0.0 && contrast_scale <= 5.0))
    return fail("contrast_scale must be in [0, 5]");
  if (!(corridor_panel_length >= 0.5)) return fail("corridor_panel_length must be >= 0.5 m");
  return true;
}

Scene BuildScene(const SceneOptions& options, uint64_t seed, int num_threads) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("SceneOptions: " + why);
  const bool corridor = options.type == SceneType::kCorridor;
  const Vector3d size = corridor ? options.corridor_size : options.room_size;
  Random rng(internal::MixSeed(seed, internal::kStreamScene));
  Builder b;
  AddEnclosure(b, size, corridor ? options.corridor_panel_length : 1e9);
  const double band = corridor ? 0.4 : 1.0;
  PlaceObjects(b, size, band, options.num_objects, corridor, rng);

  Scene scene;
  scene.colour = options.colour;
  scene.bounds = AlignedBox{Vector3d::Zero(), size};
  const double side = band + options.clearance;
  const double end = corridor ? options.clearance + 0.4 : side;
  AddLights(scene, size, corridor);
  scene.free_space.min = Vector3d(end, side, options.clearance + 0.2);
  scene.free_space.max = Vector3d(size.x() - end, size.y() - side, size.z() - options.clearance);
  if (corridor) {  // the corridor's y range is centred on 0 in the world frame
    for (SurfaceRecipe& r : b.surfaces) r.quad.origin.y() -= size.y() / 2;
    scene.bounds.min.y() -= size.y() / 2;
    scene.bounds.max.y() -= size.y() / 2;
    scene.free_space.min.y() -= size.y() / 2;
    scene.free_space.max.y() -= size.y() / 2;
    for (PointLight& l : scene.lights) l.position.y() -= size.y() / 2;
  }

  // Texture recipes are drawn in surface order from one stream, so they do not depend on threads.
  const int n = static_cast<int>(b.surfaces.size());
  std::vector<ProceduralTextureOptions> looks(n);
  Random look_rng(internal::MixSeed(seed, internal::kStreamTextures));
  for (int i = 0; i < n; ++i) {
    SurfaceRecipe& r = b.surfaces[i];
    r.quad.texel_size = options.texel_size;
    r.quad.texture = i;
    looks[i] = MaterialLook(r.material, options.colour, corridor, options.contrast_scale, look_rng);
    looks[i].width = std::max(4, static_cast<int>(std::ceil(r.quad.size_s / options.texel_size)));
    looks[i].height = std::max(4, static_cast<int>(std::ceil(r.quad.size_t / options.texel_size)));
    // MaterialLook sizes features for 3 mm texels; doors are 0.9 m wide whatever the texel size.
    looks[i].skirting_height =
        static_cast<int>(std::lround(looks[i].skirting_height * 0.003 / options.texel_size));
    looks[i].door_scale = static_cast<float>(0.9 / options.texel_size);
  }
  scene.textures.resize(n);
  internal::ParallelFor(n, num_threads, [&](int i) {
    cv::Mat image;
    if (i < static_cast<int>(options.texture_images.size())) {
      image = LoadTextureImage(options.texture_images[i], options.colour, looks[i].width,
                               looks[i].height);
    } else {
      image = MakeProceduralTextureImage(looks[i], internal::MixSeed(seed, 1000 + i));
    }
    scene.textures[i] = std::make_shared<const Texture>(image);
  });
  for (const SurfaceRecipe& r : b.surfaces) scene.quads.push_back(r.quad);
  VLOG(1) << "synth scene: " << scene.quads.size() << " quads, " << scene.lights.size()
          << " lights";
  return scene;
}

}  // namespace dfslam::synth
