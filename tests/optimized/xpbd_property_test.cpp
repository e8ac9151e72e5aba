// Property tests of the optimized XPBD twin over random worlds (RapidCheck): 1 to 4 jittered
// blocks of tets of 1 to 3 cubes a side (bodies whose particle counts are not multiples of the 8
// lanes, colours of a few constraints, some particles pinned), random compliances (rigid,
// compliant, volume off, Neo-Hookean), substeps, iterations, damping, friction, ground, SDF worlds
// of several objects, body contacts and sleeping. What must hold for every one of them:
//   - the options that change scheduling, not arithmetic, change no bit (thread count, SDF
//     culling, the sweeps' AVX-512 build, bodies stepped alone or in lockstep, either contact
//     search): XpbdProperty.SchedulingChangesNoBit;
//   - in free fall the twin follows the reference on the colour-ordered world within float's
//     rounding, the bound derived in XpbdTwin.MatchesTheReferenceInFreeFall:
//     XpbdProperty.FreeFallMatchesTheReferenceWithinRounding;
//   - in free flight (no gravity, ground or SDF) the twin keeps the linear momentum of the free
//     particles, to float rounding: XpbdProperty.FreeFlightKeepsMomentum;
//   - stressed starts (mirrored, flattened, collapsed to a point, a frame 10× too long, compliance
//     0 or 10³) stay finite in both solvers: XpbdProperty.StressedStartsStayFinite.
// RapidCheck prints the seed and the shrunk case on a failure; each one found becomes a named test
// below the properties.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <tuple>

#include "core/error.h"
#include "core/mesh.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "optimized/cpu/xpbd.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"

