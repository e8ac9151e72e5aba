// The optimized backend's search for contacts between bodies (optimized/cpu/body_contact.cpp)
// against the reference's routine it replaces: the same pushes, bit for bit, through passes that
// grow its boxes (small moves), rebuild them (large moves), snapshot a pair's starting positions
// (several pushes in one pair) and go stale after a push (a later pair with the same bodies).
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>

#include "core/io/formats.h"
#include "core/xpbd.h"
#include "optimized/cpu/body_contact.h"
#include "reference/xpbd/body_contact.h"
#include "test_util.h"
#include "reference/xpbd_stress.h"

namespace softmarch {
namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";

bool same_bits(const std::vector<Vec3d>& a, const std::vector<Vec3d>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3d)) == 0;
}

// Three coarse bunnies near one another: b and c moved by up to 0.12 m and turned about y.
SoftBodyWorld three_bunnies(const Vec3d& off_b, double turn_b, const Vec3d& off_c, double turn_c, double mu_s, double mu_d) {
  static const TetMesh bunny = io::read_tetgen(kBunny);
  SoftBodyWorld w;
  Body a, b, c;
  a.mesh = b.mesh = c.mesh = kBunny;
  b.translate = off_b;
  b.rotate_deg = Vec3d(0, turn_b, 0);
  c.translate = off_c;
  c.rotate_deg = Vec3d(0, turn_c, 0);
  for (Body* body : {&a, &b, &c}) {
    body->static_friction = mu_s;
    body->dynamic_friction = mu_d;
  }
  add_body(w, bunny, a, "/bodies/0");
  add_body(w, bunny, b, "/bodies/1");
  add_body(w, bunny, c, "/bodies/2");
  return w;
}

// One pass: every ordered pair whose boxes (taken at the pass's start) overlap, in body order, by
// the reference's routine or by the optimized search; each pair one call that makes its vertex and
// then its edge contacts (Part::Both, no held contacts), or (solver) as the solvers run it: every
// pair's vertex contacts, then the boxes taken again and every pair's edge contacts, with each
// pair's held contacts, which leave out the edges at its vertex contacts. *edges, the edge
// contacts made (solver).
int pass(const ref::BodyContacts& rule, opt::ContactSearch* fast, std::vector<Vec3d>& x, const std::vector<Vec3d>& x_prev,
         const std::vector<double>& inv_mass, std::vector<char>& touched, bool solver = false, int* edges = nullptr) {
  using Part = ref::BodyContacts::Part;
  std::map<std::pair<int, int>, ref::BodyContacts::HeldList> held;
  int pushed = 0;
  for (const Part part : solver ? std::vector<Part>{Part::Vertices, Part::Edges} : std::vector<Part>{Part::Both}) {
    std::vector<Aabb> boxes;
    for (int b = 0; b < rule.bodies(); ++b) {
      boxes.push_back(rule.box(b, x.data()));
      if (fast) fast->invalidate(b);
    }
    for (int a = 0; a < rule.bodies(); ++a)
      for (int b = 0; b < rule.bodies(); ++b) {
        const Aabb &ba = boxes[static_cast<std::size_t>(a)], &bb = boxes[static_cast<std::size_t>(b)];
        if (a == b || Aabb::intersect(ba, bb).empty()) continue;
        ref::BodyContacts::HeldList* list = solver ? &held[{a, b}] : nullptr;
        pushed += fast ? fast->resolve(a, b, ba, bb, x.data(), inv_mass.data(), touched.data(), x_prev.data(), list, true, part)
                       : rule.resolve(a, b, ba, bb, x.data(), inv_mass.data(), touched.data(), x_prev.data(), list, true, part);
      }
  }
  if (edges)
    for (const auto& [pair, list] : held)
      for (const auto& h : list) *edges += h.p2 >= 0 ? 1 : 0;
  return pushed;
}

