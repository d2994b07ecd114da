// A synthetic indoor scene: textured planar rectangles (walls, floor, ceiling, boxes and
// furniture-like blocks), point lights for smooth shading, and the free space in which a camera
// path may move without touching geometry.
//
// World frame: z up, the floor at z = 0, metres. A Scene is immutable after it is built and may be
// rendered from any number of threads.
#ifndef DFSLAM_SYNTH_SCENE_H_
#define DFSLAM_SYNTH_SCENE_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dfslam/synth/texture.h"

namespace dfslam::synth {

// A textured rectangle {origin + a * axis_s + b * axis_t : a in [0, size_s], b in [0, size_t]}.
// The texture's texel (i, j) covers a in [i, i+1) * texel_size, b in [j, j+1) * texel_size.
// Quads are two-sided.
struct Quad {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // corner at texture coordinate (0, 0), world
  Eigen::Vector3d axis_s = Eigen::Vector3d::UnitX();  // unit vector of the texture s axis, world
  Eigen::Vector3d axis_t = Eigen::Vector3d::UnitY();  // unit vector of the t axis, orthogonal to s
  double size_s = 1.0;                                // extent along axis_s, metres
  double size_t = 1.0;                                // extent along axis_t, metres
  double texel_size = 0.003;                          // metres per texel
  int texture = 0;                                    // index into Scene::textures
  Eigen::Vector3d Normal() const { return axis_s.cross(axis_t); }
  // Closest point of the rectangle to `point` (world).
  Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& point) const;
};

// An isotropic point light with a soft 1 / (d^2 + falloff^2) fall-off (Lambertian surfaces).
struct PointLight {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world
  double intensity = 1.0;                              // irradiance at d = 0 (surface facing it)
  double falloff = 1.5;                                // metres
};

// Axis-aligned box in the world frame.
struct AlignedBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  Eigen::Vector3d Centre() const { return 0.5 * (min + max); }
};

struct Scene {
  std::vector<Quad> quads;
  std::vector<std::shared_ptr<const Texture>> textures;
  std::vector<PointLight> lights;
  double ambient = 0.45;  // irradiance added everywhere
  bool colour = false;    // textures have 3 channels (RGB) instead of 1
  // Region where a camera may move: at least SceneOptions::clearance from every quad.
  AlignedBox free_space;
  // The whole enclosure (inside of the walls).
  AlignedBox bounds;

  // Smallest distance from `point` to any quad (metres).
  double DistanceToGeometry(const Eigen::Vector3d& point) const;
  // Irradiance at a surface point with the given unit normal (faces the viewer).
  double Irradiance(const Eigen::Vector3d& point, const Eigen::Vector3d& normal) const;
};

enum class SceneType {
  kRoom,      // a closed room with boxes and furniture along the walls
  kCorridor,  // a long closed corridor along +x with cabinets and pillars along the walls
};

struct SceneOptions {
  SceneType type = SceneType::kRoom;
  bool colour = false;        // RGB textures (TUM-like) instead of gray (EuRoC-like)
  double texel_size = 0.003;  // metres per texel of every procedural texture (2-4 mm)
  // Room: inside dimensions (x, y, z) in metres.
  Eigen::Vector3d room_size{6.0, 5.0, 2.7};
  // Corridor: length along x, width along y, height, in metres.
  Eigen::Vector3d corridor_size{22.0, 2.6, 2.7};
  double corridor_panel_length = 3.5;  // walls are split into panels with their own texture
  int num_objects = 10;         // boxes / blocks / tables (room) or cabinets / pillars (corridor)
  double clearance = 0.6;       // free_space keeps this distance from all geometry (metres)
  double contrast_scale = 1.0;  // multiplies the contrast of every procedural texture
  // Optional image files mapped onto surfaces instead of procedural textures (each image is
  // resized to cover one whole surface; surfaces beyond the list stay procedural).
  std::vector<std::string> texture_images;
  bool Check(std::string* why) const;
};

// Builds the scene; deterministic in (options, seed). Throws FileError for unreadable
// texture_images and InvalidArgument for invalid options. Textures are generated with up to
// `num_threads` threads (the result does not depend on it).
Scene BuildScene(const SceneOptions& options, uint64_t seed, int num_threads = 2);

}  // namespace dfslam::synth

#endif  // DFSLAM_SYNTH_SCENE_H_