namespace softmarch {
namespace {

// The most rounded corrections a particle takes in a substep: iterations × (its edges + its tets,
// twice for a Neo-Hookean tet's pair), the n_c of the rounding bounds below.
// The size X of the coordinates the twin rounds: it holds each body's positions relative to an
// origin, its box's centre rounded to 1/1024 m (moved at a frame's start when the body has
// drifted from it by more than its half-extent), so X is the largest |x − c| over the bodies and
// the given states, c a body's first box centre, plus the grid's half step.
double local_size(const SoftBodyWorld& w, std::initializer_list<const SimState*> states) {
  double X = 0;
  for (const SoftBodyRange& b : body_ranges(w)) {
    Aabb box;
    for (int i = b.vertex_begin; i < b.vertex_end; ++i) box.extend(w.x[static_cast<std::size_t>(i)]);
    const Vec3d c = box.center();
    for (const SimState* s : states)
      for (int i = b.vertex_begin; i < b.vertex_end; ++i) X = std::max(X, (s->x[static_cast<std::size_t>(i)] - c).cwiseAbs().maxCoeff());
    for (int i = b.vertex_begin; i < b.vertex_end; ++i) X = std::max(X, (w.x[static_cast<std::size_t>(i)] - c).cwiseAbs().maxCoeff());
  }
  return X + 1.0 / 2048;
}

double corrections_per_substep(const SoftBodyWorld& w) {
  std::vector<int> valence(w.x.size(), 0);
  for (const auto& e : w.edges)
    for (int i : e) ++valence[static_cast<std::size_t>(i)];
  for (std::size_t t = 0; t < w.tets.size(); ++t)
    for (int i : w.tets[t]) valence[static_cast<std::size_t>(i)] += w.nh_mu[t] > 0 ? 2 : 1;
  return w.physics.iterations * *std::max_element(valence.begin(), valence.end());
}

SimState run_optimized(const SoftBodyWorld& w, int frames, int threads, const opt::OptimizedXpbdOptions& o = {}) {
  tbb::task_arena arena(threads);
  auto sim = opt::make_optimized_simulation(w, o);
  arena.execute([&] {
    for (int f = 0; f < frames; ++f) sim->step_frame();
  });
  return sim->state();
}

bool same_bits(const SimState& a, const SimState& b) {
  return a.x.size() == b.x.size() && std::memcmp(a.x.data(), b.x.data(), a.x.size() * sizeof(Vec3d)) == 0 &&
         std::memcmp(a.v.data(), b.v.data(), a.v.size() * sizeof(Vec3d)) == 0 && a.contacts == b.contacts;
}

bool all_finite(const SimState& s) {
  for (std::size_t i = 0; i < s.x.size(); ++i)
    if (!s.x[i].allFinite() || !s.v[i].allFinite()) return false;
  return true;
}

// The largest magnitude the twin's constraints form from a state, in double: an edge's squared
// length, and per tet the triple product of its edge vectors (6V, the volume constraint's) or, for
// a Neo-Hookean tet, ‖F‖²_F and det F (F = D_s D_m⁻¹: its C_D² and C_H) and the terms of its 2×2
// solve: each corner's |∇C_H|² and w |∇C_H|², and A·D (A = Σ w |∇C_D|², D = Σ w |∇C_H|², the
// system's diagonal less the α̃'s; ∇C_H = cof F D_m⁻ᵀ grows as F², so it passes FLT_MAX first:
// the counterexample below, a pin turned about a centre 1e11 m away); for a volume tet, the terms
// its float arithmetic forms, not only the triple product's value: the cross products' terms
// |e_a| |e_b| of its edge vectors from x0, their squares (w |∇C|², ∇C = e_a × e_b / 6, in the
// denominator) and the triple product's |e_1| |e_2| |e_3| (the counterexample
// KeyframedPinFarFromItsCentreLeavesFloatsRange: nearly parallel edges 2.4e16 m long, whose 6V is
// 6.7e35 but whose |e_a × e_b|² passes FLT_MAX as the float twin computes it). Past FLT_MAX
// (3.4e38) the state is one that float arithmetic cannot step, whatever the door let in.
double largest_product(const SoftBodyWorld& w, const SimState& s) {
  double most = 0;
  for (const auto& e : w.edges) most = std::max(most, (s.x[static_cast<std::size_t>(e[1])] - s.x[static_cast<std::size_t>(e[0])]).squaredNorm());
  for (std::size_t t = 0; t < w.tets.size(); ++t) {
    const auto& q = w.tets[t];
    const Mat3d D = tet_shape_matrix(s.x[static_cast<std::size_t>(q[0])], s.x[static_cast<std::size_t>(q[1])],
                                     s.x[static_cast<std::size_t>(q[2])], s.x[static_cast<std::size_t>(q[3])]);
    if (w.nh_mu[t] > 0) {
      const Mat3d F = D * w.tet_inv_rest[t];
      most = std::max({most, F.squaredNorm(), std::abs(F.determinant())});
      Mat3d cof;
      cof << F.col(1).cross(F.col(2)), F.col(2).cross(F.col(0)), F.col(0).cross(F.col(1));
      const Mat3d GH = cof * w.tet_inv_rest[t].transpose(), GD = F * w.tet_inv_rest[t].transpose() / std::max(F.norm(), 1e-300);
      double A = 0, Dh = 0;
      for (int c = 0; c < 4; ++c) {
        const Vec3d gh = c == 0 ? Vec3d(-(GH.col(0) + GH.col(1) + GH.col(2))) : Vec3d(GH.col(c - 1));
        const Vec3d gd = c == 0 ? Vec3d(-(GD.col(0) + GD.col(1) + GD.col(2))) : Vec3d(GD.col(c - 1));
        const double wc = w.inv_mass[static_cast<std::size_t>(q[static_cast<std::size_t>(c)])];
        most = std::max({most, gh.squaredNorm(), wc * gh.squaredNorm()});
        A += wc * gd.squaredNorm();
        Dh += wc * gh.squaredNorm();
      }
      most = std::max(most, A * Dh);
    } else {
      const double a = D.col(0).norm(), b = D.col(1).norm(), c = D.col(2).norm();
      double wmax = 0;
      for (int k = 0; k < 4; ++k) wmax = std::max(wmax, w.inv_mass[static_cast<std::size_t>(q[static_cast<std::size_t>(k)])]);
      const double cross_terms = std::max({a * b, b * c, c * a});
      most = std::max({most, std::abs(D.determinant()), a * b * c, cross_terms * cross_terms, wmax * cross_terms * cross_terms});
    }
  }
  return most;
}

// The same bound for the first substep of a world with a pinned particle, before any state exists:
// one substep moves every other particle against the pinned one by up to
// m = h max|v| + h² |g| + the ground's depth into the body (the ground projection's move) + the
// farthest a moving pin's path takes its particle in the substep (a smooth keyframed path starts
// at rest and speeds up within it), which stretches a tet to ‖F‖ up to f = m ‖D_m⁻¹‖∞ and 6V up
// to (l + m)³ (l its longest edge), its cross products' terms to (l + m)² and their squares (with
// w: w |∇C|²) to (l + m)⁴, and the sweeps form them (constraints before collisions); for a
// Neo-Hookean tet also |∇C_H|² up to (2 f² ‖D_m⁻¹‖∞)² (cof F of entries up to 2 f²) and A·D up to
// that times (w_max ‖D_m⁻¹‖∞)² · 16.
// A world of no pinned particle moves whole under gravity and one velocity, and is 0 here.
double first_substep_product(const SoftBodyWorld& w) {
  if (std::find(w.inv_mass.begin(), w.inv_mass.end(), 0.0) == w.inv_mass.end()) return 0;
  const double h = w.physics.dt / w.physics.substeps;
  double v = 0, depth = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    v = std::max(v, w.v[i].norm());
    if (w.physics.ground_height) depth = std::max(depth, *w.physics.ground_height - w.x[i].y());
  }
  double pin_move = 0;
  for (const PinMotion& pm : w.pin_motions)
    for (int i : pm.particles) {
      const Vec3d& x0 = w.x[static_cast<std::size_t>(i)];
      pin_move = std::max(pin_move, (pin_path(pm, x0, h) - x0).norm());
    }
  const double m = h * v + h * h * w.physics.gravity.norm() + depth + pin_move;
  double most = 0;
  for (std::size_t t = 0; t < w.tets.size(); ++t) {
    const auto& q = w.tets[t];
    double l = 0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        l = std::max(l, (w.x[static_cast<std::size_t>(q[static_cast<std::size_t>(a)])] - w.x[static_cast<std::size_t>(q[static_cast<std::size_t>(b)])]).norm());
    const double dm = w.tet_inv_rest[t].cwiseAbs().rowwise().sum().maxCoeff(), f = m * dm;
    double wmax = 0;
    for (int c = 0; c < 4; ++c) wmax = std::max(wmax, w.inv_mass[static_cast<std::size_t>(q[static_cast<std::size_t>(c)])]);
    const double sq = (l + m) * (l + m);
    most = std::max({most, f * f * f, sq * (l + m), sq * sq, wmax * sq * sq});
    if (w.nh_mu[t] > 0) {
      const double g2 = (2 * f * f * dm) * (2 * f * f * dm);
      most = std::max({most, g2, wmax * g2, g2 * wmax * wmax * dm * dm * 16});
    }
  }
  return most;
}

// The mutated-scene properties' check (below): `scene` refused at load (XpbdWorld's property
// checks how) or by the twin at its door, or stepped 3 frames by both, the twin finite unless the
// reference is not or the world left float's range (largest_product, first_substep_product).
void refused_or_stepped_like_the_reference(const std::string& scene) {
  SoftBodyWorld w;
  try {
    w = build_world(parse_scene(scene, "s.json"));
  } catch (const InputError&) {
    RC_SUCCEED("refused at load (XpbdWorld's property checks how)");
  }
  std::unique_ptr<Simulation> o;
  try {
    o = opt::make_optimized_simulation(w);
  } catch (const std::invalid_argument& e) {
    RC_LOG() << "refused by the optimized backend: " << e.what() << "\n";
    RC_CLASSIFY(true, "refused by the optimized backend");
    return;
  }
  w.physics.solver = Physics::Solver::GaussSeidel;  // the reference's sweeps, as the twin's
  ref::ReferenceSimulation r(w);
  double product = first_substep_product(w);
  for (int f = 0; f < 3; ++f) {
    o->step_frame();
    r.step_frame();
    product = std::max(product, largest_product(w, r.state()));
  }
  RC_LOG() << "stepped: optimized finite " << all_finite(o->state()) << ", reference finite " << all_finite(r.state())
           << ", the largest product of the first substep and the reference's states " << product << "\n";
  RC_ASSERT(all_finite(o->state()) || !all_finite(r.state()) || product > double{std::numeric_limits<float>::max()});
  RC_CLASSIFY(true, "stepped");
}

}  // namespace