// Pins one particle in twenty and jitters every vertex by up to `jitter` (a generator seeded with
// `seed`), then four passes with both searches, each after moving every vertex at random (as a
// substep's sweeps would): by up to 0.2 mm (the boxes are grown, not rebuilt), 2 mm, 2 cm (rebuilt:
// a quarter of the coarse bunny's mean tet is about 5 mm), 0.2 mm. Returns the first pass (0–3)
// after which the two differ in their count, a position (bit for bit) or a touched flag, −1 when
// none; *pushed, the pushes over all passes, *rebuilds, the hierarchies'.
int first_difference(const SoftBodyWorld& w, double jitter, std::uint32_t seed, int* pushed, long* rebuilds,
                     bool solver = false, int* edges = nullptr, long* retaken = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> inv_mass = w.inv_mass;
  for (double& m : inv_mass)
    if (u(rng) > 0.9) m = 0;
  std::vector<Vec3d> x = w.x;
  for (Vec3d& p : x) p += jitter * Vec3d(u(rng), u(rng), u(rng));
  const ref::BodyContacts rule(w);
  opt::ContactSearch fast(rule, w.x);
  std::vector<Vec3d> x_ref = x, x_fast = x;
  std::vector<char> touched_ref(x.size(), 0), touched_fast(x.size(), 0);
  *pushed = 0;
  int k = 0;
  for (double move : {2e-4, 2e-3, 2e-2, 2e-4}) {
    const std::vector<Vec3d> x_prev = x_ref;
    for (std::size_t i = 0; i < x_ref.size(); ++i) {
      const Vec3d d = move * Vec3d(u(rng), u(rng), u(rng));
      x_ref[i] += d;
      x_fast[i] += d;
    }
    const int n_ref = pass(rule, nullptr, x_ref, x_prev, inv_mass, touched_ref, solver, edges);
    const int n_fast = pass(rule, &fast, x_fast, x_prev, inv_mass, touched_fast, solver);
    *pushed += n_ref;
    if (n_fast != n_ref || !same_bits(x_fast, x_ref) || touched_fast != touched_ref) return k;
    ++k;
  }
  *rebuilds = fast.rebuilds();
  if (retaken) *retaken = fast.candidates_retaken();
  return -1;
}

}  // namespace

// Random placements of three bunnies (offsets up to 0.12 m, turns about y), friction on or off,
// some particles pinned, every vertex jittered by up to 1 cm; then the four passes of
// first_difference, one call a pair and as the solvers run them. Both searches must push the same
// count and leave every position and touched flag the same, bit for bit: vertex contacts and
// edge contacts.
RC_GTEST_PROP(XpbdBodyContact, FastSearchPushesTheSameBits, ()) {
  auto offset = [] {
    return Vec3d(*rc::gen::inRange(-120, 121) * 1e-3, *rc::gen::inRange(-120, 121) * 1e-3, *rc::gen::inRange(-120, 121) * 1e-3);
  };
  const Vec3d off_b = offset(), off_c = offset();
  const double turn_b = *rc::gen::inRange(0, 360), turn_c = *rc::gen::inRange(0, 360);
  const bool friction = *rc::gen::arbitrary<bool>();
  const double jitter = *rc::gen::inRange(0, 11) * 1e-3;
  const auto seed = *rc::gen::arbitrary<std::uint32_t>();
  const SoftBodyWorld w = three_bunnies(off_b, turn_b, off_c, turn_c, friction ? 0.5 : 0, friction ? 0.3 : 0);
  int total = 0;
  long rebuilds = 0;
  int edges = 0;
  long retaken = 0;
  RC_ASSERT(first_difference(w, jitter, seed, &total, &rebuilds, true, &edges, &retaken) == -1);
  RC_CLASSIFY(total > 0, "some vertex pushed");
  RC_CLASSIFY(edges > 0, "some edge contact, as the solvers pass");
  RC_CLASSIFY(rebuilds > 3, "rebuilt after the first build");
  RC_CLASSIFY(retaken > 0, "edge candidates taken again after pushes");
}

// The shrunk counterexample of FastSearchPushesTheSameBits that found the near-tie rule (reference
// body_contact.cpp, BodyContacts::beyond): vertex 717 of the third bunny is nearest to two of the
// first bunny's triangles (168 and 323) at distances that differ by rounding only; the reference's
// scan took 168 (C ≥ 0: no push), the hierarchy, visiting 323 first, pruned 168 as "no nearer" and
// pushed through 323, and the two passes parted at the second pass's pair (2, 0): 38 against 39
// pushes. Pruning only what is beyond the best by more than rounding makes both take the lowest
// index of the least computed distance.
TEST(XpbdBodyContact, NearTieBetweenTrianglesGoesToTheLowerIndex) {
  const SoftBodyWorld w = three_bunnies(Vec3d(-64, -103, -78) * 1e-3, 79, Vec3d(-104, -109, -115) * 1e-3, 96, 0, 0);
  int pushed = 0;
  long rebuilds = 0;
  EXPECT_EQ(first_difference(w, 2e-3, 100, &pushed, &rebuilds), -1);
  EXPECT_GT(pushed, 0);
}

