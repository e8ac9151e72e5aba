// softmarch/oracles/embree/embree.h — ray hits from Intel Embree 3 (an independent ray tracer).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/math.h"

namespace softmarch::embree {

std::string version();  // "Embree 3.13.5"

struct Ray {
  Vec3d origin, direction;  // direction need not be unit; t is in units of |direction|
};

// First-hit distances t of `rays` against spheres (centre, radius), through Embree's analytic
// RTC_GEOMETRY_TYPE_SPHERE_POINT with RTC_SCENE_FLAG_ROBUST; +inf for a miss. Embree works in
// single precision, so t carries a relative error of a few float ulps of the scene's extent.
std::vector<double> sphere_hits(std::span<const Vec4d> spheres, std::span<const Ray> rays);

// Tessellation accuracy of the render backends: Hausdorff bound ≈ 1e-3 × each primitive's size.
inline constexpr double kRelativeError = 1e-3;

// An Embree renderer of the scene at the given tessellation accuracy (the benchmark's triangle
// peer uses a coarser one than the backends); nullptr and *why for soft shadows, or AO.
std::unique_ptr<Renderer> make_renderer(const Scene& scene, double relative_error, bool spheres_as_meshes,
                                        std::string* why);

// Registers `embree` (analytic spheres) and `embree-mesh` (spheres tessellated too: the
// triangle peer of the frame-rate benchmark) for the render capability.
void register_render_backends(Registry& r);

}  // namespace softmarch::embree
