// The reference Delaunay tetrahedralizer and its predicates: known answers, bad input, degenerate
// configurations, and RapidCheck properties over inputs that are degenerate on purpose. Validity
// is judged by the independent CGAL checker (oracles/cgal check_delaunay).
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "conformance/point_sets.h"
#include "core/error.h"
#include "oracles/cgal/cgal.h"
#include "optimized/cpu/delaunay.h"
#include "reference/delaunay/delaunay.h"
#include "reference/delaunay/predicates.h"

using namespace softmarch;

namespace {

const Vec3d O(0, 0, 0), X(1, 0, 0), Y(0, 1, 0), Z(0, 0, 1);

double volume(const std::vector<Vec3d>& p, const DelaunayResult& r) {
  double v = 0;
  for (const auto& t : r.tets) v += (p[t[1]] - p[t[0]]).dot((p[t[2]] - p[t[0]]).cross(p[t[3]] - p[t[0]])) / 6;
  return v;
}

}  // namespace

TEST(Predicates, SignConventions) {
  EXPECT_EQ(pred::orient3d(O, X, Y, Z), 1);  // DESIGN.md: ((p1−p0)×(p2−p0))·(p3−p0) > 0
  EXPECT_EQ(pred::orient3d(O, Y, X, Z), -1);
  EXPECT_EQ(pred::orient3d(O, X, Y, Vec3d(3, 4, 0)), 0);
  EXPECT_EQ(pred::insphere(O, X, Y, Z, Vec3d(0.1, 0.1, 0.1)), 1);  // inside
  EXPECT_EQ(pred::insphere(O, X, Y, Z, Vec3d(2, 2, 2)), -1);
  EXPECT_EQ(pred::insphere(O, X, Y, Z, Vec3d(1, 1, 1)), 0);  // the cube corner is on the sphere
  EXPECT_EQ(pred::insphere(O, Y, X, Z, Vec3d(0.1, 0.1, 0.1)), -1);  // flips with the orientation
}

TEST(Predicates, ExactWhereDoublesFail) {
  // Shewchuk's classic: points a few ulps off a plane. The double determinant is noise; the exact
  // sign follows from the construction: d = c + k ulps along +z, the plane z = 0.5.
  const Vec3d a(0.5, 0.5, 0.5), b(12, 12, 0.5), c(24, 24.000000000000004, 0.5);
  for (int k = 1; k <= 3; ++k) {
    Vec3d d(0.1 * k, 7, 0.5);
    for (int s = 0; s < k; ++s) d.z() = std::nextafter(d.z(), 1.0);
    const int expect = pred::orient3d_exact(a, b, c, Vec3d(0.1 * k, 7, 1.0));
    EXPECT_EQ(pred::orient3d(a, b, c, d), expect) << k;
    EXPECT_EQ(pred::orient3d_exact(a, b, c, Vec3d(0.1 * k, 7, 0.5)), 0) << k;
  }
  // Cospherical to the last bit: integer points on the sphere of radius 5 ((3,4,0) lies on it
  // exactly); moving the query one ulp in or out must change the sign.
  const Vec3d s0(5, 0, 0), s1(0, 5, 0), s2(0, 0, 5), s3(-5, 0, 0);
  ASSERT_EQ(pred::orient3d(s0, s1, s2, s3), -1);  // so (s0, s2, s1, s3) is positive
  EXPECT_EQ(pred::insphere(s0, s2, s1, s3, Vec3d(3, 4, 0)), 0);
  EXPECT_EQ(pred::insphere(s0, s2, s1, s3, Vec3d(std::nextafter(3.0, 0.0), 4, 0)), 1);
  EXPECT_EQ(pred::insphere(s0, s2, s1, s3, Vec3d(std::nextafter(3.0, 4.0), 4, 0)), -1);
  // The same scaled by 2^-24 (exact, so still cospherical): the ulp is now 2^-24 times smaller.
  const double k = 0x1p-24;
  EXPECT_EQ(pred::insphere(k * s0, k * s2, k * s1, k * s3, Vec3d(std::nextafter(3 * k, 0.0), 4 * k, 0)), 1);
}

TEST(Predicates, FilterAgreesWithExactOnRandomInput) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  auto r = [&] { return Vec3d(u(rng), u(rng), u(rng)); };
  for (int i = 0; i < 20000; ++i) {
    const Vec3d a = r(), b = r(), c = r(), d = r(), e = r();
    const int fo = pred::orient3d_filter(a, b, c, d), fi = pred::insphere_filter(a, b, c, d, e);
    if (fo != 0) {
      ASSERT_EQ(fo, pred::orient3d_exact(a, b, c, d)) << "seed 11, i " << i;
    }
    if (fi != 0) {
      ASSERT_EQ(fi, pred::insphere_exact(a, b, c, d, e)) << "seed 11, i " << i;
    }
  }
}