// Far from the origin the float culls round coarsely (float's step at 300 km is 3 cm, far above the
// pushes and the boxes' growth): three overlapping bunnies of FastSearchPushesTheSameBits moved
// there, with friction, through first_difference's four passes as the solvers run them (vertex
// and edge contacts; boxes grown, shifted and rebuilt) give the same bits as the reference. (It
// does not isolate the culls' widening by 1e-6 of the coordinates: without it this still passed,
// measured; the outward rounding of every float box alone kept the contacts here.)
TEST(XpbdBodyContact, FastSearchSameBitsFarFromTheOrigin) {
  SoftBodyWorld w = three_bunnies(Vec3d(0.04, 0.02, -0.03), 40, Vec3d(-0.05, 0.03, 0.06), 200, 0.5, 0.3);
  for (Vec3d& p : w.x) p += Vec3d(3e5, -1.5e5, 2.5e5);
  int pushed = 0, edges = 0;
  long rebuilds = 0;
  EXPECT_EQ(first_difference(w, 5e-3, 2026, &pushed, &rebuilds, true, &edges), -1);
  EXPECT_GT(pushed, 0);
  EXPECT_GT(edges, 0);
}

// The edge candidates of a body whose triangle hierarchy is one group (a single tet: 4 triangles,
// at most 8 leaves, where edge_candidates takes the whole level as its only group), on both sides
// of a pair: one edge of the tet passes under the top face of a cube with both ends outside it,
// and the cube's top edge passes through the tet's lower corner the same way. Both searches make
// the same edge contacts, bit for bit, in one pass as the solvers run it and in three (the second
// and third after moving every vertex by 1 mm).
TEST(XpbdBodyContact, FastSearchEdgeContactsOfASingleTet) {
  SoftBodyWorld w;
  const TetMesh cube = test::box_tets(1, 1, 1, 0.1);
  Body c;
  c.mesh = "cube";
  add_body(w, cube, c, "/bodies/0");
  const Aabb box = cube.bounds();
  const Vec3d mid = box.center();
  const double top = box.hi.y();
  TetMesh tet;
  tet.vertices = {Vec3d(mid.x() + 0.013, top - 0.005, box.lo.z() - 0.05), Vec3d(mid.x() + 0.013, top - 0.005, box.hi.z() + 0.05),
                  Vec3d(mid.x() - 0.017, top + 0.08, mid.z()), Vec3d(mid.x() + 0.043, top + 0.08, mid.z())};
  tet.tets = {{0, 1, 2, 3}};
  if (tet.tet_volume(0) < 0) tet.tets = {{0, 2, 1, 3}};
  Body t;
  t.mesh = "tet";
  add_body(w, tet, t, "/bodies/1");
  const ref::BodyContacts rule(w);
  ASSERT_EQ(rule.surface(1).size(), 4u);
  // before anything moves: no vertex of either inside the other, an edge of each through the other
  const ref::BodyContacts::Overlap o = rule.overlap(w.x.data());
  ASSERT_EQ(o.vertices, 0);
  ASSERT_GE(o.edges, 2);
  opt::ContactSearch fast(rule, w.x);
  std::vector<Vec3d> x_ref = w.x, x_fast = w.x;
  std::vector<char> touched_ref(w.x.size(), 0), touched_fast(w.x.size(), 0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  for (int k = 0; k < 3; ++k) {
    const std::vector<Vec3d> x_prev = x_ref;
    if (k > 0)
      for (std::size_t i = 0; i < x_ref.size(); ++i) {
        const Vec3d d(u(rng), u(rng), u(rng));
        x_ref[i] += d;
        x_fast[i] += d;
      }
    int edges = 0;
    const int n_ref = pass(rule, nullptr, x_ref, x_prev, w.inv_mass, touched_ref, true, &edges);
    const int n_fast = pass(rule, &fast, x_fast, x_prev, w.inv_mass, touched_fast, true);
    if (k == 0) {
      EXPECT_GE(edges, 2) << "an edge contact each way";
    }
    EXPECT_EQ(n_fast, n_ref) << "pass " << k;
    EXPECT_TRUE(same_bits(x_fast, x_ref)) << "pass " << k;
    EXPECT_EQ(touched_fast, touched_ref) << "pass " << k;
  }
}

// A body with a non-finite position is searched by the reference's routine itself (its boxes
// could hold a NaN bound): a NaN vertex in the second of two overlapping bunnies gives the same
// bits and count as the reference, and the first body's vertices inside it are still found.
TEST(XpbdBodyContact, FastSearchHandsANonFiniteBodyToTheReference) {
  const SoftBodyWorld w = three_bunnies(Vec3d(0.04, 0.01, 0.02), 30, Vec3d(3, 0, 0), 0, 0.5, 0.3);
  const ref::BodyContacts rule(w);
  opt::ContactSearch fast(rule, w.x);
  std::vector<Vec3d> x = w.x;
  x[static_cast<std::size_t>(rule.vertex_begin(1) + 7)] = Vec3d(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  std::vector<Vec3d> x_ref = x, x_fast = x;
  std::vector<char> touched_ref(x.size(), 0), touched_fast(x.size(), 0);
  const int n_ref = pass(rule, nullptr, x_ref, w.x, w.inv_mass, touched_ref);
  const int n_fast = pass(rule, &fast, x_fast, w.x, w.inv_mass, touched_fast);
  EXPECT_GT(n_ref, 0);
  EXPECT_EQ(n_fast, n_ref);
  EXPECT_TRUE(same_bits(x_fast, x_ref));
  EXPECT_EQ(touched_fast, touched_ref);
}

// The optimized search keeps the rule for edges at vertex contacts (test::expect_edge_at_vertex_contact_rule).
TEST(XpbdBodyContact, FastSearchPushesAnEdgeAtAVertexContactWhenDeep) {
  test::expect_edge_at_vertex_contact_rule(
      [](const SoftBodyWorld& w, const ref::BodyContacts& rule, std::vector<Vec3d>& x, ref::BodyContacts::HeldList* held) {
        opt::ContactSearch fast(rule, x);
        std::vector<char> touched(x.size(), 0);
        return fast.resolve(1, 0, rule.box(1, x.data()), rule.box(0, x.data()), x.data(), w.inv_mass.data(), touched.data(),
                            nullptr, held, true, ref::BodyContacts::Part::Both);
      },
      "optimized search");
}

// ContactSearch's float boxes, one bound at a time (down / up) and 8 at a time with AVX-512's
// directed-rounding conversions: the same bits for random doubles and the cases apart (±0, floats
// exactly, a half-ulp either way, float's subnormals and beyond its range, ±infinity, NaN, boxes
// of fewer than 8), and each bound the float at or below (lo) / at or above (hi) the double.
TEST(XpbdBodyContact, CullBoundsOfBothWaysAgree) {
  if (!opt::detail::cull_group_avx512_available()) GTEST_SKIP() << "no AVX-512 here";
  std::mt19937_64 rng(7);
  const double fmax = std::numeric_limits<float>::max(), inf = std::numeric_limits<double>::infinity();
  const std::vector<double> special = {0.0, -0.0, 1.0, -1.0, 1.0 + 0x1p-24, 1.0 - 0x1p-25, 0x1p-149, -0x1p-149, 0x1p-150,
                                       -0x1p-151, 1e-300, -1e-300, fmax, -fmax, fmax * (1 + 0x1p-30), 1e300, -1e300, inf, -inf,
                                       std::numeric_limits<double>::quiet_NaN(), 0.1, -0.1, 1234.5678, -0.70710678118654752};
  std::uniform_real_distribution<double> mant(-1, 1);
  std::uniform_int_distribution<int> ex(-160, 140), pick(0, static_cast<int>(special.size()) - 1), coin(0, 2);
  int compared = 0;
  for (int round = 0; round < 2000; ++round) {
    Aabb boxes[8];
    for (auto& b : boxes)
      for (int d = 0; d < 3; ++d) {
        b.lo[d] = coin(rng) == 0 ? special[static_cast<std::size_t>(pick(rng))] : std::ldexp(mant(rng), ex(rng));
        b.hi[d] = coin(rng) == 0 ? special[static_cast<std::size_t>(pick(rng))] : std::ldexp(mant(rng), ex(rng));
      }
    const std::size_t n = 1 + static_cast<std::size_t>(round % 8);
    float a[48], b[48];
    opt::detail::cull_group_scalar(boxes, n, a);
    opt::detail::cull_group_avx512(boxes, n, b);
    ASSERT_EQ(std::memcmp(a, b, sizeof a), 0) << "round " << round << ", seed 7";
    for (std::size_t j = 0; j < n; ++j)
      for (int d = 0; d < 3; ++d) {
        const double lo = boxes[j].lo[d], hi = boxes[j].hi[d];
        const float flo = a[static_cast<std::size_t>(d) * 8 + j], fhi = a[static_cast<std::size_t>(d + 3) * 8 + j];
        if (std::isnan(lo)) {
          EXPECT_TRUE(std::isnan(flo));
        } else if (std::abs(lo) <= fmax) {
          EXPECT_LE(static_cast<double>(flo), lo);
          EXPECT_GT(static_cast<double>(std::nextafter(flo, std::numeric_limits<float>::infinity())), lo) << lo;
        }
        if (!std::isnan(hi) && std::abs(hi) <= fmax) {
          EXPECT_GE(static_cast<double>(fhi), hi);
          EXPECT_LT(static_cast<double>(std::nextafter(fhi, -std::numeric_limits<float>::infinity())), hi) << hi;
        }
        ++compared;
      }
  }
  std::printf("%d bounds compared\n", compared);
}

// The body pass's float test of a vertex against a pair's region (any_vertex_in) before its double
// test: every float x whose double sum o + x lies in [lo, hi] passes it. Random offsets and regions
// over magnitudes 1e-3 to 1e4 m (and regions across the offset), with the floats at and within 4
// ulps of each end of [lo − o, hi − o]. Rounding to the nearest float alone keeps every float at or
// beyond a rounded end; what it misses are the floats that vanish in the sum: without the widening
// (m = 0) the test failed at round 1 (o = lo = 1395.82…, x = −4 · 2⁻¹⁴⁹: o + x is o).
TEST(XpbdBodyContact, FloatIntervalOfASumHoldsEveryFloatInside) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_int_distribution<int> ex(-10, 14);
  const float inf = std::numeric_limits<float>::infinity();
  long inside = 0;
  for (int round = 0; round < 20000; ++round) {
    const double o = std::ldexp(unit(rng), ex(rng));
    const double c = (round % 2 == 0 ? o : 0.0) + std::ldexp(unit(rng), ex(rng));
    const double half = std::abs(std::ldexp(unit(rng), ex(rng) - 4));
    // Every fourth region starts at o itself: the floats near 0 then add nothing to o (o + x
    // rounds to o), and those below 0 are inside too.
    const double lo = round % 4 == 1 ? o : c - half, hi = round % 4 == 1 ? o + half : c + half;
    float flo = 0, fhi = 0;
    ASSERT_TRUE(opt::detail::float_interval_of_sum(lo, hi, o, &flo, &fhi));
    for (const double end : {lo - o, hi - o}) {
      float x = static_cast<float>(end);
      for (int k = 0; k < 4; ++k) x = std::nextafter(x, -inf);
      for (int k = 0; k < 9; ++k, x = std::nextafter(x, inf)) {
        const double sum = o + static_cast<double>(x);
        if (!(lo <= sum && sum <= hi)) continue;
        ++inside;
        ASSERT_TRUE(flo <= x && x <= fhi) << "round " << round << ", seed 11: o " << o << ", [" << lo << ", " << hi
                                          << "], x " << x << " outside [" << flo << ", " << fhi << "]";
      }
    }
  }
  EXPECT_GT(inside, 100000);  // the ends' floats were mostly inside: the test tested something
  float a = 0, b = 0;
  EXPECT_FALSE(opt::detail::float_interval_of_sum(0, std::numeric_limits<double>::infinity(), 0, &a, &b));
  ASSERT_TRUE(opt::detail::float_interval_of_sum(-1e300, 1e300, 0, &a, &b));  // beyond float's range
  EXPECT_EQ(a, -inf);
  EXPECT_EQ(b, inf);
}

}  // namespace softmarch
