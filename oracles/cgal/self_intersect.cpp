// Self-intersection test of a triangle mesh by CGAL::Polygon_mesh_processing (exact predicates).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <iterator>

#include "oracles/cgal/cgal.h"

namespace softmarch::cgal {

std::size_t self_intersections(const Mesh& mesh, std::pair<int, int>* first) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using SM = CGAL::Surface_mesh<K::Point_3>;
  SM sm;
  std::vector<SM::Vertex_index> v;
  for (const auto& p : mesh.vertices) v.push_back(sm.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  std::vector<int> face_of;  // Surface_mesh face index -> input triangle
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    if (sm.add_face(v[f[0]], v[f[1]], v[f[2]]) == SM::null_face())
      throw std::invalid_argument("triangle " + std::to_string(t) + " cannot join a manifold surface");
    face_of.push_back(static_cast<int>(t));
  }
  std::vector<std::pair<SM::Face_index, SM::Face_index>> pairs;
  CGAL::Polygon_mesh_processing::self_intersections(sm, std::back_inserter(pairs));
  if (first && !pairs.empty())
    *first = {face_of[static_cast<std::size_t>(pairs[0].first)], face_of[static_cast<std::size_t>(pairs[0].second)]};
  return pairs.size();
}

}  // namespace softmarch::cgal
