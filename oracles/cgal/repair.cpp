// Self-intersection removal by CGAL's experimental
// Polygon_mesh_processing::remove_self_intersections (CGAL 5.5): each cluster of intersecting
// triangles and a small neighbourhood is replaced, by smoothing the patch or by removing it and
// filling the hole. `softmarch tetra --repair-self-intersections` uses it and says so.
#include <CGAL/Polygon_mesh_processing/repair_self_intersections.h>

#include "oracles/cgal/cgal.h"
#include "oracles/cgal/surface_mesh_internal.h"

namespace softmarch::cgal {

Mesh remove_self_intersections(const Mesh& mesh, bool* fixed) {
  internal::SurfaceMesh sm = internal::to_surface_mesh(mesh);
  const bool ok = CGAL::Polygon_mesh_processing::experimental::remove_self_intersections(sm);
  if (fixed) *fixed = ok;
  return internal::from_surface_mesh(sm);
}

}  // namespace softmarch::cgal
