// Distance and side queries against a triangle mesh, through CGAL's AABB tree and
// Side_of_triangle_mesh.
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/version.h>

#include <cmath>
#include <stdexcept>

#include "oracles/cgal/cgal.h"

namespace softmarch::cgal {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<K::Point_3>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<SurfaceMesh>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Side = CGAL::Side_of_triangle_mesh<SurfaceMesh, K>;

std::string version() { return std::string("CGAL ") + CGAL_STR(CGAL_VERSION); }

struct TriangleMeshOracle::Impl {
  SurfaceMesh mesh;
  std::unique_ptr<Tree> tree;
  std::unique_ptr<Side> side;
};

TriangleMeshOracle::TriangleMeshOracle(const Mesh& m) : impl_(std::make_unique<Impl>()) {
  std::vector<SurfaceMesh::Vertex_index> vs;
  vs.reserve(m.vertices.size());
  for (const Vec3d& v : m.vertices) vs.push_back(impl_->mesh.add_vertex(K::Point_3(v.x(), v.y(), v.z())));
  for (const auto& t : m.triangles)
    if (impl_->mesh.add_face(vs[t[0]], vs[t[1]], vs[t[2]]) == SurfaceMesh::null_face())
      throw std::invalid_argument("CGAL oracle: the mesh is not a consistently oriented 2-manifold");
  if (!CGAL::is_closed(impl_->mesh)) throw std::invalid_argument("CGAL oracle: the mesh is not closed");
  if (!CGAL::Polygon_mesh_processing::is_outward_oriented(impl_->mesh))
    throw std::invalid_argument("CGAL oracle: the mesh is not outward oriented");
  impl_->tree = std::make_unique<Tree>(faces(impl_->mesh).first, faces(impl_->mesh).second, impl_->mesh);
  impl_->tree->accelerate_distance_queries();
  impl_->side = std::make_unique<Side>(*impl_->tree);
}

TriangleMeshOracle::~TriangleMeshOracle() = default;

double TriangleMeshOracle::unsigned_distance(const Vec3d& p) const {
  return std::sqrt(impl_->tree->squared_distance(K::Point_3(p.x(), p.y(), p.z())));
}

int TriangleMeshOracle::side(const Vec3d& p) const {
  switch ((*impl_->side)(K::Point_3(p.x(), p.y(), p.z()))) {
    case CGAL::ON_BOUNDED_SIDE: return -1;
    case CGAL::ON_BOUNDARY: return 0;
    default: return 1;
  }
}

void TriangleMeshOracle::signed_distance(std::span<const Vec3d> points, std::span<double> out) const {
  for (std::size_t i = 0; i < points.size(); ++i) out[i] = side(points[i]) * unsigned_distance(points[i]);
}

}  // namespace softmarch::cgal
