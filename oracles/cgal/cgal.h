// softmarch/oracles/cgal/cgal.h — answers from CGAL (https://www.cgal.org), an independent,
// exact-predicate geometry library. No CGAL header is included here: CGAL's headers take long to
// compile, so they stay in this folder's .cpp files.
#pragma once

#include <memory>
#include <span>
#include <string>

#include "core/backend.h"
#include "core/mesh.h"

namespace softmarch::cgal {

std::string version();  // "CGAL 5.5.1"

// Distance and inside/outside queries against a closed triangle mesh: the unsigned distance by
// CGAL's AABB tree (Epick kernel), the side by CGAL::Side_of_triangle_mesh (ray casting with exact
// predicates). Build once, query many times. Throws std::invalid_argument when the mesh is not a
// closed, consistently oriented 2-manifold.
class TriangleMeshOracle {
 public:
  explicit TriangleMeshOracle(const Mesh& mesh);
  ~TriangleMeshOracle();
  TriangleMeshOracle(const TriangleMeshOracle&) = delete;
  TriangleMeshOracle& operator=(const TriangleMeshOracle&) = delete;

  double unsigned_distance(const Vec3d& p) const;
  // −1 strictly inside, 0 on the surface, +1 strictly outside.
  int side(const Vec3d& p) const;
  // Signed distance: unsigned distance with the sign of side().
  void signed_distance(std::span<const Vec3d> points, std::span<double> out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Registers the `cgal` backend of the sdf capability: the signed distance to a fine tessellation
// of the primitive (core/tessellate.h), with the tessellation's Hausdorff bound as surface_error.
void register_sdf_backend(Registry& r);

}  // namespace softmarch::cgal
