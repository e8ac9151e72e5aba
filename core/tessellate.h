// softmarch/core/tessellate.h — closed triangle meshes of the SDF primitives, built from their
// parametric descriptions (never from the SDF code), each with a proven bound on the Hausdorff
// distance between the mesh and the true surface. The oracles (CGAL distances, Embree hits, OSMesa
// rasters) use these meshes, so their tolerances are derived from `hausdorff_bound`.
#pragma once

#include <optional>
#include <string>

#include "core/mesh.h"
#include "core/sdf_node.h"

namespace softmarch {

struct Tessellation {
  Mesh mesh;                    // closed, manifold, outward-oriented
  double hausdorff_bound = 0;   // metres, in world units (after the node's transform)
  std::string derivation;       // one line: how the bound was obtained
};

// Tessellates a primitive node (any primitive but the unbounded plane), with its transform, so
// that the Hausdorff bound is at most about `relative_error` × the primitive's size. Returns
// nullopt and sets *why for operators and planes.
std::optional<Tessellation> tessellate(const SdfNode& node, double relative_error, std::string* why);

}  // namespace softmarch
