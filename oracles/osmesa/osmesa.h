// softmarch/oracles/osmesa/osmesa.h — rasterization through OSMesa (Mesa's off-screen OpenGL,
// llvmpipe), an independent way to see a triangle mesh from the scene camera.
#pragma once

#include <string>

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

}  // namespace softmarch::osmesa
