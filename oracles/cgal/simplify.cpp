// Surface simplification by CGAL::Surface_mesh_simplification::edge_collapse (Lindstrom–Turk cost
// and placement, CGAL's default), used to make coarse surfaces to tetrahedralize.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <map>

#include "oracles/cgal/cgal.h"

namespace softmarch::cgal {

Mesh simplify_surface(const Mesh& mesh, int target_vertices) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using SM = CGAL::Surface_mesh<K::Point_3>;
  namespace SMS = CGAL::Surface_mesh_simplification;
  SM sm;
  std::vector<SM::Vertex_index> v;
  for (const auto& p : mesh.vertices) v.push_back(sm.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    if (sm.add_face(v[static_cast<std::size_t>(f[0])], v[static_cast<std::size_t>(f[1])], v[static_cast<std::size_t>(f[2])]) ==
        SM::null_face())
      throw std::invalid_argument("triangle " + std::to_string(t) + " cannot join a manifold surface");
  }
  if (!CGAL::is_closed(sm)) throw std::invalid_argument("the surface is not closed");
  // A closed surface of genus g has E = 3V − 6 + 6g edges; stop at the edge count of the target.
  const long genus2 = 2 - (static_cast<long>(sm.number_of_vertices()) - static_cast<long>(sm.number_of_edges()) +
                           static_cast<long>(sm.number_of_faces()));
  const long edges = 3L * target_vertices + 3 * genus2 - 6;
  if (static_cast<long>(sm.number_of_edges()) > edges && edges > 0)
    SMS::edge_collapse(sm, SMS::Count_stop_predicate<SM>(static_cast<std::size_t>(edges)));
  sm.collect_garbage();
  Mesh out;
  std::map<SM::Vertex_index, int> index;
  for (SM::Vertex_index vi : sm.vertices()) {
    const auto& p = sm.point(vi);
    index[vi] = static_cast<int>(out.vertices.size());
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (SM::Face_index fi : sm.faces()) {
    std::array<int, 3> tri{};
    int k = 0;
    for (SM::Vertex_index vi : CGAL::vertices_around_face(sm.halfedge(fi), sm)) tri[static_cast<std::size_t>(k++)] = index[vi];
    out.triangles.push_back(tri);
  }
  return out;
}

}  // namespace softmarch::cgal
