// softmarch/core/mesh.h — triangle surface meshes and tetrahedral meshes.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/math.h"

namespace softmarch {

// A triangle surface. vertices: #V points; triangles: #F × 3 vertex indices (0-based),
// counter-clockwise seen from outside (outward normals by the right-hand rule).
struct Mesh {
  std::vector<Vec3d> vertices;
  std::vector<std::array<int, 3>> triangles;

  Aabb bounds() const;
  // Signed enclosed volume by the divergence theorem (positive for outward orientation).
  double signed_volume() const;
  // Throws InputError(source) when an index is out of range or a coordinate is not finite.
  void validate(const std::string& source) const;
};

// A tetrahedral mesh. tets: #T × 4 vertex indices, positively oriented:
// ((p1−p0)×(p2−p0))·(p3−p0) > 0. faces: optional boundary triangles (TetGen .face).
struct TetMesh {
  std::vector<Vec3d> vertices;
  std::vector<std::array<int, 4>> tets;
  std::vector<std::array<int, 3>> faces;

  Aabb bounds() const;
  // Signed volume of tet t (1/6 of the triple product above).
  double tet_volume(std::size_t t) const;
  void validate(const std::string& source) const;
};

// A block of nx × ny × nz cubes of side `cell`, each cut into 6 positively oriented tets around its
// main diagonal (the Kuhn split, so that neighbouring cubes share their faces' diagonals); x and z
// run from 0 to n·cell, y from 0 down to −ny·cell. No faces (add_body finds the boundary). The
// test slabs and blocks, and the conformance case simulate.bunny_on_slab.
TetMesh grid_tet_mesh(int nx, int ny, int nz, double cell);

}  // namespace softmarch