// Thread count (1, 2 and 3 workers), SDF culling off, the AVX2 sweeps instead of the AVX-512 build,
// every body in lockstep, and the reference's contact search: none may change a bit of the state
// after 12 frames of a random world with ground, SDF objects, friction, body contacts and sleeping.
RC_GTEST_PROP(XpbdProperty, SchedulingChangesNoBit, ()) {
  test::RandomWorld c;
  c.ground = test::coin();
  c.sdf = test::coin();
  c.body_contacts = test::coin();
  c.sleep = test::coin();
  c.spacing = test::pick(3, 11) * 0.1;
  const SoftBodyWorld w = test::random_world(c);
  constexpr int kFrames = 12;
  const SimState base = run_optimized(w, kFrames, 2);
  RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 1)));
  RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 3)));
  opt::OptimizedXpbdOptions o;
  o.cull_sdf = false;
  RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 2, o)));
  o = {};
  o.avx512 = false;
  RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 2, o)));
  if (c.body_contacts) {
    o = {};
    o.lockstep_all = true;
    RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 2, o)));
    o = {};
    o.reference_contact_search = true;
    RC_ASSERT(same_bits(base, run_optimized(w, kFrames, 2, o)));
  }
  RC_CLASSIFY(base.contacts > 0, "contacts");
  RC_CLASSIFY(w.bodies.size() > 1, "several bodies");
}

// Free fall (gravity, no ground, SDF or body contacts), 3 frames: the twin against the reference
// on the colour-ordered world, the bound of XpbdTwin.MatchesTheReferenceInFreeFall with the
// corrections a particle takes per substep counted as iterations × (its edges + its tets, twice
// for a Neo-Hookean body's pair). A case in which the reference inverts a tet is discarded: the
// inversion recovery decides by the sign of V, and float and double may decide it differently.
// So is a Neo-Hookean body past the stable stiffness number (kNeoHookeanStableStiffness, for which
// `softmarch simulate` warns): there the sweeps gain energy and amplify any difference, rounding
// included (the shrunk counterexample below, StiffNeoHookeanPartsFromTheReferenceByMoreThanRounding).
// X is the size of the coordinates relative to the bodies' origins (local_size). Measured over 3000
// cases within the stable range: every difference below half of the bound (one of them above a
// quarter: 0.27); with X the world's coordinates, before the twin held its bodies relative to
// origins, below a quarter of that looser bound.
RC_GTEST_PROP(XpbdProperty, FreeFallMatchesTheReferenceWithinRounding, ()) {
  test::RandomWorld c;
  const SoftBodyWorld w = test::random_world(c);
  RC_PRE(neo_hookean_stiffness(w).number <= kNeoHookeanStableStiffness);
  const double nc = corrections_per_substep(w);
  const double u = std::ldexp(1.0, -24);
  const SoftBodyWorld ordered = opt::colour_ordered(w);
  ref::ReferenceSimulation r(ordered);
  auto o = opt::make_optimized_simulation(w);
  for (int f = 1; f <= 3; ++f) {
    r.step_frame();
    o->step_frame();
    const SimState rs = r.state(), os = o->state();
    if (diagnose(w, rs, f, f * w.physics.dt).inverted_tets > 0) RC_DISCARD("the reference inverted a tet");
    double d = 0;
    for (std::size_t i = 0; i < rs.x.size(); ++i) d = std::max(d, (rs.x[i] - os.x[i]).norm());
    const double X = local_size(w, {&rs});
    const double K = f * w.physics.substeps;
    const double bound = K * (K + 1) / 2 * nc * u * X;
    RC_LOG() << "frame " << f << ": |x_opt - x_ref| " << d << " m, bound " << bound << " m\n";
    RC_ASSERT(d <= bound);
  }
}

// No gravity, ground or SDF, no pins: the constraints' corrections are internal, w_i ∇C_i Δλ with
// Σ ∇C_i = 0, so Σ m v over a body is kept, exactly in exact arithmetic. In float a particle's
// position is rounded, by at most u X, at each of its n_c corrections a substep, at the predict and
// (over h) in v = Δx/h; the error enters the momentum through v and is carried, so over K substeps
// of N particles the drift is at most K · N · m_max · (n_c + 2) u X / h.
RC_GTEST_PROP(XpbdProperty, FreeFlightKeepsMomentum, ()) {
  test::RandomWorld c;
  c.gravity = false;
  c.pins = false;
  SoftBodyWorld w = test::random_world(c);
  const double nc = corrections_per_substep(w);
  w.physics.damping = 0;
  auto o = opt::make_optimized_simulation(w);
  constexpr int kFrames = 5;
  for (int f = 0; f < kFrames; ++f) o->step_frame();
  const SimState s = o->state();
  const double u = std::ldexp(1.0, -24), h = w.physics.dt / w.physics.substeps, K = kFrames * w.physics.substeps;
  for (const SoftBodyRange& b : w.bodies) {
    Vec3d p0 = Vec3d::Zero(), p1 = Vec3d::Zero();
    double m_max = 0, X = 0;
    for (int i = b.vertex_begin; i < b.vertex_end; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double m = 1 / w.inv_mass[k];
      p0 += m * w.v[k];
      p1 += m * s.v[k];
      m_max = std::max(m_max, m);
      X = std::max({X, w.x[k].cwiseAbs().maxCoeff(), s.x[k].cwiseAbs().maxCoeff()});
    }
    const double N = b.vertex_end - b.vertex_begin;
    const double bound = K * N * m_max * (nc + 2) * u * X / h;
    RC_LOG() << "body at vertex " << b.vertex_begin << ": |dP| " << (p1 - p0).norm() << " kg m/s, bound " << bound << "\n";
    RC_ASSERT((p1 - p0).norm() <= bound);
  }
}

