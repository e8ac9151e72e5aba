// softmarch/oracles/osmesa/osmesa.h — rasterization through OSMesa (Mesa's off-screen OpenGL,
// llvmpipe), an independent way to see a triangle mesh from the scene camera.
#pragma once

#include <string>

#include <memory>

#include "core/backend.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/scene.h"

namespace softmarch::osmesa {

// "Mesa <version> / <renderer>", from an OSMesa context; throws std::runtime_error without one.
std::string version();

struct Raster {
  Image coverage;  // 1 channel: 1 where a triangle covers the pixel centre, else 0
  Image depth;     // 1 channel: distance t along the unit pixel ray (core camera model), +inf miss
};

// Rasterizes `mesh` with the pinhole camera of the scene format (pixel centres, gluLookAt
// basis, vertical fov), depth-tested. near/far clip distances in metres.
Raster rasterize(const Mesh& mesh, const Camera& camera, double near_clip = 0.01, double far_clip = 1000.0);

// Loads the scene camera's view and projection (the sphere tracers' model: pixel centres, the
// gluLookAt basis, vertical fov) for a W × H image drawn into a viewport_w × viewport_h buffer
// (supersampling), with the given clip distances, into the current OpenGL context.
void load_camera(const Camera& cam, int W, int H, int viewport_w, int viewport_h, double near_clip, double far_clip);

// Tessellation accuracy of the raster backend (and of the goldens): Hausdorff bound ≈ 1e-3 ×
// each primitive's size.
inline constexpr double kRelativeError = 1e-3;

// A raster renderer of the scene's tessellated world at the given accuracy (the benchmark uses a
// coarser one); nullptr and *why for shadows, ambient occlusion or more than 8 lights.
std::unique_ptr<Renderer> make_raster_renderer(const Scene& scene, double relative_error, std::string* why);
// Registers `osmesa` (kRelativeError) for the render capability.
void register_render_backend(Registry& r);

}  // namespace softmarch::osmesa