TEST(Predicates, IntegerStageAgreesWithExpansionsUpToTwoToTheTwenty) {
  std::mt19937_64 rng(13);
  for (const int range : {3, 1 << 10, (1 << 20) - 1}) {
    std::uniform_int_distribution<int> u(-range, range);
    for (int i = 0; i < 20000; ++i) {
      pred::IntPoint q[5];
      Vec3d d[5];
      for (int k = 0; k < 5; ++k) {
        q[k] = {u(rng), u(rng), u(rng)};
        d[k] = Vec3d(q[k][0], q[k][1], q[k][2]);
      }
      ASSERT_EQ(pred::orient3d_int(q[0], q[1], q[2], q[3]), pred::orient3d_exact(d[0], d[1], d[2], d[3])) << range << " " << i;
      ASSERT_EQ(pred::insphere_int(q[0], q[1], q[2], q[3], q[4]), pred::insphere_exact(d[0], d[1], d[2], d[3], d[4]))
          << "seed 13, range " << range << ", i " << i;
    }
  }
}

TEST(Predicates, PerturbationDecidesEveryTieAndIsAntisymmetric) {
  // The 8 corners of a cube: every 5 are cospherical. The perturbed sign is never 0, and an odd
  // permutation of the tet (with its ranks) flips it, like the unperturbed determinant.
  std::vector<Vec3d> c;
  for (int i = 0; i < 8; ++i) c.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  int ties = 0;
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 8; ++b)
      for (int d = 0; d < 8; ++d)
        for (int e = 0; e < 8; ++e)
          for (int q = 0; q < 8; ++q) {
            const int id[5] = {a, b, d, e, q};
            bool distinct = true;
            for (int i = 0; i < 5; ++i)
              for (int j = 0; j < i; ++j) distinct &= id[i] != id[j];
            if (!distinct || pred::orient3d(c[a], c[b], c[d], c[e]) == 0) continue;
            const Vec3d* p[5] = {&c[a], &c[b], &c[d], &c[e], &c[q]};
            const std::int64_t rank[5] = {a, b, d, e, q};
            bool tie = false;
            const int s = pred::insphere_sos(p, rank, &tie);
            ties += tie;
            ASSERT_NE(s, 0);
            const Vec3d* p2[5] = {&c[b], &c[a], &c[d], &c[e], &c[q]};
            const std::int64_t rank2[5] = {b, a, d, e, q};
            ASSERT_EQ(pred::insphere_sos(p2, rank2), -s);
          }
  EXPECT_GT(ties, 0);
}

TEST(ReferenceDelaunay, UnitCube) {
  std::vector<Vec3d> p;
  for (int i = 0; i < 8; ++i) p.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  const DelaunayResult r = ref::delaunay(p);
  EXPECT_EQ(r.dimension, 3);
  EXPECT_NEAR(volume(p, r), 1.0, 1e-15);
  EXPECT_TRUE(r.tets.size() == 5 || r.tets.size() == 6) << r.tets.size();
  EXPECT_EQ(cgal::check_delaunay(p, r).errors(), 0u) << cgal::check_delaunay(p, r).summary();
  EXPECT_GT(r.stats.insphere_ties, 0u);
}

TEST(ReferenceDelaunay, DuplicatesMergeIntoTheFirstOccurrence) {
  std::vector<Vec3d> p = {O, X, Y, Z, X, Vec3d(1, 1, 1), O};
  const DelaunayResult r = ref::delaunay(p);
  EXPECT_EQ(r.input_points, 7u);
  EXPECT_EQ(r.distinct_points, 5u);
  for (const auto& t : r.tets)
    for (int v : t) EXPECT_TRUE(v != 4 && v != 6) << "a duplicate's index was used";
  EXPECT_EQ(cgal::check_delaunay(p, r).errors(), 0u);
}

TEST(ReferenceDelaunay, LowerDimensionalInputHasNoTets) {
  EXPECT_EQ(ref::delaunay(std::vector<Vec3d>{}).dimension, -1);
  EXPECT_EQ(ref::delaunay(std::vector<Vec3d>{X, X, X}).dimension, 0);
  const DelaunayResult line = ref::delaunay(std::vector<Vec3d>{O, X, 2 * X, 3 * X});
  EXPECT_EQ(line.dimension, 1);
  EXPECT_TRUE(line.tets.empty());
  const auto plane = conform::make_point_set("coplanar", 6, 1);
  const DelaunayResult r = ref::delaunay(plane);
  EXPECT_EQ(r.dimension, 2);
  EXPECT_TRUE(r.tets.empty());
}

TEST(ReferenceDelaunay, CollinearAndCoplanarPrefixes) {
  // 20 points on a line and 30 on a plane come before the first point off the plane.
  std::vector<Vec3d> p;
  for (int i = 0; i < 20; ++i) p.emplace_back(0.05 * i, 0, 0);
  for (int i = 0; i < 30; ++i) p.emplace_back(0.03 * i, 0.07 * (i % 5), 0);
  p.emplace_back(0.3, 0.3, 1);
  p.emplace_back(0.2, 0.1, -1);
  const DelaunayResult r = ref::delaunay(p);
  EXPECT_EQ(cgal::check_delaunay(p, r).errors(), 0u) << cgal::check_delaunay(p, r).summary();
}