// Stressed starts: every body of a random world mirrored through its centre's x plane (every tet
// inverted), flattened onto the plane y = its centre's, or collapsed to its centre (coincident
// particles); a frame 10× too long; compliance 0 or 10³ on every edge. 20 frames with the ground
// and SDF objects under them: every position and velocity finite, in the optimized twin and in
// the reference.
RC_GTEST_PROP(XpbdProperty, StressedStartsStayFinite, ()) {
  test::RandomWorld c;
  c.ground = true;
  c.sdf = test::coin();
  c.body_contacts = test::coin();
  SoftBodyWorld w = test::random_world(c);
  const int start = test::pick(0, 4);  // test::stress_start's
  test::stress_start(w, start);
  if (test::coin()) w.physics.dt *= 10;
  const int compliance = test::pick(0, 3);  // 0 as drawn, 1 all 0, 2 all 10³
  if (compliance > 0)
    std::fill(w.edge_compliance.begin(), w.edge_compliance.end(), compliance == 1 ? 0.0 : 1e3);
  constexpr int kFrames = 20;
  auto o = opt::make_optimized_simulation(w);
  ref::ReferenceSimulation r(w);
  for (int f = 1; f <= kFrames; ++f) {
    o->step_frame();
    r.step_frame();
    RC_ASSERT(all_finite(o->state()));
    RC_ASSERT(all_finite(r.state()));
  }
  RC_CLASSIFY(start == 1, "mirrored");
  RC_CLASSIFY(start == 2, "flattened");
  RC_CLASSIFY(start == 3, "collapsed");
}

// The direct solve (reference only) on the same stressed starts, in worlds of at most 2 bodies of
// at most 2 cubes a side (its sparse factorization per iteration costs), 10 frames: finite. Before
// a substep whose solve reports trouble (direct.cpp, "Trouble") was solved again by the sweeps,
// 14% of 200 cases of up to 4 bodies of 3 cubes went non-finite within 10 frames, each after its
// trouble was reported (the shrunk case: XpbdDirect.PinnedBlockStartedInTheGroundFallsBackToTheSweeps);
// since, those 200 stayed finite (trouble in 66% of them), and 500 of the suite's size too (52%).
RC_GTEST_PROP(XpbdProperty, StressedStartsUnderTheDirectSolveStayFinite, ()) {
  test::RandomWorld c;
  c.max_bodies = 2;
  c.max_cubes = 2;
  c.ground = true;
  c.sdf = test::coin();
  c.body_contacts = test::coin();
  SoftBodyWorld w = test::random_world(c);
  w.physics.solver = Physics::Solver::Direct;
  const int start = test::pick(0, 4);  // test::stress_start's
  test::stress_start(w, start);
  if (test::coin()) w.physics.dt *= 10;
  ref::ReferenceSimulation r(w);
  bool trouble = false;
  for (int f = 1; f <= 10; ++f) {
    r.step_frame();
    const bool finite = all_finite(r.state());
    RC_ASSERT(finite);
    if (!r.trouble().empty()) trouble = true;
    if (!finite) break;
  }
  RC_CLASSIFY(trouble, "trouble reported");
}

// The colouring of random bodies (colouring_summary): every active constraint has a colour, and no
// two constraints of one colour in one body share a particle (what lets a colour be solved 8 lanes
// at a time and split over threads).
RC_GTEST_PROP(XpbdProperty, ColoursShareNoParticle, ()) {
  test::RandomWorld c;
  const SoftBodyWorld w = test::random_world(c);
  const opt::XpbdColouring col = opt::colouring_summary(w);
  for (const SoftBodyRange& b : w.bodies) {
    std::map<std::pair<int, int>, int> owner;  // (colour, particle) → a constraint, edges as 2k, tets as 2k + 1
    for (int e = b.edge_begin; e < b.edge_end; ++e) {
      const int k = col.edge_colour[static_cast<std::size_t>(e)];
      RC_ASSERT((k >= 0) == (w.edge_compliance[static_cast<std::size_t>(e)] >= 0));
      if (k < 0) continue;
      for (int p : w.edges[static_cast<std::size_t>(e)]) RC_ASSERT(owner.emplace(std::make_pair(k, p), 2 * e).second);
    }
    owner.clear();
    for (int t = b.tet_begin; t < b.tet_end; ++t) {
      const auto u = static_cast<std::size_t>(t);
      const int k = col.tet_colour[u];
      RC_ASSERT((k >= 0) == (w.nh_mu[u] > 0 || w.volume_compliance[u] >= 0));
      if (k < 0) continue;
      for (int p : w.tets[u]) RC_ASSERT(owner.emplace(std::make_pair(k, p), 2 * t + 1).second);
    }
  }
}

