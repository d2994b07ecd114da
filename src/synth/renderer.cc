#include "dfslam/synth/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "synth/seed.h"

namespace dfslam::synth {
namespace internal {

// Irradiance of one quad on a regular grid of nodes, for both sides.
struct Lightmap {
  int nx = 0, ny = 0;              // nodes along s and t
  double texels_per_node_s = 1.0;  // node spacing in texels
  double texels_per_node_t = 1.0;
  std::vector<float> front, back;  // normal axis_s x axis_t, and its opposite; row-major (t, s)

  double At(bool back_side, double s, double t) const {
    const double gx = std::clamp(s / texels_per_node_s, 0.0, nx - 1.0);
    const double gy = std::clamp(t / texels_per_node_t, 0.0, ny - 1.0);
    const int x0 = std::min(static_cast<int>(gx), nx - 2),
              y0 = std::min(static_cast<int>(gy), ny - 2);
    const double ax = gx - x0, ay = gy - y0;
    const float* m = (back_side ? back : front).data() + static_cast<size_t>(y0) * nx + x0;
    return (1 - ay) * ((1 - ax) * m[0] + ax * m[1]) + ay * ((1 - ax) * m[nx] + ax * m[nx + 1]);
  }
};

struct Lighting {
  std::vector<Lightmap> maps;  // one per quad
};

}  // namespace internal

namespace {

using Eigen::Vector3d;

constexpr int kRowBlock = 8;  // rows per parallel work item

// A quad expressed in the camera frame, ready for per-pixel intersection. With the ray
// d = (xn, yn, 1) of normalized image coordinates, the hit is z * d with z = c / (n . d), and the
// texel coordinates are s = z (us . d) - s0, t = z (vs . d) - t0.
struct QuadView {
  Vector3d n;       // unit normal, camera frame
  double c = 0.0;   // n . origin
  Vector3d us, vs;  // texture axes divided by the texel size, camera frame
  double s0 = 0.0, t0 = 0.0;
  double smax = 0.0, tmax = 0.0;         // extents in texels
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // projected bounding box in pixels (inclusive)
};

struct LightView {
  Vector3d position;  // camera frame
  double intensity;
  double falloff2;
};

struct Frame {
  double fx, fy, cx, cy;
  int width, height;
  std::vector<QuadView> quads;
  std::vector<LightView> lights;
  const internal::Lighting* lighting = nullptr;  // precomputed irradiance, or null: exact
};

// Projected bounding box of the part of the quad in front of the near plane.
void ProjectBounds(const Camera& cam, const Vector3d corners[4], double near, QuadView& q) {
  std::vector<Vector3d> poly;
  for (int i = 0; i < 4; ++i) {  // clip the polygon against z >= near (Sutherland-Hodgman)
    const Vector3d& a = corners[i];
    const Vector3d& b = corners[(i + 1) % 4];
    const bool ina = a.z() >= near, inb = b.z() >= near;
    if (ina) poly.push_back(a);
    if (ina != inb) poly.push_back(a + (b - a) * ((near - a.z()) / (b.z() - a.z())));
  }
  if (poly.empty()) return;
  double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
  for (const Vector3d& p : poly) {
    const double u = cam.fx * p.x() / p.z() + cam.cx, v = cam.fy * p.y() / p.z() + cam.cy;
    umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, v),
    vmax = std::max(vmax, v);
  }
  // Pixel i covers [i - 0.5, i + 0.5]; one pixel of slack for rounding and edge anti-aliasing.
  q.x0 = static_cast<int>(std::max(0.0, std::floor(umin) - 1.0));
  q.x1 = static_cast<int>(std::min(cam.width - 1.0, std::ceil(umax) + 1.0));
  q.y0 = static_cast<int>(std::max(0.0, std::floor(vmin) - 1.0));
  q.y1 = static_cast<int>(std::min(cam.height - 1.0, std::ceil(vmax) + 1.0));
}

Frame SetUp(const Scene& scene, const Camera& cam, const Rigid3d& world_from_cam, double near) {
  Frame f{cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height, {}, {}};
  const Rigid3d cam_from_world = world_from_cam.Inverse();
  const Eigen::Matrix3d r = cam_from_world.rotation.toRotationMatrix();
  f.quads.resize(scene.quads.size());
  for (size_t i = 0; i < scene.quads.size(); ++i) {
    const Quad& quad = scene.quads[i];
    QuadView& q = f.quads[i];
    const Vector3d o = cam_from_world * quad.origin;
    const Vector3d s = r * quad.axis_s, t = r * quad.axis_t;
    q.n = s.cross(t).normalized();
    q.c = q.n.dot(o);
    q.us = s / quad.texel_size;
    q.vs = t / quad.texel_size;
    q.s0 = q.us.dot(o);
    q.t0 = q.vs.dot(o);
    q.smax = quad.size_s / quad.texel_size;
    q.tmax = quad.size_t / quad.texel_size;
    if (std::abs(q.c) < 1e-9) continue;  // the camera lies in the quad's plane: it is invisible
    const Vector3d corners[4] = {o, o + s * quad.size_s, o + s * quad.size_s + t * quad.size_t,
                                 o + t * quad.size_t};
    ProjectBounds(cam, corners, near, q);
  }
  for (const PointLight& l : scene.lights) {
    f.lights.push_back({cam_from_world * l.position, l.intensity, l.falloff * l.falloff});
  }
  return f;
}

// Intersects the ray (xn, yn, 1) with quad q; returns z or a negative value for no hit.
inline double Intersect(const QuadView& q, double xn, double yn, double near) {
  const double nd = q.n.x() * xn + q.n.y() * yn + q.n.z();
  if (std::abs(nd) < 1e-12) return -1.0;
  const double z = q.c / nd;
  if (z <= near) return -1.0;
  const double s = z * (q.us.x() * xn + q.us.y() * yn + q.us.z()) - q.s0;
  if (s < 0.0 || s > q.smax) return -1.0;
  const double t = z * (q.vs.x() * xn + q.vs.y() * yn + q.vs.z()) - q.t0;
  if (t < 0.0 || t > q.tmax) return -1.0;
  return z;
}

// Pass 1 over rows [y0, y1): nearest quad and its depth per pixel.
void VisibilityPass(const Frame& f, double near, int y0, int y1, cv::Mat& zbuf, cv::Mat& ids) {
  for (size_t qi = 0; qi < f.quads.size(); ++qi) {
    const QuadView& q = f.quads[qi];
    const int ya = std::max(y0, q.y0), yb = std::min(y1 - 1, q.y1);
    for (int y = ya; y <= yb; ++y) {
      float* zrow = zbuf.ptr<float>(y);
      int* idrow = ids.ptr<int>(y);
      const double yn = (y - f.cy) / f.fy;
      const double nd_row = q.n.y() * yn + q.n.z();
      const double us_row = q.us.y() * yn + q.us.z(), vs_row = q.vs.y() * yn + q.vs.z();
      for (int x = q.x0; x <= q.x1; ++x) {
        const double xn = (x - f.cx) / f.fx;
        const double nd = q.n.x() * xn + nd_row;
        if (std::abs(nd) < 1e-12) continue;
        const double z = q.c / nd;
        if (z <= near || z >= zrow[x]) continue;
        const double s = z * (q.us.x() * xn + us_row) - q.s0;
        if (s < 0.0 || s > q.smax) continue;
        const double t = z * (q.vs.x() * xn + vs_row) - q.t0;
        if (t < 0.0 || t > q.tmax) continue;
        zrow[x] = static_cast<float>(z);
        idrow[x] = static_cast<int>(qi);
      }
    }
  }
}

// Radiance of the hit of ray (xn, yn, 1) on quad qi (which the ray is known to hit).
void Shade(const Scene& scene, const Frame& f, int qi, double xn, double yn, int max_aniso,
           float* out) {
  const QuadView& q = f.quads[qi];
  const double nd = q.n.x() * xn + q.n.y() * yn + q.n.z();
  const double z = q.c / nd;
  const double usd = q.us.x() * xn + q.us.y() * yn + q.us.z();
  const double vsd = q.vs.x() * xn + q.vs.y() * yn + q.vs.z();
  const double s = z * usd - q.s0, t = z * vsd - q.t0;
  // Exact derivatives of (s, t) with respect to the pixel coordinates (u, v).
  const double ds_du = z * (q.us.x() - usd * q.n.x() / nd) / f.fx;
  const double dt_du = z * (q.vs.x() - vsd * q.n.x() / nd) / f.fx;
  const double ds_dv = z * (q.us.y() - usd * q.n.y() / nd) / f.fy;
  const double dt_dv = z * (q.vs.y() - vsd * q.n.y() / nd) / f.fy;
  const Texture& tex = *scene.textures[scene.quads[qi].texture];
  tex.Sample(static_cast<float>(s), static_cast<float>(t), static_cast<float>(ds_du),
             static_cast<float>(dt_du), static_cast<float>(ds_dv), static_cast<float>(dt_dv),
             max_aniso, out);
  // Lambertian irradiance of the side facing the camera (nd > 0: the back of the quad).
  double e = scene.ambient;
  if (f.lighting != nullptr) {
    e = f.lighting->maps[qi].At(nd > 0.0, s, t);
  } else {
    const Vector3d p(z * xn, z * yn, z);
    const Vector3d n = nd > 0.0 ? Vector3d(-q.n) : q.n;
    for (const LightView& l : f.lights) {
      const Vector3d d = l.position - p;
      const double d2 = d.squaredNorm();
      const double cos_theta = n.dot(d) / std::sqrt(std::max(d2, 1e-12));
      if (cos_theta > 0.0) e += l.intensity * cos_theta / (d2 + l.falloff2);
    }
  }
  for (int c = 0; c < tex.channels(); ++c) out[c] *= static_cast<float>(e);
}

// Nearest of the candidate quads hit by the ray, or -1.
int NearestAmong(const Frame& f, const int* candidates, int count, double xn, double yn,
                 double near) {
  int best = -1;
  double best_z = std::numeric_limits<double>::infinity();
  for (int k = 0; k < count; ++k) {
    const double z = Intersect(f.quads[candidates[k]], xn, yn, near);
    if (z > 0.0 && z < best_z) best_z = z, best = candidates[k];
  }
  return best;
}

// Pass 2 over rows [y0, y1): shades each pixel once (2x2 samples on silhouettes).
void ShadingPass(const Scene& scene, const Frame& f, const RenderOptions& o, const cv::Mat& ids,
                 int y0, int y1, cv::Mat& radiance) {
  const int channels = radiance.channels();
  for (int y = y0; y < y1; ++y) {
    float* out = radiance.ptr<float>(y);
    const int* idrow = ids.ptr<int>(y);
    const double yn = (y - f.cy) / f.fy;
    for (int x = 0; x < f.width; ++x) {
      float* px = out + x * channels;
      const int qi = idrow[x];
      int cand[9];
      int ncand = 0;
      bool edge = false;
      if (o.edge_antialiasing) {
        for (int dy = -1; dy <= 1; ++dy) {
          const int yy = std::clamp(y + dy, 0, f.height - 1);
          const int* r = ids.ptr<int>(yy);
          for (int dx = -1; dx <= 1; ++dx) {
            const int id = r[std::clamp(x + dx, 0, f.width - 1)];
            if (id != qi) edge = true;
            if (id >= 0 && std::find(cand, cand + ncand, id) == cand + ncand) cand[ncand++] = id;
          }
        }
      }
      const double xn = (x - f.cx) / f.fx;
      if (!edge) {
        if (qi < 0) {
          std::fill(px, px + channels, 0.0f);
        } else {
          Shade(scene, f, qi, xn, yn, o.max_anisotropy, px);
        }
        continue;
      }
      float acc[3] = {0, 0, 0}, sample[3];
      for (int k = 0; k < 4; ++k) {
        const double sx = xn + ((k & 1) ? 0.25 : -0.25) / f.fx;
        const double sy = yn + ((k & 2) ? 0.25 : -0.25) / f.fy;
        const int hit = NearestAmong(f, cand, ncand, sx, sy, o.near_plane);
        if (hit < 0) continue;
        Shade(scene, f, hit, sx, sy, o.max_anisotropy, sample);
        for (int c = 0; c < channels; ++c) acc[c] += sample[c];
      }
      for (int c = 0; c < channels; ++c) px[c] = 0.25f * acc[c];
    }
  }
}

std::shared_ptr<const internal::Lighting> BuildLighting(const Scene& scene, double spacing) {
  auto lighting = std::make_shared<internal::Lighting>();
  for (const Quad& q : scene.quads) {
    internal::Lightmap m;
    m.nx = std::max(2, static_cast<int>(std::ceil(q.size_s / spacing)) + 1);
    m.ny = std::max(2, static_cast<int>(std::ceil(q.size_t / spacing)) + 1);
    m.texels_per_node_s = q.size_s / q.texel_size / (m.nx - 1);
    m.texels_per_node_t = q.size_t / q.texel_size / (m.ny - 1);
    const Vector3d n = q.Normal();
    for (int j = 0; j < m.ny; ++j) {
      for (int i = 0; i < m.nx; ++i) {
        const Vector3d p = q.origin + (q.size_s * i / (m.nx - 1)) * q.axis_s +
                           (q.size_t * j / (m.ny - 1)) * q.axis_t;
        m.front.push_back(static_cast<float>(scene.Irradiance(p, n)));
        m.back.push_back(static_cast<float>(scene.Irradiance(p, -n)));
      }
    }
    lighting->maps.push_back(std::move(m));
  }
  return lighting;
}

void CheckCamera(const Camera& camera) {
  std::string why;
  if (!camera.Check(&why)) throw InvalidArgument("Renderer: invalid camera: " + why);
  if (camera.HasDistortion()) {
    throw InvalidArgument("Renderer: only undistorted pinhole cameras are supported");
  }
}

}  // namespace

