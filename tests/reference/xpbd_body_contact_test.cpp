// Body against body (reference/xpbd/body_contact.cpp): its search against the rule it implements,
// tested by brute force. The search's prefilters (the two boxes' overlap, the chunked tet filter,
// the grid over the overlap, the triangle boxes) only save work: they must not change which
// vertices are found inside, nor the contact each gets.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "reference/xpbd/body_contact.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"
#include "xpbd_stress.h"

namespace softmarch {
namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";

// The rule written out with no culling, in the same arithmetic (body_contact.cpp's header): a
// boundary vertex p of A is inside B when some tet of B of positive volume has all four
// sub-volumes with p ≥ 0; its contact is B's nearest boundary triangle (the first of the nearest,
// in triangle order), Ericson's closest point q (ref::closest_barycentric, the search's own: the
// prefilters are what is tested), the outward unit normal n, and C = n·(p − q), kept when C < 0.
double volume6(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) { return (b - a).cross(c - a).dot(d - a); }

std::vector<ref::BodyContacts::Found> brute_force(const SoftBodyWorld& w, const SoftBodyRange& A, const SoftBodyRange& B,
                                                  const std::vector<Vec3d>& x) {
  std::vector<int> boundary;
  for (const auto& f : A.surface) boundary.insert(boundary.end(), f.begin(), f.end());
  std::sort(boundary.begin(), boundary.end());
  boundary.erase(std::unique(boundary.begin(), boundary.end()), boundary.end());
  std::vector<ref::BodyContacts::Found> out;
  for (int i : boundary) {
    const Vec3d& p = x[static_cast<std::size_t>(i)];
    bool inside = false;
    for (int t = B.tet_begin; t < B.tet_end && !inside; ++t) {
      const auto& q = w.tets[static_cast<std::size_t>(t)];
      const Vec3d &x0 = x[static_cast<std::size_t>(q[0])], &x1 = x[static_cast<std::size_t>(q[1])];
      const Vec3d &x2 = x[static_cast<std::size_t>(q[2])], &x3 = x[static_cast<std::size_t>(q[3])];
      if (!(volume6(x0, x1, x2, x3) > 0)) continue;
      inside = volume6(p, x1, x2, x3) >= 0 && volume6(x0, p, x2, x3) >= 0 && volume6(x0, x1, p, x3) >= 0 &&
               volume6(x0, x1, x2, p) >= 0;
    }
    if (!inside) continue;
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_t = 0;
    Vec3d best_beta = Vec3d::Zero();
    for (std::size_t k = 0; k < B.surface.size(); ++k) {
      const auto& f = B.surface[k];
      const Vec3d &a = x[static_cast<std::size_t>(f[0])], &b = x[static_cast<std::size_t>(f[1])], &c = x[static_cast<std::size_t>(f[2])];
      const Vec3d beta = ref::closest_barycentric(p, a, b, c);
      const double d2 = (p - (beta[0] * a + beta[1] * b + beta[2] * c)).squaredNorm();
      if (d2 < best) {
        best = d2;
        best_t = k;
        best_beta = beta;
      }
    }
    const auto& f = B.surface[best_t];
    const Vec3d &a = x[static_cast<std::size_t>(f[0])], &b = x[static_cast<std::size_t>(f[1])], &c = x[static_cast<std::size_t>(f[2])];
    const Vec3d nrm = (b - a).cross(c - a);
    if (!(nrm.norm() > 0)) continue;
    const Vec3d n = nrm / nrm.norm();
    const double C = n.dot(p - (best_beta[0] * a + best_beta[1] * b + best_beta[2] * c));
    if (!(C < 0)) continue;
    ref::BodyContacts::Found found;
    found.p = i;
    found.tri = f;
    found.beta = best_beta;
    found.n = n;
    found.C = C;
    out.push_back(found);
  }
  return out;
}

}  // namespace

// Two coarse bunnies, the second moved by up to 0.12 m on each axis and turned about y, every
// vertex of both jittered by up to `jitter` (from 0 to 1 cm: deformed tets, and at the top some
// inverted, which the rule skips). BodyContacts::find (both orders of the pair) must return the
// brute force's vertices, in its order, with the same triangle and barycentric coordinates and the
// same C: the prefilters are exact and the arithmetic is the same, so bit for bit. A near-tie
// between two triangles (distances equal but for rounding) is decided by the computed distances,
// not by the boxes' bound: the search prunes only what is beyond the best by more than rounding
// (BodyContacts::beyond; the counterexample that showed it, in the optimized search, is
// XpbdBodyContact.NearTieBetweenTrianglesGoesToTheLowerIndex).
RC_GTEST_PROP(XpbdBodyContact, FindAgreesWithTheRuleByBruteForce, ()) {
  static const TetMesh bunny = io::read_tetgen(kBunny);
  const Vec3d offset(*rc::gen::inRange(-120, 121) * 1e-3, *rc::gen::inRange(-120, 121) * 1e-3, *rc::gen::inRange(-120, 121) * 1e-3);
  const double angle = *rc::gen::inRange(0, 360);
  const double jitter = *rc::gen::inRange(0, 11) * 1e-3;
  const auto seed = *rc::gen::arbitrary<std::uint32_t>();
  SoftBodyWorld w;
  Body a, b;
  a.mesh = b.mesh = kBunny;
  b.translate = offset;
  b.rotate_deg = Vec3d(0, angle, 0);
  add_body(w, bunny, a, "/bodies/0");
  add_body(w, bunny, b, "/bodies/1");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> x = w.x;
  for (Vec3d& p : x) p += jitter * Vec3d(u(rng), u(rng), u(rng));
  const std::vector<SoftBodyRange> ranges = body_ranges(w);
  const ref::BodyContacts bc(w);
  int found_total = 0;
  for (int first = 0; first < 2; ++first) {
    const int other = 1 - first;
    const auto got = bc.find(first, other, bc.box(first, x.data()), bc.box(other, x.data()), x.data());
    const auto want = brute_force(w, ranges[static_cast<std::size_t>(first)], ranges[static_cast<std::size_t>(other)], x);
    RC_ASSERT(got.size() == want.size());
    for (std::size_t k = 0; k < got.size(); ++k) {
      RC_ASSERT(got[k].p == want[k].p);
      RC_ASSERT(got[k].tri == want[k].tri);
      RC_ASSERT(got[k].beta == want[k].beta);
      RC_ASSERT(got[k].C == want[k].C);
    }
    found_total += static_cast<int>(got.size());
  }
  RC_CLASSIFY(found_total > 0, "some vertex inside");
}

