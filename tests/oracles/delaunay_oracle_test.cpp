// softmarch's exact predicates against CGAL's, and the validity checker against outputs that are
// wrong on purpose (a checker that cannot fail would prove nothing).
#include <gtest/gtest.h>

#include <random>

#include "conformance/point_sets.h"
#include "oracles/cgal/cgal.h"
#include "reference/delaunay/delaunay.h"
#include "reference/delaunay/predicates.h"

using namespace softmarch;

TEST(DelaunayOracle, PredicatesAgreeWithCgalOnDegenerateInput) {
  // Points of the 0.1-grid nudged by ulps and of a decimal sphere: most 4- and 5-subsets are
  // within rounding of degenerate, where a double evaluation errs.
  std::vector<Vec3d> p = conform::make_point_set("grid_ulps", 4, 5);
  const auto sph = conform::make_point_set("sphere", 40, 5);
  p.insert(p.end(), sph.begin(), sph.end());
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<std::size_t> pick(0, p.size() - 1);
  int zeros = 0;
  for (int i = 0; i < 200000; ++i) {
    const Vec3d &a = p[pick(rng)], &b = p[pick(rng)], &c = p[pick(rng)], &d = p[pick(rng)], &e = p[pick(rng)];
    const int o = pred::orient3d(a, b, c, d);
    ASSERT_EQ(o, cgal::orientation_sign(a, b, c, d)) << "seed 5, i " << i;
    if (o == 0) {
      ++zeros;
      continue;
    }
    // CGAL's side_of_oriented_sphere is relative to the orientation; softmarch's insphere too.
    ASSERT_EQ(pred::insphere(a, b, c, d, e), cgal::oriented_sphere_sign(a, b, c, d, e)) << "seed 5, i " << i;
  }
  EXPECT_GT(zeros, 0);
}

TEST(DelaunayOracle, CheckerFindsBrokenOutputs) {
  const auto p = conform::make_point_set("uniform", 200, 9);
  const DelaunayResult good = ref::delaunay(p);
  ASSERT_EQ(cgal::check_delaunay(p, good).errors(), 0u);

  DelaunayResult flipped = good;  // one tet inside out
  std::swap(flipped.tets[3][0], flipped.tets[3][1]);
  EXPECT_GT(cgal::check_delaunay(p, flipped).not_positive, 0u);

  DelaunayResult missing = good;  // a hole: the volume no longer equals the hull's
  missing.tets.erase(missing.tets.begin() + 10);
  EXPECT_GT(cgal::check_delaunay(p, missing).errors(), 0u);

  DelaunayResult twice = good;  // a tet listed twice: faces in three tets or the same way twice
  twice.tets.push_back(twice.tets[0]);
  EXPECT_GT(cgal::check_delaunay(p, twice).non_manifold_faces, 0u);

  DelaunayResult bad_index = good;
  bad_index.tets[0][0] = 1000;
  EXPECT_GT(cgal::check_delaunay(p, bad_index).bad_indices, 0u);

  // Not Delaunay: two tets sharing a face, flipped to the three tets around the other diagonal
  // (a 3-2 flip) keeps a valid triangulation but breaks the empty-sphere property.
  const std::vector<Vec3d> q = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.3, 0.3, 1}, {0.3, 0.3, -0.2}};
  const DelaunayResult dq = ref::delaunay(q);
  ASSERT_EQ(cgal::check_delaunay(q, dq).errors(), 0u);
  DelaunayResult flip;
  flip.input_points = flip.distinct_points = 5;
  // The three tets around edge 3-4 become the two around triangle 0-1-2 (a 3-2 flip).
  flip.tets = {{0, 1, 2, 3}, {0, 1, 2, 4}};
  for (auto& t : flip.tets)
    if (pred::orient3d(q[t[0]], q[t[1]], q[t[2]], q[t[3]]) < 0) std::swap(t[0], t[1]);
  const auto v = cgal::check_delaunay(q, flip);
  ASSERT_EQ(dq.tets.size(), 3u);  // the Delaunay answer: three tets around edge 3-4
  EXPECT_GT(v.empty_sphere_violations, 0u) << v.summary();
  EXPECT_EQ(v.not_positive, 0u);
}