// The scenes of XpbdWorld.MutatedKeyIsRefusedByNameOrGivesAFiniteWorld (one key of a coarse-bunny
// scene replaced by another type or an extreme value) that load: the optimized backend either
// refuses the world with a reason (std::invalid_argument: a number a float cannot hold, the direct
// solve) or steps it, and where it steps it for 3 frames its state goes non-finite only where the
// reference's, in double, does too — float's range is checked at the door, not met in the sweeps —
// or where the world leaves float's range in its motion: the reference's states (largest_product
// above FLT_MAX: the counterexample PinnedBodyFlungApartLeavesFloatsRange, a pinned vertex and the
// rest at 1e20 m/s) or, with a pinned particle, the first substep's stretch (first_substep_product:
// gravity ±1e20 m/s², dt 1e11 s, the ground 1e20 m above the body, which tear the body from its
// pin within a substep while the body without a pin moves whole).
RC_GTEST_PROP(XpbdProperty, MutatedSceneIsRefusedOrSteppedLikeTheReference, ()) {
  const std::string key = *rc::gen::elementOf(test::xpbd_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_or_stepped_like_the_reference(test::mutated_xpbd_scene(key, value));
}

// The same for the keyframed pin's scene (test::mutated_keyframe_scene): a keyframe far out or
// fast, a far centre, a long substep.
RC_GTEST_PROP(XpbdProperty, MutatedKeyframeSceneIsRefusedOrSteppedLikeTheReference, ()) {
  const std::string key = *rc::gen::elementOf(test::keyframe_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_or_stepped_like_the_reference(test::mutated_keyframe_scene(key, value));
}

// The same for the attached bodies' scene (test::mutated_attach_scene).
RC_GTEST_PROP(XpbdProperty, MutatedAttachSceneIsRefusedOrSteppedLikeTheReference, ()) {
  const std::string key = *rc::gen::elementOf(test::attach_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_or_stepped_like_the_reference(test::mutated_attach_scene(key, value));
}

// Found by MutatedSceneIsRefusedOrSteppedLikeTheReference once the scene pinned a vertex: the
// Neo-Hookean bunny with vertex 0 pinned and every other vertex at 1e20 m/s along x. Unpinned, the
// body flies off whole and the twin keeps it finite (its positions are relative to the body's
// origin); pinned, it is torn apart: after one frame the reference (double, finite) has edges
// 1.7e18 m long and deformation gradients whose ‖F‖² and det F overflow a float, so the twin's
// constraints meet inf and its state goes non-finite. That is reported (diagnose counts every
// particle non-finite; `softmarch simulate` stops with "numerical failure", exit 1), not hidden.
TEST(XpbdProperty, PinnedBodyFlungApartLeavesFloatsRange) {
  SoftBodyWorld w = build_world(parse_scene(test::mutated_xpbd_scene("/bodies/0/velocity/0", "1e20"), "s.json"));
  ASSERT_EQ(w.inv_mass[0], 0.0);
  auto o = opt::make_optimized_simulation(w);
  ref::ReferenceSimulation r(w);
  o->step_frame();
  r.step_frame();
  const double product = largest_product(w, r.state());
  std::printf("after one frame: reference finite %d, its largest product %.3g (FLT_MAX 3.4e38); optimized finite %d\n",
              all_finite(r.state()), product, all_finite(o->state()));
  EXPECT_TRUE(all_finite(r.state()));
  EXPECT_GT(product, double{std::numeric_limits<float>::max()}) << "the state is past float's range";
  if (!all_finite(o->state())) {
    EXPECT_EQ(diagnose(w, o->state(), 1, w.physics.dt).non_finite, static_cast<int>(w.x.size()));
  }
  // Without the pin the same velocities move the body whole, and the twin stays finite.
  SoftBodyWorld whole = w;
  whole.inv_mass[0] = build_world(parse_scene(test::mutated_xpbd_scene("/bodies/0/pin", "[]"), "s.json")).inv_mass[0];
  whole.v[0] = w.v[1];
  whole.pin_motions.clear();  // the scene's pin also moves (test::mutated_xpbd_scene)
  auto o2 = opt::make_optimized_simulation(whole);
  for (int f = 0; f < 3; ++f) o2->step_frame();
  EXPECT_TRUE(all_finite(o2->state()));
}

// Found by MutatedSceneIsRefusedOrSteppedLikeTheReference once the scene's pin moved: the pin turned
// at 0.5 rad/s about a centre 1e11 m away along x (/bodies/0/pin/centre/0 = 1e11), so its vertex
// runs on a circle of radius 1e11 m at 5e10 m/s and tears the Neo-Hookean bunny apart in the first
// substep. The reference (double) stays finite; the twin's state goes non-finite, since its
// hydrostatic gradient cof F D_m⁻ᵀ grows as F² and its square passes FLT_MAX while ‖F‖² and det F
// (the bounds before) do not: the bounds now take the 2×2 solve's terms (largest_product,
// first_substep_product). Reported, not hidden, as in PinnedBodyFlungApartLeavesFloatsRange.
TEST(XpbdProperty, PinTurnedAboutAFarCentreLeavesFloatsRange) {
  SoftBodyWorld w = build_world(parse_scene(test::mutated_xpbd_scene("/bodies/0/pin/centre/0", "100000000000"), "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 1u);
  auto o = opt::make_optimized_simulation(w);
  ref::ReferenceSimulation r(w);
  o->step_frame();
  r.step_frame();
  const double product = std::max(first_substep_product(w), largest_product(w, r.state()));
  std::printf("after one frame: reference finite %d, the first substep's and its state's largest product %.3g (FLT_MAX 3.4e38); "
              "optimized finite %d\n",
              all_finite(r.state()), product, all_finite(o->state()));
  EXPECT_TRUE(all_finite(r.state()));
  EXPECT_GT(product, double{std::numeric_limits<float>::max()});
  if (!all_finite(o->state())) {
    EXPECT_GT(diagnose(w, o->state(), 1, w.physics.dt).non_finite, 0);
  }
}

// Found by MutatedKeyframeSceneIsRefusedOrSteppedLikeTheReference: the smooth keyframed pin of
// test::mutated_keyframe_scene turning about a centre 1e20 m away (/bodies/0/pin/centre/1): its
// vertex starts at rest and is at 2.4e16 m, moving at 1.4e18 m/s, after two frames, tearing the
// bunny. The reference (double) stays finite and the triple products 6V of its tets stay below
// FLT_MAX (6.7e35), but the twin's state goes non-finite: a tet whose x0 is the pin has three
// edges of 2.4e16 m from it, whose cross products' terms square to 1.4e65 in the volume
// constraint's denominator. The bound now takes those terms (largest_product); reported (every
// particle non-finite, `softmarch simulate` exits 1 with "numerical failure"), not hidden.
TEST(XpbdProperty, KeyframedPinFarFromItsCentreLeavesFloatsRange) {
  SoftBodyWorld w = build_world(parse_scene(test::mutated_keyframe_scene("/bodies/0/pin/centre/1", "1e20"), "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 1u);
  ASSERT_TRUE(w.pin_motions[0].smooth);
  auto o = opt::make_optimized_simulation(w);
  ref::ReferenceSimulation r(w);
  double product = first_substep_product(w), six_v = 0;
  for (int f = 0; f < 2; ++f) {
    o->step_frame();
    r.step_frame();
    product = std::max(product, largest_product(w, r.state()));
  }
  for (const auto& q : w.tets) {
    const SimState& s = r.state();
    six_v = std::max(six_v, std::abs(tet_shape_matrix(s.x[static_cast<std::size_t>(q[0])], s.x[static_cast<std::size_t>(q[1])],
                                                      s.x[static_cast<std::size_t>(q[2])], s.x[static_cast<std::size_t>(q[3])])
                                         .determinant()));
  }
  std::printf("after two frames: reference finite %d, its largest 6V %.3g and largest product %.3g (FLT_MAX 3.4e38); optimized finite %d\n",
              all_finite(r.state()), six_v, product, all_finite(o->state()));
  EXPECT_TRUE(all_finite(r.state()));
  EXPECT_LT(six_v, double{std::numeric_limits<float>::max()}) << "the triple products alone do not show it";
  EXPECT_GT(product, double{std::numeric_limits<float>::max()});
  if (!all_finite(o->state())) {
    EXPECT_GT(diagnose(w, o->state(), 2, 2 * w.physics.dt).non_finite, 0);
  }
}

// One particle on an SDF plane tilted by θ (0–60°), μ_s from 0 to 1, μ_d from 0 to μ_s, 1–20
// substeps, 1–3 iterations, 30 frames: the distance slid is the friction law's recurrence (core
// incline_slide_of_sweeps) in the reference to double rounding (1e-12 m per metre slid and per
// substep), and in the twin to float's: each substep rounds the position at about 4 operations
// (predict, contact, friction, the SoA copy), u X each, X the largest coordinate, and an error in
// a position enters the velocity and is carried (as in FreeFallMatchesTheReferenceWithinRounding),
// so K(K+1)/2 · 4 u X. (Measured: relative differences of both signs growing with K, up to 6.5e-5
// of the slide at 9 substeps, against a bound of about 1e-2: the bound is the worst case.)
// A particle held (the law's slide 0) may drift by rounding only: in double by less than 1e-15 m a
// substep (its corrections are of h² g ≤ 2.7 mm), in float by the twin's bound.
RC_GTEST_PROP(XpbdProperty, ParticleOnAnInclineFollowsTheFrictionLaw, ()) {
  const double deg = M_PI / 180;
  const double theta = test::pick(0, 61) * deg;
  const double mu_s = test::pick(0, 11) * 0.1;
  const double mu_d = mu_s * test::pick(0, 11) * 0.1;
  SoftBodyWorld w = test::particle_on_incline_world(theta, mu_s, mu_d);
  w.physics.substeps = test::pick(1, 21);
  w.physics.iterations = test::pick(1, 4);
  constexpr int kFrames = 30;
  ref::ReferenceSimulation r(w);
  auto o = opt::make_optimized_simulation(w);
  for (int f = 0; f < kFrames; ++f) {
    r.step_frame();
    o->step_frame();
  }
  const double h = w.physics.dt / w.physics.substeps;
  const int K = kFrames * w.physics.substeps;
  const Vec3d down(-std::cos(theta), -std::sin(theta), 0);
  const double law = incline_slide_of_sweeps(theta, mu_s, mu_d, h, K);
  const double by_ref = r.state().x[0].dot(down), by_opt = o->state().x[0].dot(down);
  const double X = std::max(1.0, o->state().x[0].cwiseAbs().maxCoeff());
  RC_LOG() << "tan θ " << std::tan(theta) << ", μ_s " << mu_s << ", μ_d " << mu_d << ": law " << law << " m, reference "
           << by_ref << ", optimized " << by_opt << "\n";
  RC_ASSERT(std::abs(by_ref - law) <= 1e-12 * K * std::max(1.0, law));
  if (law == 0) RC_ASSERT(r.state().x[0].norm() <= 1e-15 * K);
  const double float_bound = K * (K + 1) / 2.0 * 4 * std::ldexp(1.0, -24) * X;
  // At the static angle itself (tan θ = μ_s to float's rounding of the plane's normal, a few u)
  // the static test is a tie that float and double may decide apart: the shrunk case
  // StaticAngleTieIsDecidedByRounding. There only the reference is held to the law.
  const bool tie = std::abs(std::tan(theta) - mu_s) <= 1e-6 * std::max(1.0, mu_s);
  RC_CLASSIFY(tie, "at the static angle");
  if (tie) return;
  RC_ASSERT(std::abs(by_opt - law) <= float_bound);
  if (law == 0) {  // held: it may drift by rounding only, along the plane or off it
    RC_ASSERT(o->state().x[0].norm() <= float_bound);
  }
  RC_CLASSIFY(law == 0, "held");
}

// colour_ordered (the world the twin tests give the reference) only reorders: each body's edges and
// tets, with every per-constraint value, are a permutation of the world's within the body's range,
// and the particles are untouched.
RC_GTEST_PROP(XpbdProperty, ColourOrderedWorldIsAPermutation, ()) {
  test::RandomWorld c;
  const SoftBodyWorld w = test::random_world(c);
  const SoftBodyWorld o = opt::colour_ordered(w);
  RC_ASSERT(o.x == w.x && o.v == w.v && o.inv_mass == w.inv_mass);
  using Edge = std::tuple<std::array<int, 2>, double, double>;
  using Tet = std::tuple<std::array<int, 4>, double, double, double, double, std::array<double, 9>>;
  auto tet = [](const SoftBodyWorld& x, std::size_t t) {
    std::array<double, 9> m{};
    for (int k = 0; k < 9; ++k) m[static_cast<std::size_t>(k)] = x.tet_inv_rest[t](k / 3, k % 3);
    return Tet{x.tets[t], x.tet_rest_volume[t], x.volume_compliance[t], x.nh_mu[t], x.nh_lambda[t], m};
  };
  for (const SoftBodyRange& b : w.bodies) {
    std::vector<Edge> e0, e1;
    for (int e = b.edge_begin; e < b.edge_end; ++e) {
      const auto u = static_cast<std::size_t>(e);
      e0.emplace_back(w.edges[u], w.edge_rest[u], w.edge_compliance[u]);
      e1.emplace_back(o.edges[u], o.edge_rest[u], o.edge_compliance[u]);
    }
    std::vector<Tet> t0, t1;
    for (int t = b.tet_begin; t < b.tet_end; ++t) {
      t0.push_back(tet(w, static_cast<std::size_t>(t)));
      t1.push_back(tet(o, static_cast<std::size_t>(t)));
    }
    std::sort(e0.begin(), e0.end());
    std::sort(e1.begin(), e1.end());
    std::sort(t0.begin(), t0.end());
    std::sort(t1.begin(), t1.end());
    RC_ASSERT(e0 == e1);
    RC_ASSERT(t0 == t1);
  }
}

namespace {

// The difference between the twin and the reference on the colour-ordered world after one frame,
// over the rounding bound of FreeFallMatchesTheReferenceWithinRounding.
double free_fall_difference_over_bound(const SoftBodyWorld& w) {
  const double nc = corrections_per_substep(w);
  ref::ReferenceSimulation r(opt::colour_ordered(w));
  auto o = opt::make_optimized_simulation(w);
  r.step_frame();
  o->step_frame();
  const SimState rs = r.state(), os = o->state();
  double d = 0;
  for (std::size_t i = 0; i < rs.x.size(); ++i) d = std::max(d, (rs.x[i] - os.x[i]).norm());
  const double X = local_size(w, {&rs});
  const double K = w.physics.substeps;
  return d / (K * (K + 1) / 2 * nc * std::ldexp(1.0, -24) * X);
}

}  // namespace

// The first shrunk counterexample of FreeFallMatchesTheReferenceWithinRounding, before its
// precondition: one cube of 5 cm (6 tets), density 100, Neo-Hookean E = 10⁴ Pa, ν = 0.45, one
// substep of 1/60 s, thrown at 2 m/s with its vertices' velocities perturbed by up to 0.2 m/s (the
// draws of its seed, written out). Its stiffness number is 12, past the stable range (simulate
// warns), and after one frame the twin stands 1.4 times the rounding bound from the reference (X
// the size of its coordinates relative to its origin; 1.7 times the bound at the world's
// coordinates before the twin held them so). At the substeps the warning advises (7) it is back
// within the bound.
TEST(XpbdProperty, StiffNeoHookeanPartsFromTheReferenceByMoreThanRounding) {
  const Vec3d perturbation[8] = {
                                 {0.88933783748064799, -0.71329342872741641, 0.2798420343178476},
                                 {-0.62733531079042915, -0.052799154345569255, -0.78818478690374261},
                                 {-0.96242040389440109, 0.13686789675455091, -0.087699327740390687},
                                 {-0.22702204360769407, -0.55535722867953785, -0.70065027213765518},
                                 {-0.12593609438600784, -0.28098419567106758, 0.36364059611344635},
                                 {0.30628006470704761, 0.93961813722747634, -0.80143929659499269},
                                 {-0.36914330034019138, -0.7421474031367562, -0.57923487659035733},
                                 {0.26854810651326622, -0.92314914866807085, -0.34990554472258739}};
  auto world = [&](int substeps) {
    SoftBodyWorld w;
    w.physics.substeps = substeps;
    w.physics.damping = 5;
    Body b;
    b.mesh = "cube";
    b.translate = Vec3d(0, 0.4, 0);
    b.rotate_deg = Vec3d(5, 0, 0);
    b.velocity = Vec3d(-1.9, -2, -2);
    b.density = 100;
    b.edge_compliance = 1e-6;
    b.volume_compliance = 1e-8;
    b.young_modulus = 1e4;
    b.poisson_ratio = 0.45;
    add_body(w, grid_tet_mesh(1, 1, 1, 0.05), b, "/bodies/0");
    for (std::size_t i = 0; i < w.v.size(); ++i) w.v[i] += 0.2 * perturbation[i];
    return w;
  };
  const SoftBodyWorld stiff = world(1);
  const double s = neo_hookean_stiffness(stiff).number;
  const double ratio = free_fall_difference_over_bound(stiff);
  const int advised = static_cast<int>(std::ceil(std::sqrt(s / kNeoHookeanStableStiffness)));
  const SoftBodyWorld advised_world = world(advised);
  const double advised_ratio = free_fall_difference_over_bound(advised_world);
  std::printf("stiffness number %.3g at 1 substep: difference %.3g of the bound; at %d substeps (s %.3g): %.3g of it\n", s, ratio,
              advised, neo_hookean_stiffness(advised_world).number, advised_ratio);
  EXPECT_GT(s, kNeoHookeanStableStiffness);
  EXPECT_GT(ratio, 1.0);
  EXPECT_LE(neo_hookean_stiffness(advised_world).number, kNeoHookeanStableStiffness);
  EXPECT_LE(advised_ratio, 1.0);
}

namespace {

// The shrunk counterexample of SchedulingChangesNoBit that found the escape from the grown boxes,
// written out: four blocks 0.4 m apart along x (rotated, so the second and third start inside each
// other), thrown at about 2 m/s, body contacts with edge contacts, sleeping on, an SDF box, capsule
// and tilted plane; 3 substeps, damping 0.5/s. `perturb`: each particle's velocity perturbed by a
// fixed pattern of up to 0.2 m/s and one particle in 20 pinned, as the generator does.
SoftBodyWorld escape_world(bool perturb) {
  SoftBodyWorld w;
  w.physics.substeps = 3;
  w.physics.damping = 0.5;
  w.physics.body_contacts = true;
  w.physics.sleep_speed = 0.05;
  w.physics.sleep_frames = 3;
  struct Block {
    int nx, ny, nz;
    double cell;
    Vec3d rotate, velocity;
    double density, edge, volume;
    bool nh, friction;
  };
  const Block blocks[4] = {{1, 1, 1, 0.05, {0, 0, 0}, {-2, -2, -2}, 100, 1e-3, -1, false, false},
                           {2, 1, 1, 0.14, {41, 0, 0}, {-1.3, -1.1, -1.4}, 5000, 0, -1, false, false},
                           {3, 3, 1, 0.13, {261, 38, 265}, {-1.2, -0.8, -0.3}, 1000, 0, 1e-8, true, true},
                           {2, 2, 2, 0.10, {0, 18, 129}, {-2, -2, -2}, 1000, 1e-6, 1e-5, false, false}};
  for (int k = 0; k < 4; ++k) {
    const Block& c = blocks[k];
    Body b;
    b.mesh = "block " + std::to_string(k);
    b.translate = Vec3d(0.4 * k, 0.15 + 0.05 * k, 0);
    b.rotate_deg = c.rotate;
    b.velocity = c.velocity;
    b.density = c.density;
    b.edge_compliance = c.edge;
    b.volume_compliance = c.volume;
    if (c.nh) {
      b.young_modulus = 1e4;
      b.poisson_ratio = 0.0;
    }
    if (c.friction) {
      b.static_friction = 0.5;
      b.dynamic_friction = 0.3;
    }
    add_body(w, grid_tet_mesh(c.nx, c.ny, c.nz, c.cell), b, "/bodies/" + std::to_string(k));
  }
  if (perturb)
    for (std::size_t i = 0; i < w.x.size(); ++i) {
      if (i % 20 == 7) {
        w.inv_mass[i] = 0;
        w.v[i] = Vec3d::Zero();
      } else {
        const double t = static_cast<double>(i);
        w.v[i] += 0.2 * Vec3d(std::sin(t), std::cos(2 * t), std::sin(3 * t + 1));
      }
    }
  SdfNode root;
  root.kind = SdfKind::Union;
  SdfNode box;
  box.kind = SdfKind::Box;
  box.half_extents = Vec3d(0.4, 0.05, 0.4);
  box.transform.translate = Vec3d(0, 0.05, 0);
  box.transform.rotate_deg = Vec3d(0, 0, -20);
  root.children.push_back(box);
  SdfNode capsule;
  capsule.kind = SdfKind::Capsule;
  capsule.a = Vec3d(-1, 0.1, 0.2);
  capsule.b = Vec3d(3, 0.0, -0.2);
  capsule.radius = 0.08;
  root.children.push_back(capsule);
  SdfNode plane;
  plane.kind = SdfKind::Plane;
  plane.normal = Vec3d(std::sin(-M_PI / 6), std::cos(-M_PI / 6), 0);
  plane.offset = -0.3;
  root.children.push_back(plane);
  w.sdf = root;
  return w;
}

}  // namespace

// Islands and lone bodies step apart only while no body leaves the box it was given for the frame
// (its fastest speed × dt + |g| dt² + 1 cm). In escape_world the second and third blocks start
// inside each other and the pass pushes them apart at up to 70 m/s in the first frame, out of their
// boxes and into the reach of bodies of other islands, which the islands' passes never paired: the
// state parted from the lockstep's by 1.5 and 2.9 mm in frame 1 (before the check). The frame is
// now stepped again in lockstep when that happens (OptimizedSimulation::note_escape), so the bits
// are the lockstep's, for 1 and 2 threads.
TEST(XpbdProperty, BodyPushedOutOfItsGrownBoxStepsInLockstep) {
  for (const bool perturb : {false, true}) {
    const SoftBodyWorld w = escape_world(perturb);
    opt::OptimizedXpbdOptions lockstep;
    lockstep.lockstep_all = true;
    const SimState all = run_optimized(w, 12, 2, lockstep);
    EXPECT_TRUE(same_bits(all, run_optimized(w, 12, 2))) << (perturb ? "perturbed" : "as thrown");
    EXPECT_TRUE(same_bits(all, run_optimized(w, 12, 1))) << (perturb ? "perturbed" : "as thrown");
    EXPECT_TRUE(all_finite(all));
  }
}

// Found by MutatedSceneIsRefusedOrSteppedLikeTheReference: Young's modulus 1e-30 Pa loads (a
// positive number) and the reference steps it, but its compliance over h² (1e38) overflows a float
// and the twin's state went NaN in the first frame. The twin now refuses, at creation, any number
// a float cannot hold, naming it (optimized/cpu/xpbd.cpp, check_float_range); these are the
// mutations that reach it.
TEST(XpbdProperty, FloatRangeIsCheckedAtTheDoor) {
  for (const auto& [key, value, what] :
       {std::tuple<std::string, std::string, std::string>{"/bodies/0/young_modulus", "1e-30", "deviatoric compliance"},
        {"/bodies/0/density", "1e308", "inverse mass"},
        {"/bodies/0/velocity/0", "1e308", "velocity"},
        {"/physics/gravity/1", "-1e308", "gravity"},
        {"/physics/dt", "1e-30", "substep"}}) {
    const SoftBodyWorld w = build_world(parse_scene(test::mutated_xpbd_scene(key, value), "s.json"));
    try {
      opt::make_optimized_simulation(w);
      ADD_FAILURE() << key << " = " << value << " was taken";
    } catch (const std::invalid_argument& e) {
      std::printf("%s = %s: %s\n", key.c_str(), value.c_str(), e.what());
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
  // A keyframe the double world takes (1e39 m in a second) but the float twin's positions cannot.
  const SoftBodyWorld w = build_world(parse_scene(test::mutated_keyframe_scene("/bodies/0/pin/keyframes/1/translate/0", "1e39"), "s.json"));
  try {
    opt::make_optimized_simulation(w);
    ADD_FAILURE() << "a keyframe at 1e39 m was taken";
  } catch (const std::invalid_argument& e) {
    std::printf("keyframe at 1e39 m: %s\n", e.what());
    EXPECT_NE(std::string(e.what()).find("the centre + translation of keyframe 1 of pin motion 0 is 1e+39"), std::string::npos) << e.what();
  }
}

// The shrunk counterexample of ParticleOnAnInclineFollowsTheFrictionLaw before its tie clause:
// θ = 45°, μ_s = 1, μ_d = 0. In double tan 45° is 0.9999999999999999 < μ_s, and the reference holds
// the particle, as the law says; in float the plane's normal rounds so that the particle's
// tangential motion exceeds μ_s times its depth, it slips, and with μ_d = 0 it slides freely
// (measured: 0.749 m in 0.5 s at 10 substeps). At the static angle the test is a tie, and float and double may decide it
// apart; the reference's holding is what is asserted, the twin's outcome printed.
TEST(XpbdProperty, StaticAngleTieIsDecidedByRounding) {
  const SoftBodyWorld w = test::particle_on_incline_world(M_PI / 4, 1.0, 0.0);
  ref::ReferenceSimulation r(w);
  auto o = opt::make_optimized_simulation(w);
  for (int f = 0; f < 30; ++f) {
    r.step_frame();
    o->step_frame();
  }
  EXPECT_EQ(incline_slide_of_sweeps(M_PI / 4, 1.0, 0.0, w.physics.dt / w.physics.substeps, 30 * w.physics.substeps), 0.0);
  EXPECT_LE(r.state().x[0].norm(), 1e-15 * 30 * w.physics.substeps);
  std::printf("tan 45 deg = %.17g: the reference moved %.3g m, the float twin %.3g m\n", std::tan(M_PI / 4), r.state().x[0].norm(),
              o->state().x[0].norm());
}


}  // namespace softmarch
