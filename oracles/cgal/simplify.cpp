// Surface simplification by CGAL::Surface_mesh_simplification::edge_collapse (Lindstrom–Turk cost
// and placement, CGAL's default), used to make coarse surfaces to tetrahedralize.
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include "oracles/cgal/cgal.h"
#include "oracles/cgal/surface_mesh_internal.h"

namespace softmarch::cgal {

Mesh simplify_surface(const Mesh& mesh, int target_vertices) {
  using SM = internal::SurfaceMesh;
  namespace SMS = CGAL::Surface_mesh_simplification;
  SM sm = internal::to_surface_mesh(mesh);
  if (!CGAL::is_closed(sm)) throw std::invalid_argument("the surface is not closed");
  // A closed surface of genus g has E = 3V − 6 + 6g edges; stop at the edge count of the target.
  const long genus2 = 2 - (static_cast<long>(sm.number_of_vertices()) - static_cast<long>(sm.number_of_edges()) +
                           static_cast<long>(sm.number_of_faces()));
  const long edges = 3L * target_vertices + 3 * genus2 - 6;
  if (static_cast<long>(sm.number_of_edges()) > edges && edges > 0)
    SMS::edge_collapse(sm, SMS::Count_stop_predicate<SM>(static_cast<std::size_t>(edges)));
  return internal::from_surface_mesh(sm);
}

}  // namespace softmarch::cgal
