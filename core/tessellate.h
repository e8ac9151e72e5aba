// softmarch/core/tessellate.h — closed triangle meshes of the SDF primitives, built from their
// parametric descriptions (never from the SDF code), each with a proven bound on the Hausdorff
// distance between the mesh and the true surface. The oracles (CGAL distances, Embree hits, OSMesa
// rasters) use these meshes, so their tolerances are derived from `hausdorff_bound`.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "core/mesh.h"
#include "core/sdf_node.h"

namespace softmarch {

struct Tessellation {
  Mesh mesh;                    // closed, manifold, outward-oriented
  double hausdorff_bound = 0;   // metres, in world units (after the node's transform)
  std::string derivation;       // one line: how the bound was obtained
  std::optional<Vec3d> color;   // a mesher's object of one colour (its material, wherever set)
};

// Tessellates a primitive node (any primitive but the unbounded plane), with its transform, so
// that the Hausdorff bound is at most about `relative_error` × the primitive's size. Returns
// nullopt and sets *why for operators and planes.
std::optional<Tessellation> tessellate(const SdfNode& node, double relative_error, std::string* why);

}  // namespace softmarch

namespace softmarch {

// Per-corner normals of a triangle mesh: at each corner, the average of the normals of the
// triangles around that vertex whose normal is within `crease_deg` of this triangle's (so the
// edges of a box stay sharp and a sphere is smooth), each weighted by its angle at the vertex
// (Thürmer & Wüthrich 1998: independent of how quads are split into triangles, which area
// weights are not: they tilt a cylinder's normals by up to a sixth of a segment's angle).
// Layout: normals[3·t + k].
std::vector<Vec3d> corner_normals(const Mesh& mesh, double crease_deg = 30.0);

// The triangle-mesh version of a scene's SDF world, for the ray-tracing and raster oracles: the
// world is split into its objects (union_objects: nested unions without transform or material
// are flattened), each a primitive or, with a mesher, any bounded object. Spheres are kept analytic unless `spheres_as_meshes`; a plane becomes a square of
// half-size `plane_half_size` centred under `centre`. Returns nullopt and sets *why (naming the
// node's JSON pointer) for anything else.
struct SceneObjectMesh {
  bool analytic_sphere = false;
  Vec4d sphere = Vec4d::Zero();       // centre, radius (analytic_sphere)
  Mesh mesh;                          // otherwise
  std::vector<Vec3d> normals;         // corner_normals(mesh)
  Vec3d color{0.8, 0.8, 0.8};
  double hausdorff_bound = 0;         // metres
};
// `mesher`, when given, meshes the objects that are not primitives (CSG, blends, offsets: the
// oracles pass OpenVDB's level-set mesher, oracles/openvdb/level_set.h); without it they are refused.
using ObjectMesher = std::function<std::optional<Tessellation>(const SdfNode& object, std::string* why)>;
std::optional<std::vector<SceneObjectMesh>> tessellate_world(const SdfNode& root, double relative_error,
                                                              bool spheres_as_meshes, const Vec3d& centre,
                                                              double plane_half_size, std::string* why,
                                                              const ObjectMesher& mesher = {});

}  // namespace softmarch
