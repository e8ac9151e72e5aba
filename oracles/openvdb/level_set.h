// softmarch/oracles/openvdb/level_set.h — the triangle mesh of any bounded SDF object (CSG, smooth
// blends, offsets, masks, displacement), so that the mesh oracles (Embree hits, OSMesa rasters)
// can check the sphere tracers on CSG too, not only on unions of primitives.
//
// Method: the reference SDF (double) is sampled at the voxel centres of a narrow band around its
// zero set (blocks of 8³ voxels skipped by the Lipschitz bound: |f(c)| > L r + band means no voxel
// of the block is in the band), signs are flood-filled inside (openvdb::tools::signedFloodFill),
// and OpenVDB's volumeToMesh (adaptivity 0, no relaxation) places one vertex per voxel that the
// surface crosses. Every vertex is then projected onto f = 0 by Newton steps along the reference
// gradient (at most 2 voxels of travel; one that does not converge keeps its place and is counted).
// What is known about the result:
//   - each projected vertex lies on the surface, |f| ≤ 1e-7 voxel;
//   - where the surface is smooth on the scale of a triangle, a triangle's points lie within its
//     sagitta ℓ²κ/8 of the surface (ℓ its longest edge, κ the largest curvature there);
//   - across a crease (CSG edges) a triangle cuts the corner by up to ℓ/2: the oracles compare
//     away from creases, as they do away from silhouettes.
// `color` is set when the reference gives every vertex the same colour (a smooth blend of two
// materials has none: the oracles then draw the object in its node's colour or the default).
// `hausdorff_bound` is the largest over triangles of min(ℓ, (ℓ/2) tan(θ/2)), θ the largest angle
// between the gradients at its vertices: how far a surface whose normal turns by at most θ
// between the ends of a chord ℓ can stray from it (a crease reaches it; a circular arc's sagitta
// is half as much, (ℓ/2) tan(θ/4)). It assumes no feature smaller than a triangle.
#pragma once

#include <optional>
#include <string>

#include "core/sdf_node.h"
#include "core/tessellate.h"

namespace softmarch::vdb {

// The default voxel: the object's largest extent over this.
inline constexpr double kVoxelsPerExtent = 256;

struct LevelSetStats {
  double voxel = 0;
  long long band_voxels = 0, vertices = 0, triangles = 0, unprojected = 0;
  double max_edge = 0;          // longest triangle edge, metres
  double max_residual = 0;      // largest |f| at a projected vertex
};

// The closed, outward mesh of `object` (its transform applied), voxel `voxel` metres (0: the
// default above). Returns nullopt and sets *why (naming the node's JSON pointer) for an unbounded
// object, one too large for the voxel (more than 4096 voxels along an axis), or an empty mesh.
std::optional<Tessellation> level_set_mesh(const SdfNode& object, double voxel, std::string* why,
                                           LevelSetStats* stats = nullptr);

// level_set_mesh as tessellate_world's mesher (the default voxel).
ObjectMesher level_set_mesher();

// "OpenVDB 10.0.1".
std::string version();

}  // namespace softmarch::vdb