// A contact an earlier pass of the substep pushed keeps its static friction at a pass that no
// longer finds its vertex inside, and that pass counts it as a move (the optimized backend keeps
// only what a pair reports moved). Found in review: with the slab pinned, such a friction moves
// only the vertex, and the pass returned 0, so the optimized backend dropped the move. A bottom
// corner of the block of block_on_slab_world is moved 0.1 mm along x and 1 mm into the slab: the
// first pass pushes it out and cancels the 0.1 mm (within μ_s d = 0.5 mm); lifted 0.1 mm clear of
// the slab and moved 0.05 mm more, the second pass must put it back to its start in x and say so.
TEST(XpbdBodyContact, FrictionOfAHeldContactCountsAsAMove) {
  const SoftBodyWorld w = test::block_on_slab_world(0.4, 10);
  const ref::BodyContacts bc(w);
  int p = -1;
  for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end && p < 0; ++i)
    if (w.x[static_cast<std::size_t>(i)].y() == 0) p = i;
  ASSERT_GE(p, 0);
  const auto u = static_cast<std::size_t>(p);
  const std::vector<Vec3d> x_prev = w.x;
  std::vector<Vec3d> x = w.x;
  x[u] += Vec3d(1e-4, -1e-3, 0);
  std::vector<char> touched(x.size(), 0);
  ref::BodyContacts::HeldList held;
  EXPECT_EQ(bc.resolve(1, 0, bc.box(1, x.data()), bc.box(0, x.data()), x.data(), w.inv_mass.data(), touched.data(),
                       x_prev.data(), &held, false),
            1);
  ASSERT_EQ(held.size(), 1u);
  EXPECT_NEAR(x[u].x(), x_prev[u].x(), 1e-15) << "static friction cancelled the slip";
  EXPECT_NEAR(x[u].y(), 0.0, 1e-15) << "pushed out to the slab's top";
  x[u] += Vec3d(5e-5, 1e-4, 0);
  EXPECT_EQ(bc.resolve(1, 0, bc.box(1, x.data()), bc.box(0, x.data()), x.data(), w.inv_mass.data(), touched.data(),
                       x_prev.data(), &held, false),
            1)
      << "the held contact's friction moved the vertex";
  EXPECT_NEAR(x[u].x(), x_prev[u].x(), 1e-15);
  EXPECT_NEAR(x[u].y(), 1e-4, 1e-15) << "no push: it is outside";
}

// An edge with an end at a vertex contact of the pair, crossing the other body deeper than
// deep_edge(), is an edge contact (test::expect_edge_at_vertex_contact_rule). Before, such an edge
// was left to the vertex contact however deep: in the benchmark's pile of 100 bunnies an edge went
// 12.7 mm through (now 1.34 mm; docs/xpbd.md, edge contacts).
TEST(XpbdBodyContact, EdgeAtAVertexContactIsPushedWhenDeep) {
  test::expect_edge_at_vertex_contact_rule(
      [](const SoftBodyWorld& w, const ref::BodyContacts& rule, std::vector<Vec3d>& x, ref::BodyContacts::HeldList* held) {
        std::vector<char> touched(x.size(), 0);
        return rule.resolve(1, 0, rule.box(1, x.data()), rule.box(0, x.data()), x.data(), w.inv_mass.data(), touched.data(),
                            nullptr, held, true, ref::BodyContacts::Part::Both);
      },
      "reference");
}

// Bodies tied by an attachment overlap where they are tied, so body contacts leave the pair out
// (BodyContacts::tied): fixtures/scenes/bunny-glued.json with physics.body_contacts on steps the
// same bits as with it off, and overlap() (the diagnostics' body penetrations) does not count the
// tied pair, where it counts the half-size bunny's head inside the big one once they are untied.
TEST(XpbdBodies, TiedBodiesDoNotCollideWithEachOther) {
  SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  SoftBodyWorld with = w;
  with.physics.body_contacts = true;
  ref::ReferenceSimulation off(w), on(with);
  for (int f = 0; f < 10; ++f) {
    off.step_frame();
    on.step_frame();
  }
  for (std::size_t i = 0; i < w.x.size(); ++i) ASSERT_EQ(off.state().x[i], on.state().x[i]) << "particle " << i;
  EXPECT_EQ(ref::BodyContacts(with).overlap(w.x.data()).vertices, 0);
  SoftBodyWorld untied = with;
  untied.attachments.clear();
  EXPECT_GT(ref::BodyContacts(untied).overlap(w.x.data()).vertices, 0);
}

}  // namespace softmarch
