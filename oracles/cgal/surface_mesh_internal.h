// softmarch/oracles/cgal/surface_mesh_internal.h — Mesh <-> CGAL::Surface_mesh, for this folder's
// .cpp files only (it includes CGAL headers; nothing outside oracles/cgal may include it).
#pragma once

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>

#include <array>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace softmarch::cgal::internal {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

// Throws std::invalid_argument naming the first triangle that cannot join a manifold surface.
inline SurfaceMesh to_surface_mesh(const Mesh& mesh) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> v;
  for (const auto& p : mesh.vertices) v.push_back(sm.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z())));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    if (sm.add_face(v[static_cast<std::size_t>(f[0])], v[static_cast<std::size_t>(f[1])], v[static_cast<std::size_t>(f[2])]) ==
        SurfaceMesh::null_face())
      throw std::invalid_argument("triangle " + std::to_string(t) + " cannot join a manifold surface");
  }
  return sm;
}

// The mesh's live vertices and faces (garbage collected first), vertices renumbered in order.
inline Mesh from_surface_mesh(SurfaceMesh& sm) {
  sm.collect_garbage();
  Mesh out;
  std::map<SurfaceMesh::Vertex_index, int> index;
  for (SurfaceMesh::Vertex_index vi : sm.vertices()) {
    const auto& p = sm.point(vi);
    index[vi] = static_cast<int>(out.vertices.size());
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (SurfaceMesh::Face_index fi : sm.faces()) {
    std::array<int, 3> tri{};
    int k = 0;
    for (SurfaceMesh::Vertex_index vi : CGAL::vertices_around_face(sm.halfedge(fi), sm)) tri[static_cast<std::size_t>(k++)] = index[vi];
    out.triangles.push_back(tri);
  }
  return out;
}

}  // namespace softmarch::cgal::internal
