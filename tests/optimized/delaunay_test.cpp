// The optimized Delaunay twin: the same tet set as the reference (same predicates, same
// perturbation), on general and fully degenerate input; its insertion order; determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "conformance/point_sets.h"
#include "oracles/cgal/cgal.h"
#include "optimized/cpu/delaunay.h"
#include "reference/delaunay/delaunay.h"

using namespace softmarch;

TEST(OptimizedDelaunay, BrioOrderIsAPermutation) {
  const auto p = conform::make_point_set("uniform", 5000, 2);
  std::vector<int> ids(p.size());
  std::iota(ids.begin(), ids.end(), 0);
  std::vector<int> order = opt::brio_hilbert_order(p, ids, 7);
  EXPECT_NE(order, ids);
  std::sort(order.begin(), order.end());
  EXPECT_EQ(order, ids);
}

TEST(OptimizedDelaunay, SameTetsAsReferenceOnUniformInput) {
  const auto p = conform::make_point_set("uniform", 20000, 4);
  const DelaunayResult r = ref::delaunay(p), o = opt::delaunay(p);
  EXPECT_EQ(canonical_tets(r.tets), canonical_tets(o.tets));
  EXPECT_EQ(cgal::check_delaunay(p, o).errors(), 0u);
}

TEST(OptimizedDelaunay, SameTetsAsReferenceOnFullyCosphericalInput) {
  // Every integer point with x² + y² + z² = 11² (and some with 9²): each 5-subset of the outer
  // shell is cospherical, so every tet is decided by the perturbation.
  std::vector<Vec3d> p;
  for (int r2 : {121, 81})
    for (int x = -11; x <= 11; ++x)
      for (int y = -11; y <= 11; ++y)
        for (int z = -11; z <= 11; ++z)
          if (x * x + y * y + z * z == r2) p.emplace_back(x, y, z);
  ASSERT_GT(p.size(), 100u);
  const DelaunayResult r = ref::delaunay(p), o = opt::delaunay(p);
  EXPECT_GT(r.stats.insphere_ties, 100u);
  EXPECT_EQ(canonical_tets(r.tets), canonical_tets(o.tets));
  EXPECT_EQ(cgal::check_delaunay(p, o).errors(), 0u) << cgal::check_delaunay(p, o).summary();
}

TEST(OptimizedDelaunay, SameTetsAsReferenceOnLargerGrids) {
  for (const char* kind : {"grid", "grid_scaled", "grid_duplicates"}) {
    const auto p = conform::make_point_set(kind, 12, 1);
    const DelaunayResult r = ref::delaunay(p), o = opt::delaunay(p);
    EXPECT_EQ(canonical_tets(r.tets), canonical_tets(o.tets)) << kind;
    EXPECT_EQ(cgal::check_delaunay(p, o).errors(), 0u) << kind;
  }
}

TEST(OptimizedDelaunay, Deterministic) {
  const auto p = conform::make_point_set("clustered", 10000, 3);
  EXPECT_EQ(opt::delaunay(p).tets, opt::delaunay(p).tets);
}

// Parallel insertion (rounds of ≥ 4096 points per worker run on `threads` workers, each in its own
// Hilbert region, deferring what reaches past it). The tet set is unique under the perturbation
// and the output is sorted canonically, so every thread count must give the same bits, and the
// order must be canonical_tets' order.
TEST(OptimizedDelaunay, SameBitsForAnyThreadCountOnUniformInput) {
  const auto p = conform::make_point_set("uniform", 40000, 11);
  const DelaunayResult one = opt::delaunay(p, {.threads = 1});
  EXPECT_EQ(one.tets, canonical_tets(one.tets));
  for (int threads : {2, 3, 4}) {
    const DelaunayResult many = opt::delaunay(p, {.threads = threads});
    EXPECT_EQ(many.tets, one.tets) << threads << " threads";
  }
  EXPECT_EQ(cgal::check_delaunay(p, one).errors(), 0u);
  Registry r;  // general position: the Delaunay tetrahedralization is unique, CGAL's included
  cgal::register_delaunay_backend(r);
  ASSERT_NE(r.find_delaunay("cgal"), nullptr);
  EXPECT_EQ(canonical_tets(r.find_delaunay("cgal")->triangulate(p, {}).tets), one.tets);
}

TEST(OptimizedDelaunay, SameBitsForAnyThreadCountOnDegenerateInput) {
  // Cospherical everywhere (a 26³ grid: the perturbation decides every tet), clustered (regions
  // with few points of their own at the start of a run) and on a sphere (every point on the hull).
  for (const auto& [kind, n] : {std::pair{"grid", 26}, std::pair{"clustered", 20000}, std::pair{"sphere", 17000}}) {
    const auto p = conform::make_point_set(kind, static_cast<std::size_t>(n), 5);
    const DelaunayResult one = opt::delaunay(p, {.threads = 1}), two = opt::delaunay(p, {.threads = 2});
    EXPECT_EQ(two.tets, one.tets) << kind;
    EXPECT_EQ(cgal::check_delaunay(p, two).errors(), 0u) << kind << ": " << cgal::check_delaunay(p, two).summary();
  }
}
