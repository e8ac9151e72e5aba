// softmarch/core/render.h — the render capability: the camera model, the shading equations every
// renderer uses, per-frame statistics, and the interface each backend implements.
//
// Conventions (docs/raymarch.md derives and discusses them):
// - Camera: pinhole at eye, f = normalize(target − eye), r = normalize(f × up), u = r × f (as
//   gluLookAt); pixel (i, j), i the column from the left and j the row from the top, is sampled
//   through its centre: d = normalize(f + ((2(i+0.5)/W − 1)·tan(fov/2)·W/H)·r + ((1 − 2(j+0.5)/H)·tan(fov/2))·u).
// - Hit rule: absolute ε. A ray hits at the first march point where f(p)/L < ε (L the field's
//   Lipschitz bound); it misses when t > max_distance; it is capped when max_steps steps did
//   neither. A ray whose origin is inside (f < 0 at t = 0) hits at t = 0.
// - Depth: t along the unit ray direction; +inf for a miss; NaN for a capped ray.
// - Colour (linear RGB): a miss is the background; a capped ray is kCapColor (magenta), so it is
//   never silently shaded as a hit or a miss; a hit is shade() below.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/math.h"
#include "core/scene.h"

namespace softmarch {

inline const Vec3d kCapColor{1.0, 0.0, 1.0};

// The camera basis and the ray through any image-plane position.
struct CameraFrame {
  Vec3d eye, f, r, u;
  double tan_half_fov = 0, aspect = 1;  // aspect = W / H
  int width = 0, height = 0;
  explicit CameraFrame(const Camera& c);
  CameraFrame(const Camera& c, int width, int height);
  // Unit direction through image position (x, y) in pixels (x from the left, y from the top):
  // the pixel centre of (i, j) is (i + 0.5, j + 0.5).
  Vec3d direction(double x, double y) const;
};

// What a shading point knows.
struct ShadePoint {
  Vec3d p;        // hit position
  Vec3d n;        // unit outward normal
  Vec3d view;     // unit ray direction (from the eye towards p)
  Vec3d albedo;   // the winning primitive's colour
  double ao = 1;  // ambient occlusion factor in [0, 1] (1 when off)
};

// The direction towards light l from p (unit), and the distance to it (+inf for directional).
void light_direction(const Light& l, const Vec3d& p, Vec3d* to_light, double* distance);

// The shading equation, shared by every backend (the rasterizer's shader is the same formula):
//   c = albedo ⊙ (ambient·ao + Σ_l I_l c_l s_l max(0, n·l̂))
//     + specular · Σ_l I_l c_l s_l max(0, n·ĥ)^shininess · [n·l̂ > 0],   ĥ = normalize(l̂ − view),
// with s_l the shadow factor of light l (1 without shadows). No distance attenuation for point
// lights. `shadow` holds one factor per light.
Vec3d shade(const ShadePoint& sp, const Scene& scene, const std::vector<double>& shadow);

// Per-frame statistics. Steps are counted per primary ray; the histogram bins are
// [0], [1], [2, 3], [4, 7], ... [2^k, 2^(k+1) − 1] (bin b holds steps with bit_width(steps) = b).
struct RenderStats {
  static constexpr int kBins = 21;
  std::int64_t rays = 0;            // primary rays (W·H·s², plus a depth pass when s > 1)
  std::int64_t hits = 0, misses = 0, capped = 0, started_inside = 0;
  std::int64_t shadow_rays = 0, shadow_capped = 0;
  std::int64_t ao_rays = 0;
  std::int64_t sdf_evaluations = 0;  // primitive (leaf) evaluations, summed over lanes that ran
  std::int64_t steps = 0;            // primary-ray march steps
  std::array<std::int64_t, kBins> steps_histogram{};
  double seconds = 0;
  void add_steps(int s);
  void merge(const RenderStats& o);
  std::string summary() const;  // a few lines, for --stats
};

struct RenderOptions {
  int width = 0, height = 0;  // 0: the scene camera's
  int threads = 0;            // 0: all (optimized backends); results do not depend on it
  bool depth_only = false;    // skip shading and normals (the colour image stays background / cap colour)
};

struct RenderResult {
  Image color;   // 3 channels, linear RGB (not clamped)
  Image depth;   // 1 channel, t; +inf miss; NaN capped
  Image normal;  // 3 channels, the unit normal of the pixel-centre ray's hit (0 elsewhere); empty
                 // with depth_only
  RenderStats stats;
};

// A scene prepared by one backend (compiled programs, acceleration structures); render() may be
// called for many frames and cameras. Thread-safe for concurrent render() calls.
class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual RenderResult render(const Camera& camera, const RenderOptions& opts) const = 0;
};

// The image size options select (or the camera's).
inline int render_width(const Camera& c, const RenderOptions& o) { return o.width > 0 ? o.width : c.width; }
inline int render_height(const Camera& c, const RenderOptions& o) { return o.height > 0 ? o.height : c.height; }

// The benchmark world of the seed's experiment: n spheres, radii 0.15–0.35 m scaled by
// (1000/n)^(1/3) so that the view stays about as full, centres uniform in the box
// [−8, 8] × [0, 5] × [0, 16] (std::mt19937_64 with `seed`), random colours, no ground; the camera
// at (0, 2.5, −6) looks at (0, 2, 8) with a 60° vertical field of view; one directional light
// (shadow as given). width × height pixels.
Scene random_spheres_scene(int n, std::uint64_t seed, int width = 640, int height = 360,
                           Light::Shadow shadow = Light::Shadow::None);

// Averages s×s blocks of a (W·s)×(H·s) image into W×H (box filter, supersampling).
Image downsample(const Image& big, int s);

}  // namespace softmarch
