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

// Registers the delaunay backends `cgal` (Delaunay_triangulation_3, Epick: exact predicates by
// static filters, interval arithmetic and exact fallback; spatially sorted insertion) and
// `cgal-parallel` (the same with Parallel_tag on TBB, DelaunayOptions::threads workers).
void register_delaunay_backend(Registry& r);

// Independent checks of any backend's Delaunay output, with CGAL's exact predicates. Every count
// must be 0 and the volumes equal within `volume_tolerance` for the output to be valid.
struct DelaunayValidity {
  std::size_t tets = 0;
  std::size_t bad_indices = 0;         // out of range, repeated in a tet, or not a first occurrence
  std::size_t not_positive = 0;        // orientation ≤ 0 (exact)
  std::size_t non_manifold_faces = 0;  // a triangle in more than two tets, or twice the same way
  std::size_t empty_sphere_violations = 0;  // an input point strictly inside a tet's circumsphere
  std::size_t unused_points = 0;            // distinct input points in no tet
  long euler = 0;                           // V − E + F − T; 1 for a triangulated ball
  double tet_volume = 0, hull_volume = 0, volume_tolerance = 0;
  bool global_sphere_check = false;  // every point against every tet (small inputs), else local
  bool dimension_matches = true;     // no tets exactly when the distinct points are coplanar
  std::size_t errors() const;        // the number of failed checks (0: valid)
  std::string summary() const;       // one line
};
DelaunayValidity check_delaunay(std::span<const Vec3d> points, const DelaunayResult& result);

// The number of pairs of triangles of `mesh` that intersect other than in a shared edge or vertex
// (CGAL::Polygon_mesh_processing::self_intersections, exact predicates); *first gets the first
// pair's triangle indices. Throws std::invalid_argument when the triangles are not a manifold.
std::size_t self_intersections(const Mesh& mesh, std::pair<int, int>* first = nullptr);

// The surface with its self-intersections removed by CGAL's experimental
// Polygon_mesh_processing::remove_self_intersections: each cluster of intersecting triangles and a
// small neighbourhood replaced by a smoothed or hole-filled patch. *fixed is CGAL's answer (false:
// some remain); check the result with self_intersections(). Throws std::invalid_argument when the
// triangles are not a manifold.
Mesh remove_self_intersections(const Mesh& mesh, bool* fixed = nullptr);

// A closed manifold surface simplified to about `target_vertices` vertices by CGAL's edge
// collapse (Lindstrom–Turk cost and placement); the input is returned unchanged when it has fewer.
// Throws std::invalid_argument when the triangles are not a closed manifold.
Mesh simplify_surface(const Mesh& mesh, int target_vertices);

// CGAL's exact signs, for cross-checking softmarch's predicates: CGAL::orientation(a, b, c, d)
// (+1 when d is on the positive side of abc, softmarch's orient3d convention) and
// CGAL::side_of_oriented_sphere(a, b, c, d, e) (+1 when e is on the positive side, which for a
// positively oriented abcd is the inside).
int orientation_sign(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d);
int oriented_sphere_sign(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e);

}  // namespace softmarch::cgal