bool RenderOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (num_threads < 1 || num_threads > 64) return fail("num_threads must be in [1, 64]");
  if (max_anisotropy < 1 || max_anisotropy > 32) return fail("max_anisotropy must be in [1, 32]");
  if (supersample < 1 || supersample > 8) return fail("supersample must be in [1, 8]");
  if (!(near_plane > 0.0)) return fail("near_plane must be > 0");
  if (!(lightmap_spacing >= 0.0 && lightmap_spacing <= 1.0)) {
    return fail("lightmap_spacing must be in [0, 1] m");
  }
  return true;
}

Renderer::Renderer(const Scene& scene, const RenderOptions& options)
    : scene_(scene), options_(options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument("RenderOptions: " + why);
  for (const Quad& q : scene.quads) {
    CHECK_GE(q.texture, 0);
    CHECK_LT(q.texture, static_cast<int>(scene.textures.size()));
  }
  if (options.lightmap_spacing > 0.0) lighting_ = BuildLighting(scene, options.lightmap_spacing);
}

RenderedView Renderer::Render(const Camera& camera, const Rigid3d& world_from_cam,
                              bool with_depth) const {
  CheckCamera(camera);
  const int n = options_.supersample;
  Camera shading_cam = camera;
  if (n > 1) {  // sample k of pixel i sits at i + (k + 0.5) / n - 0.5
    shading_cam.width = camera.width * n;
    shading_cam.height = camera.height * n;
    shading_cam.fx = camera.fx * n;
    shading_cam.fy = camera.fy * n;
    shading_cam.cx = (camera.cx + 0.5) * n - 0.5;
    shading_cam.cy = (camera.cy + 0.5) * n - 0.5;
  }
  Frame f = SetUp(scene_, shading_cam, world_from_cam, options_.near_plane);
  f.lighting = lighting_.get();
  cv::Mat zbuf(f.height, f.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat ids(f.height, f.width, CV_32S, cv::Scalar(-1));
  const int blocks = (f.height + kRowBlock - 1) / kRowBlock;
  auto rows = [&](int b, int* y0, int* y1) {
    *y0 = b * kRowBlock;
    *y1 = std::min(f.height, *y0 + kRowBlock);
  };
  internal::ParallelFor(blocks, options_.num_threads, [&](int b) {
    int y0, y1;
    rows(b, &y0, &y1);
    VisibilityPass(f, options_.near_plane, y0, y1, zbuf, ids);
  });
  cv::Mat radiance(f.height, f.width, scene_.colour ? CV_32FC3 : CV_32FC1);
  internal::ParallelFor(blocks, options_.num_threads, [&](int b) {
    int y0, y1;
    rows(b, &y0, &y1);
    ShadingPass(scene_, f, options_, ids, y0, y1, radiance);
  });
  RenderedView view;
  if (n == 1) {
    view.radiance = radiance;
    if (with_depth) {
      view.depth = zbuf;
      view.depth.setTo(0.0f, ids < 0);
    }
    return view;
  }
  cv::resize(radiance, view.radiance, cv::Size(camera.width, camera.height), 0, 0, cv::INTER_AREA);
  if (with_depth) {  // depth at the pixel centres: a visibility pass at the output resolution
    const Frame g = SetUp(scene_, camera, world_from_cam, options_.near_plane);
    cv::Mat z(camera.height, camera.width, CV_32F,
              cv::Scalar(std::numeric_limits<float>::infinity()));
    cv::Mat id(camera.height, camera.width, CV_32S, cv::Scalar(-1));
    VisibilityPass(g, options_.near_plane, 0, camera.height, z, id);
    z.setTo(0.0f, id < 0);
    view.depth = z;
  }
  return view;
}

RayHit Renderer::CastRay(const Camera& camera, const Rigid3d& world_from_cam,
                         const Eigen::Vector2d& pixel) const {
  CheckCamera(camera);
  const Frame f = SetUp(scene_, camera, world_from_cam, options_.near_plane);
  const double xn = (pixel.x() - camera.cx) / camera.fx, yn = (pixel.y() - camera.cy) / camera.fy;
  RayHit hit;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < f.quads.size(); ++i) {
    const double z = Intersect(f.quads[i], xn, yn, options_.near_plane);
    if (z > 0.0 && z < best) best = z, hit.quad = static_cast<int>(i);
  }
  if (hit.quad < 0) return hit;
  const QuadView& q = f.quads[hit.quad];
  hit.valid = true;
  hit.depth = best;
  const Vector3d d(xn, yn, 1.0);
  hit.texel = Eigen::Vector2d(best * q.us.dot(d) - q.s0, best * q.vs.dot(d) - q.t0);
  hit.point_in_world = world_from_cam * (best * d);
  return hit;
}

}  // namespace dfslam::synth
