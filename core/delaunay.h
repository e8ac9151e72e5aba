// softmarch/core/delaunay.h — the delaunay capability's vocabulary, shared by every backend.
//
// delaunay(points) returns the Delaunay tetrahedralization of the distinct input points, with tet
// indices that refer to the input in input order (a duplicate maps to its first occurrence, which
// is the only one used). Degenerate input (cospherical, coplanar, collinear subsets) has many
// Delaunay tetrahedralizations; softmarch's reference and optimized backends pick one by the same
// symbolic perturbation (docs/delaunay.md), so they return the same tet set on every input, while
// CGAL (which perturbs differently) agrees with them in general position only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/math.h"

namespace softmarch {

struct DelaunayOptions {
  int threads = 0;  // 0: every available core (the reference ignores it)
};

struct DelaunayStats {
  std::uint64_t orient_calls = 0, orient_exact = 0;    // exact: the float filter could not decide
  std::uint64_t insphere_calls = 0, insphere_exact = 0;
  std::uint64_t insphere_ties = 0;   // exact zero, decided by the symbolic perturbation
  std::uint64_t walk_steps = 0;      // tets visited by point location, summed over insertions
  std::uint64_t cavity_tets = 0;     // tets removed by insertions, summed
  // Parallel insertion (optimized backend): the workers used, the points they inserted, and the
  // points they passed to the sequential pass because the walk or cavity left their region.
  int threads = 1;
  std::uint64_t parallel_points = 0, deferred_points = 0;
};

struct DelaunayResult {
  // Positively oriented tets, ((p1−p0)×(p2−p0))·(p3−p0) > 0, indices into the input points.
  std::vector<std::array<int, 4>> tets;
  std::size_t input_points = 0;
  std::size_t distinct_points = 0;  // input_points − duplicates merged
  int dimension = 3;                // affine dimension of the input (< 3: no tets exist)
  DelaunayStats stats;
};

// What every backend does before triangulating: checks the coordinates and merges duplicates.
struct DistinctPoints {
  std::vector<int> first;            // input index of each distinct point, increasing
  std::vector<int> representative;   // for each input point, the input index of its first copy
};
// Throws InputError("points", "point N: ...") for a non-finite coordinate, or one outside the range
// in which the exact predicates stay exact: |x| ≤ 1e30 and x = 0 or |x| ≥ 1e-30 (products of five
// coordinate differences must neither overflow nor underflow).
DistinctPoints distinct_points(std::span<const Vec3d> points);
// The coordinate checks of distinct_points alone (same errors).
void check_coordinates(std::span<const Vec3d> points);

// A canonical form for comparing tet sets: each tet rotated by an even permutation so that its
// smallest index comes first and then the next smallest second (orientation kept), then sorted.
// The optimized backend returns its tets in this form.
std::vector<std::array<int, 4>> canonical_tets(std::vector<std::array<int, 4>> tets);
// The rotation alone, for one tet.
void canonical_rotation(std::array<int, 4>& t);

}  // namespace softmarch
