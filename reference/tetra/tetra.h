// softmarch/reference/tetra/tetra.h — closed surface mesh → tetrahedral mesh for simulation.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/mesh.h"

namespace softmarch::ref {

struct TetraOptions {
  // Interior grid: cells along the surface's longest bounding-box side (Ten Minute Physics calls
  // it the resolution). 0 adds no interior points (surface vertices only).
  int interior_resolution = 10;
  // Interior grid points closer to the surface than this fraction of the grid spacing are dropped
  // (they would make slivers against the surface's vertices).
  double min_surface_distance = 0.5;
  // Boundary tets whose radius ratio 3·r_in/R_circ (1 regular, 0 flat) is below this are peeled
  // off by moves that keep the boundary a manifold and every vertex in some tet (tetra.cpp).
  // Interior slivers stay and are reported.
  double min_quality = 0.05;
};

struct TetraReport {
  std::size_t surface_vertices = 0, surface_triangles = 0, interior_points = 0;
  std::size_t delaunay_tets = 0, outside_removed = 0, slivers_removed = 0, slivers_kept = 0;
  std::size_t tets = 0, vertices = 0;
  double min_dihedral_deg = 0, max_dihedral_deg = 0, min_radius_ratio = 0, mean_radius_ratio = 0;
  std::size_t inverted = 0;                 // tets with volume ≤ 0 (must be 0)
  double tet_volume = 0, surface_volume = 0;  // volume_ratio = tet_volume / surface_volume
  double surface_faces_kept = 0;            // fraction of input triangles that are tet faces
  std::size_t non_manifold_edges = 0, non_manifold_vertices = 0;  // of the tet boundary
  std::size_t components = 0;               // face-connected components of the tets
  std::vector<std::string> repairs;         // what was changed in the input, if anything
  std::string summary() const;              // the lines `softmarch tetra` prints
};

// Checks that `surface` can be tetrahedralized: every triangle has three distinct vertices and
// non-zero area, every edge is shared by exactly two triangles with opposite directions (closed,
// manifold, consistently oriented). Repairs, each recorded in *repairs: exact duplicate vertices
// merged; unreferenced vertices dropped; an inward (negative-volume) orientation flipped. Throws
// InputError(source, ...) naming the first offending triangle or edge otherwise. Self-intersection
// is checked by the caller with CGAL (cgal::self_intersections), which the reference cannot include.
// fill_holes > 0 also closes each hole bounded by at most that many edges with a fan of triangles
// from its first vertex (recorded as a repair); larger holes are still errors.
Mesh prepare_surface(const Mesh& surface, const std::string& source, std::vector<std::string>* repairs,
                     int fill_holes = 0);

// The pipeline (tetra.cpp): surface vertices + interior grid points → Delaunay (the given backend)
// → drop tets whose centroid has generalized winding number < 1/2 → peel boundary slivers →
// compact. `surface` must come from prepare_surface. The output's faces are its boundary
// triangles, outward. Throws NumericalError if a kept tet is inverted (never seen).
TetMesh tetrahedralize(const Mesh& surface, const TetraOptions& opts, const DelaunayBackend& delaunay,
                       TetraReport* report);

// Generalized winding number of a closed triangle mesh at p (Jacobson, Kavan & Sorkine-Hornung
// 2013): Σ solid angles / 4π, by Van Oosterom & Strackee's formula; 1 inside, 0 outside.
double winding_number(const Mesh& surface, const Vec3d& p);

// Is p inside the closed surface? Rays along +x, +y and +z count crossings (parity) and vote 2 of
// 3; a ray within rounding of a triangle's edge abstains; an undecided vote goes to the
// generalized winding number. Keeps a reference to `surface`.
class InsideTest {
 public:
  explicit InsideTest(const Mesh& surface);
  ~InsideTest();
  bool inside(const Vec3d& p) const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Quality of one tet: radius ratio 3·r_in/R_circ and its smallest and largest dihedral angles.
struct TetQuality {
  double radius_ratio, min_dihedral_deg, max_dihedral_deg;
};
TetQuality tet_quality(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d);

}  // namespace softmarch::ref
