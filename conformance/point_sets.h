// softmarch/conformance/point_sets.h — the point sets of the delaunay cases, degenerate on purpose.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"

namespace softmarch::conform {

// kind (n is the number of points, or the points per side for the grids):
//   uniform          n points in the unit cube
//   clustered        n points in 8 Gaussian clusters (σ = 0.003) inside the unit cube
//   sphere           n points on the unit sphere (normalized Gaussians: cospherical up to rounding)
//   sphere_center    the same and the centre
//   grid             n³ integer points: every cube's eight corners are exactly cospherical
//   grid_scaled      n³ points i·0.1: cospherical up to rounding, inexact coordinate differences
//   grid_duplicates  the integer grid with every third point repeated later in the input
//   grid_ulps        the 0.1-grid shifted to start at 1, each coordinate moved by −3..3 ulps
//   collinear_prefix n/4 points on one line, then uniform points
//   coplanar_prefix  n/2 points on one plane (collinear triples among them), then uniform points
//   slab             n points in [0,1]² × [0, 1e-9]
//   shells           n points on three concentric spheres (radii 1, 2, 3), and the centre
//   integer_box      n random integer points in [0, 4]³ (most of them duplicates)
//   coplanar         n points on the plane x + y + z = 1 (integer lattice): no tetrahedron exists
// Throws std::invalid_argument for an unknown kind.
std::vector<Vec3d> make_point_set(const std::string& kind, std::size_t n, std::uint64_t seed);
const std::vector<std::string>& point_set_kinds();

}  // namespace softmarch::conform
