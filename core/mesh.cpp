#include "core/mesh.h"

#include "core/error.h"

namespace softmarch {

Aabb Mesh::bounds() const {
  Aabb box;
  for (const Vec3d& v : vertices) box.extend(v);
  return box;
}

double Mesh::signed_volume() const {
  double six_v = 0.0;
  for (const auto& t : triangles)
    six_v += vertices[t[0]].dot(vertices[t[1]].cross(vertices[t[2]]));
  return six_v / 6.0;
}

namespace {
template <std::size_t N>
void check_indices(const std::vector<std::array<int, N>>& elems, std::size_t nv, const char* what,
                   const std::string& source) {
  for (std::size_t e = 0; e < elems.size(); ++e)
    for (int i : elems[e])
      if (i < 0 || static_cast<std::size_t>(i) >= nv)
        throw InputError(source, 0,
                         std::string(what) + " " + std::to_string(e) + " refers to vertex " +
                             std::to_string(i) + ", but there are " + std::to_string(nv) +
                             " vertices");
}
void check_vertices(const std::vector<Vec3d>& vs, const std::string& source) {
  for (std::size_t i = 0; i < vs.size(); ++i)
    if (!all_finite(vs[i]))
      throw InputError(source, 0, "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
}
}  // namespace

void Mesh::validate(const std::string& source) const {
  check_vertices(vertices, source);
  check_indices(triangles, vertices.size(), "triangle", source);
}

Aabb TetMesh::bounds() const {
  Aabb box;
  for (const Vec3d& v : vertices) box.extend(v);
  return box;
}

double TetMesh::tet_volume(std::size_t t) const {
  const auto& e = tets[t];
  const Vec3d& p0 = vertices[e[0]];
  return (vertices[e[1]] - p0).cross(vertices[e[2]] - p0).dot(vertices[e[3]] - p0) / 6.0;
}

void TetMesh::validate(const std::string& source) const {
  check_vertices(vertices, source);
  check_indices(tets, vertices.size(), "tetrahedron", source);
  check_indices(faces, vertices.size(), "face", source);
}

TetMesh grid_tet_mesh(int nx, int ny, int nz, double cell) {
  TetMesh m;
  auto id = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.vertices.emplace_back(i * cell, -j * cell, k * cell);
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (const auto& p : perms) {
          int c[3] = {i, j, k};
          std::array<int, 4> t{};
          t[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            ++c[p[s]];
            t[static_cast<std::size_t>(s + 1)] = id(c[0], c[1], c[2]);
          }
          const auto& v = m.vertices;
          const double vol = (v[static_cast<std::size_t>(t[1])] - v[static_cast<std::size_t>(t[0])])
                                 .cross(v[static_cast<std::size_t>(t[2])] - v[static_cast<std::size_t>(t[0])])
                                 .dot(v[static_cast<std::size_t>(t[3])] - v[static_cast<std::size_t>(t[0])]);
          if (vol < 0) std::swap(t[2], t[3]);
          m.tets.push_back(t);
        }
  return m;
}

}  // namespace softmarch