TEST(ReferenceDelaunay, SortedGridInputKeepsCavitiesSmall) {
  // Regression: inserting a grid in its row-by-row input order made cavities of ~205 tets per
  // point on a 30³ grid (quadratic overall); the reference now inserts in a fixed biased random
  // order (BRIO rounds, each in Z-order). A count, not a time, so the check is deterministic.
  const auto p = conform::make_point_set("grid", 20, 1);
  const DelaunayResult r = ref::delaunay(p);
  EXPECT_LT(static_cast<double>(r.stats.cavity_tets) / static_cast<double>(p.size()), 40.0);
  EXPECT_EQ(cgal::check_delaunay(p, r).errors(), 0u);
}

TEST(ReferenceDelaunay, BadCoordinatesAreRefusedWithThePointIndex) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto message = [](std::vector<Vec3d> p) {
    try {
      ref::delaunay(p);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({O, X, Y, Vec3d(0, nan, 0)}).find("point 3: y is not finite"), std::string::npos);
  EXPECT_NE(message({O, X, Y, Vec3d(0, 0, 1e31)}).find("point 3: z"), std::string::npos);
  EXPECT_NE(message({O, X, Vec3d(1e-40, 0, 0), Z}).find("point 2: x"), std::string::npos);
}

TEST(ReferenceDelaunay, EveryPointSetIsValidAndMatchesTheOptimized) {
  for (const std::string& kind : conform::point_set_kinds()) {
    const std::size_t n = kind.rfind("grid", 0) == 0 ? 5 : kind == "coplanar" ? 6 : 300;
    const auto p = conform::make_point_set(kind, n, 3);
    const DelaunayResult r = ref::delaunay(p), o = opt::delaunay(p);
    EXPECT_EQ(cgal::check_delaunay(p, r).errors(), 0u) << kind << ": " << cgal::check_delaunay(p, r).summary();
    EXPECT_EQ(canonical_tets(r.tets), canonical_tets(o.tets)) << kind;
  }
}

// RapidCheck: inputs built to be degenerate — integer lattice points (cospherical and coplanar
// subsets everywhere, duplicates), scaled by a power of two so the arithmetic stays exact or by a
// decimal so it does not, optionally nudged by an ulp. Every output must be valid and the
// reference and optimized tet sets equal.
namespace {
std::vector<Vec3d> degenerate_points() {
  const int side = *rc::gen::inRange(2, 5);
  const int n = *rc::gen::inRange(4, 60);
  const int scale_kind = *rc::gen::inRange(0, 3);
  const double scale = scale_kind == 0 ? 1.0 : scale_kind == 1 ? 0.125 : 0.1;
  const bool nudge = *rc::gen::arbitrary<bool>();
  std::vector<Vec3d> p;
  for (int i = 0; i < n; ++i) {
    Vec3d q(*rc::gen::inRange(0, side), *rc::gen::inRange(0, side), *rc::gen::inRange(0, side));
    q = (q + Vec3d::Constant(1)) * scale;
    if (nudge && *rc::gen::inRange(0, 4) == 0) q.x() = std::nextafter(q.x(), 10.0);
    p.push_back(q);
  }
  return p;
}
std::string dump(const std::vector<Vec3d>& p) {
  std::string s;
  char buf[96];
  for (const auto& q : p) {
    std::snprintf(buf, sizeof buf, "{%.17g, %.17g, %.17g}, ", q.x(), q.y(), q.z());
    s += buf;
  }
  return s;
}
}  // namespace

RC_GTEST_PROP(DelaunayProperties, DegenerateInputIsValidAndTwinsAgree, ()) {
  const std::vector<Vec3d> p = degenerate_points();
  const DelaunayResult r = ref::delaunay(p), o = opt::delaunay(p);
  const auto v = cgal::check_delaunay(p, r);
  RC_ASSERT(v.errors() == 0u);
  if (canonical_tets(r.tets) != canonical_tets(o.tets)) RC_FAIL("reference and optimized differ on " + dump(p));
}

RC_GTEST_PROP(DelaunayProperties, TetSetDoesNotDependOnInputOrderInGeneralPosition, ()) {
  const int n = *rc::gen::inRange(5, 80);
  const auto seed = *rc::gen::inRange(0, 1 << 30);
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> p(static_cast<std::size_t>(n));
  for (auto& q : p) q = {u(rng), u(rng), u(rng)};
  std::vector<int> perm(p.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<int>(i);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Vec3d> s(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) s[i] = p[perm[i]];
  DelaunayResult a = ref::delaunay(p), b = ref::delaunay(s);
  for (auto& t : b.tets)
    for (int& x : t) x = perm[x];
  RC_ASSERT(canonical_tets(a.tets) == canonical_tets(b.tets));
}
