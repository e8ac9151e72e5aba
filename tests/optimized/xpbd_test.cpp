// The optimized XPBD twin: against the reference on the same (colour-ordered) world, bitwise the
// same for any thread count, and the reference's closed forms within float's tolerance.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>

#include "conformance/conformance.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "optimized/cpu/xpbd.h"
#include "reference/sdf/sdf.h"
#include "reference/xpbd/xpbd.h"
#include "reference/xpbd_stress.h"
#include "test_util.h"

using namespace softmarch;

namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";

// sdf: 0 none, 1 a sphere under the first bunny, 2 a flat box platform (an SDF box) under all.
SoftBodyWorld bunnies(int n, bool nh, int sdf, double mu) {
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  const TetMesh mesh = io::read_tetgen(kBunny);
  for (int i = 0; i < n; ++i) {
    Body b;
    b.mesh = kBunny;
    b.translate = Vec3d(1.2 * i, 0.6 + 0.2 * i, 0);  // 1.02 m wide: apart
    b.edge_compliance = 1e-6;
    b.volume_compliance = 0;
    b.static_friction = mu;
    b.dynamic_friction = 0.5 * mu;
    if (nh) {
      b.young_modulus = 1e5;
      b.poisson_ratio = 0.3;
    }
    add_body(w, mesh, b, "/bodies/" + std::to_string(i));
  }
  if (sdf == 1) {
    SdfNode s;
    s.kind = SdfKind::Sphere;
    s.radius = 0.3;
    s.transform.translate = Vec3d(0.2, -0.1, 0);  // reached after a few frames of fall
    w.sdf = s;
  } else if (sdf == 2) {
    SdfNode s;
    s.kind = SdfKind::Box;
    s.half_extents = Vec3d(2, 0.025, 1);
    s.transform.translate = Vec3d(0.5, 0.025, 0);  // y in [0, 0.05]; the bunnies start 5 cm above
    w.sdf = s;
  }
  return w;
}

double max_difference(const SimState& a, const SimState& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i) d = std::max(d, (a.x[i] - b.x[i]).norm());
  return d;
}

}  // namespace


namespace {

// The largest number of constraints touching one particle (edges + tets): how many rounded
// corrections a particle takes per sweep.
int max_valence(const SoftBodyWorld& w) {
  std::vector<int> n(w.x.size(), 0);
  for (const auto& e : w.edges)
    for (int i : e) ++n[static_cast<std::size_t>(i)];
  for (const auto& t : w.tets)
    for (int i : t) ++n[static_cast<std::size_t>(i)];
  return *std::max_element(n.begin(), n.end());
}

double max_coordinate(const SimState& s) {
  double m = 0;
  for (const auto& x : s.x) m = std::max(m, x.cwiseAbs().maxCoeff());
  return m;
}

bool bitwise_equal(const SimState& a, const SimState& b) {
  if (a.x.size() != b.x.size()) return false;
  for (std::size_t i = 0; i < a.x.size(); ++i)
    if (std::memcmp(a.x[i].data(), b.x[i].data(), sizeof(double) * 3) != 0 ||
        std::memcmp(a.v[i].data(), b.v[i].data(), sizeof(double) * 3) != 0) {
      std::printf("first difference at particle %zu: |dx| %.3g\n", i, (a.x[i] - b.x[i]).norm());
      return false;
    }
  if (a.contacts != b.contacts) std::printf("contacts %d vs %d\n", a.contacts, b.contacts);
  return a.contacts == b.contacts;
}

// The optimized backend's state after `frames` frames of w on 1, 2 and 8 threads, in that order,
// each checked to be the same bits as the first.
std::vector<SimState> same_bits_on_1_2_and_8_threads(const SoftBodyWorld& w, int frames) {
  std::vector<SimState> results;
  for (int threads : {1, 2, 8}) {
    tbb::task_arena arena(threads);
    auto sim = opt::make_optimized_simulation(w);
    arena.execute([&] {
      for (int f = 0; f < frames; ++f) sim->step_frame();
    });
    results.push_back(sim->state());
    EXPECT_TRUE(bitwise_equal(results[0], results.back())) << "1 vs " << threads << " threads";
  }
  return results;
}

}  // namespace

// Before any contact the two solve the same equations in the same order (the reference on the
// colour-ordered world), so they differ by float rounding only. Each substep a particle takes at
// most n_c corrections (its valence), each rounded by at most u = 2⁻²⁴ times the coordinates'
// size X; an error in a position also enters the velocity (v = Δx/h) and is carried forward, so
// after K substeps |Δx| ≤ K(K+1)/2 · n_c · u · X (first order, no amplification: XPBD's implicit
// update does not amplify). Measured: 1.6e-5 m (edges + volume) and 8.1e-5 m (Neo-Hookean) after 5
// frames, against a bound of 1.3e-2 m... too loose to be useful alone, so the test also asks that
// the difference stays 100x below the reordering effect's scale of the same run after contact.
TEST(XpbdTwin, MatchesTheReferenceInFreeFall) {
  for (const bool nh : {false, true}) {
    SoftBodyWorld w = bunnies(2, nh, 0, 0.5);
    w.physics.ground_height.reset();
    ref::ReferenceSimulation ref_sim(opt::colour_ordered(w));
    auto opt_sim = opt::make_optimized_simulation(w);
    const double u = std::ldexp(1.0, -24), nc = max_valence(w);
    for (int f = 1; f <= 5; ++f) {
      ref_sim.step_frame();
      opt_sim->step_frame();
      const double K = f * w.physics.substeps;
      const double bound = K * (K + 1) / 2 * nc * u * max_coordinate(ref_sim.state());
      EXPECT_LE(max_difference(opt_sim->state(), ref_sim.state()), bound) << (nh ? "Neo-Hookean" : "edges+volume") << " frame " << f;
    }
    // The measured difference is far below that bound: 1e-4 m is 1/100 of it after 5 frames.
    EXPECT_LE(max_difference(opt_sim->state(), ref_sim.state()), 2e-4) << (nh ? "Neo-Hookean" : "edges+volume");
  }
}

// Over a long run contacts and friction decide by thresholds, so single trajectories part ways
// (as the reference's own do under a reordering); what must agree is the outcome: after 5 s with
// damping, the bodies at rest (on the ground, or on an SDF platform) at the same height (potential energy within 0.5%: 2 mm of the
// centre of mass's 0.3 m), the same total volume (within 0.1%, the solver's own volume error at
// these settings), both at rest.
TEST(XpbdTwin, LongRunStatisticsMatchTheReference) {
  for (int mode = 0; mode < 3; ++mode) {
    SoftBodyWorld w = bunnies(2, mode == 1, mode == 2 ? 2 : 0, 0.5);
    w.physics.damping = 2;
    ref::ReferenceSimulation r(w);
    auto o = opt::make_optimized_simulation(w);
    for (int f = 0; f < 300; ++f) {
      r.step_frame();
      o->step_frame();
    }
    const FrameDiagnostics dr = diagnose(w, r.state(), 300, 5), dopt = diagnose(w, o->state(), 300, 5);
    std::printf("mode %d: PE %.6g %.6g vol %.6g %.6g KE %.3g %.3g\n", mode, dr.potential_energy, dopt.potential_energy,
                dr.volume_ratio, dopt.volume_ratio, dr.kinetic_energy, dopt.kinetic_energy);
    EXPECT_NEAR(dopt.potential_energy / dr.potential_energy, 1.0, 5e-3) << "mode " << mode;
    EXPECT_NEAR(dopt.volume_ratio, dr.volume_ratio, 1e-3) << "mode " << mode;
    EXPECT_EQ(dopt.non_finite, 0);
    EXPECT_EQ(dopt.inverted_tets, dr.inverted_tets) << "mode " << mode;
    EXPECT_LT(dopt.kinetic_energy, 0.5) << "mode " << mode << " (reference " << dr.kinetic_energy << " J)";
  }
}

// Jolt's test: the same scene stepped with 1, 2 and 8 worker threads gives identical state. The
// scene has several bunnies (bodies in parallel) and a box of 36864 tets whose edge colours hold
// more than 2048 constraints each (colours split over threads). The box and the first bunny start
// mirrored (every tet inverted), so the inversion recovery's flags, written by the tet colours in
// parallel, and its softened edges are in the comparison too.
TEST(XpbdTwin, BitwiseSameForAnyThreadCount) {
  SoftBodyWorld w = bunnies(3, false, 1, 0.5);
  Body box;
  box.mesh = "box";
  box.translate = Vec3d(-2, 0.35, -1);  // 5 cm above the ground
  box.edge_compliance = 1e-5;
  box.volume_compliance = 1e-9;
  add_body(w, test::box_tets(32, 6, 32, 0.05), box, "/bodies/3");
  Body soft = box;
  soft.translate = Vec3d(3, 1, 0);
  soft.young_modulus = 1e5;
  soft.poisson_ratio = 0.3;
  add_body(w, test::box_tets(4, 4, 4, 0.1), soft, "/bodies/4");
  for (int b : {0, 3}) {
    const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(b)];
    double cx = 0;
    for (int i = r.vertex_begin; i < r.vertex_end; ++i) cx += w.x[static_cast<std::size_t>(i)].x() / (r.vertex_end - r.vertex_begin);
    for (int i = r.vertex_begin; i < r.vertex_end; ++i) w.x[static_cast<std::size_t>(i)].x() = 2 * cx - w.x[static_cast<std::size_t>(i)].x();
  }
  EXPECT_GT(diagnose(w, SimState{w.x, w.v, 0}, 0, 0).inverted_tets, 36864);
  const std::vector<SimState> results = same_bits_on_1_2_and_8_threads(w, 16);
  EXPECT_GT(results[0].contacts, 0);
  std::printf("inverted tets after 16 frames: %d\n", diagnose(w, results[0], 16, 16 * w.physics.dt).inverted_tets);
}

// Without body contacts a body's steps read and write only its own particles, so in a world of
// many it steps to the bits it steps to alone. The backend keeps each body's particles in slots of
// its own, with room between bodies (kSlotGap, kQGap, at most the body's own size): here bodies of
// 4, 27, 349 and 125 particles, two of them smaller than the room, one with a moving pin, and a
// particle in no body after them, on 2 threads. A slot mapped to the wrong particle, or a body reading another's room, shows as
// a difference from the body alone (or as a world order different from the scene's).
TEST(XpbdTwin, EachBodyOfAWorldStepsToTheBitsItStepsToAlone) {
  const SoftBodyWorld w1 = bunnies(1, false, 1, 0.5);
  std::vector<SoftBodyWorld> alone;
  std::vector<std::pair<TetMesh, Body>> parts;
  Body tet;
  tet.mesh = "tet";
  tet.translate = Vec3d(-1.5, 0.4, 0);
  tet.edge_compliance = 1e-6;
  tet.volume_compliance = 0;
  TetMesh one;
  one.vertices = {Vec3d(0, 0, 0), Vec3d(0.1, 0, 0), Vec3d(0, 0.1, 0), Vec3d(0, 0, 0.1)};
  one.tets = {{0, 1, 2, 3}};
  parts.emplace_back(one, tet);
  Body cube = tet;
  cube.mesh = "cube";
  cube.translate = Vec3d(-0.8, 0.5, 0.3);
  parts.emplace_back(test::box_tets(2, 2, 2, 0.1), cube);
  Body bunny = tet;
  bunny.mesh = kBunny;
  bunny.translate = Vec3d(0, 0.6, 0);
  bunny.static_friction = 0.5;
  bunny.dynamic_friction = 0.25;
  parts.emplace_back(io::read_tetgen(kBunny), bunny);
  Body soft = cube;
  soft.translate = Vec3d(1.5, 0.3, 0);
  soft.young_modulus = 1e5;
  soft.poisson_ratio = 0.3;
  parts.emplace_back(test::box_tets(4, 4, 4, 0.05), soft);
  SoftBodyWorld all;
  all.physics = w1.physics;
  all.sdf = w1.sdf;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    add_body(all, parts[k].first, parts[k].second, "/bodies/" + std::to_string(k));
    SoftBodyWorld w;
    w.physics = w1.physics;
    w.sdf = w1.sdf;
    add_body(w, parts[k].first, parts[k].second, "/bodies/0");
    alone.push_back(w);
  }
  // The cube's first vertex on a pin that moves along x at 0.1 m/s.
  auto drive = [](SoftBodyWorld& w, int particle) {
    PinMotion m;
    m.particles = {particle};
    m.velocity = Vec3d(0.1, 0, 0);
    w.pin_motions.push_back(m);
    w.inv_mass[static_cast<std::size_t>(particle)] = 0;
  };
  drive(all, all.bodies[1].vertex_begin);
  drive(alone[1], 0);
  ASSERT_EQ(all.bodies[0].vertex_end - all.bodies[0].vertex_begin, 4);
  ASSERT_EQ(all.bodies[1].vertex_end - all.bodies[1].vertex_begin, 27);
  ASSERT_EQ(all.bodies[2].vertex_end - all.bodies[2].vertex_begin, 349);
  ASSERT_EQ(all.bodies[3].vertex_end - all.bodies[3].vertex_begin, 125);
  // And a particle in no body, after them: never stepped, it stays where it is.
  const Vec3d loose(0.25, 2.5, -0.75);
  all.x.push_back(loose);
  all.v.push_back(Vec3d(1, 0, 0));
  all.inv_mass.push_back(1);
  constexpr int kFrames = 40;
  tbb::task_arena arena(2);
  auto sim = opt::make_optimized_simulation(all);
  arena.execute([&] {
    for (int f = 0; f < kFrames; ++f) sim->step_frame();
  });
  const SimState s = sim->state();
  int contacts = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    auto one_sim = opt::make_optimized_simulation(alone[k]);
    for (int f = 0; f < kFrames; ++f) one_sim->step_frame();
    SimState part = one_sim->state();
    contacts += part.contacts;
    const SoftBodyRange& r = all.bodies[k];
    SimState mine;
    mine.x.assign(s.x.begin() + r.vertex_begin, s.x.begin() + r.vertex_end);
    mine.v.assign(s.v.begin() + r.vertex_begin, s.v.begin() + r.vertex_end);
    mine.contacts = part.contacts;
    EXPECT_TRUE(bitwise_equal(part, mine)) << "body " << k;
    EXPECT_GT(max_difference(SimState{alone[k].x, alone[k].v, 0}, part), 0.05) << "body " << k << " moved";
  }
  EXPECT_EQ(s.contacts, contacts);
  EXPECT_GT(contacts, 0);
  ASSERT_EQ(s.x.size(), all.x.size());
  EXPECT_EQ(s.x.back(), loose);
  EXPECT_EQ(s.v.back(), Vec3d(1, 0, 0));
}

// The reference's closed forms, in float. Chain: α g m N(N+1)/2 plus the one-sweep lag
// g h² N(N−1)/2 (tests/reference/xpbd_test.cpp). In float the step that carries gravity,
// x += h v with h v ≈ h² g = 2.7e-5 m, is rounded at |x| ≤ X = 1 m by up to u X = 6e-8 m, the
// same way every substep: up to u X / (h² g) = 0.22% of gravity, in x and again in v = Δx/h.
// So the steady elongation is within 2 u X / (h² g) of the closed form, relatively (measured 0.16%).
TEST(XpbdTwin, HangingChainClosedFormInFloat) {
  const int n = 10;
  const double m = 0.1, l0 = 0.1, alpha = 1e-3, g = 9.81, h = 1.0 / 600;
  SoftBodyWorld w = test::chain_world(n, m, l0, alpha);
  w.physics.damping = 4;
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 600; ++f) sim->step_frame();
  const double e = -sim->state().x.back().y() - n * l0;
  const double closed = alpha * g * m * n * (n + 1) / 2 + g * h * h * n * (n - 1) / 2;
  EXPECT_NEAR(e, closed, closed * 2 * std::ldexp(1.0, -24) * 1.0 / (h * h * g));
}

// The twin holds each body's positions in float relative to an origin of its own (a multiple of
// 1/1024 m near its box's centre), so its rounding is that of the body's size wherever the body is.
// A world moved by a multiple of 1/1024 m (here 1000.5 m along x and −3000.25 m along z) steps with
// the same float state relative to the origins: the velocities are the same bits and the positions
// differ from the moved ones by the double rounding of origin + position only (|x| ≈ 3000 m:
// 4.5e-13 m each; asserted 1e-9 m). Two bunnies, one falling onto the other (body contacts with
// edge contacts), on the ground, an SDF sphere and an SDF box (a compiled part), 40 frames. The body pass works in double
// relative to the first body's origin, so it too sees the same numbers. Before the origins
// (positions held in float world coordinates) a body's rounding grew with its distance from the
// world's origin: SoftBunnyFarFromTheOriginStepsAsAtTheOrigin.
TEST(XpbdTwin, TranslatedWorldStepsTheSameBits) {
  const Vec3d T(1000.5, 0, -3000.25);
  auto world = [&](const Vec3d& t) {
    SoftBodyWorld w = bunnies(2, false, 1, 0.5);
    w.physics.body_contacts = true;
    const SoftBodyRange second = body_ranges(w)[1];
    for (int i = second.vertex_begin; i < second.vertex_end; ++i) w.x[static_cast<std::size_t>(i)] += Vec3d(-1.2, 0.9, 0.05);
    // The sphere (a closed form) and a box (a compiled program) under the first bunny.
    SdfNode box;
    box.kind = SdfKind::Box;
    box.half_extents = Vec3d(0.15, 0.05, 0.3);
    box.transform.translate = Vec3d(-0.3, 0.05, 0);
    SdfNode both;
    both.kind = SdfKind::Union;
    both.children = {*w.sdf, box};
    for (SdfNode& c : both.children) c.transform.translate += t;
    w.sdf = both;
    for (auto& x : w.x) x += t;
    return w;
  };
  const SoftBodyWorld w0 = world(Vec3d::Zero()), w1 = world(T);
  auto a = opt::make_optimized_simulation(w0), b = opt::make_optimized_simulation(w1);
  int body_contact_frames = 0;
  for (int f = 1; f <= 40; ++f) {
    a->step_frame();
    b->step_frame();
    const SimState sa = a->state(), sb = b->state();
    double dx = 0;
    for (std::size_t i = 0; i < sa.x.size(); ++i) {
      ASSERT_EQ(std::memcmp(sa.v[i].data(), sb.v[i].data(), sizeof(double) * 3), 0) << "particle " << i << ", frame " << f;
      dx = std::max(dx, (sb.x[i] - T - sa.x[i]).norm());
    }
    ASSERT_LE(dx, 1e-9) << "frame " << f;
    ASSERT_EQ(sa.contacts, sb.contacts) << "frame " << f;
    Aabb box[2];
    for (int k = 0; k < 2; ++k) {
      const SoftBodyRange r = body_ranges(w0)[static_cast<std::size_t>(k)];
      for (int i = r.vertex_begin; i < r.vertex_end; ++i) box[k].extend(sa.x[static_cast<std::size_t>(i)]);
    }
    body_contact_frames += !Aabb::intersect(box[0], box[1]).empty();
  }
  std::printf("frames with the bunnies' boxes overlapping: %d of 40\n", body_contact_frames);
  EXPECT_GT(body_contact_frames, 10);
}

// What the origins are for: a soft Neo-Hookean bunny (E 2e4 Pa, ν 0.3) resting on the ground, 3 s
// at 40 substeps, at the world's origin and 100 m and 1000 m from it along x and z. The reference
// (double) gives the same outcome at each: kinetic energy 16.34–16.38 J at the end. The twin,
// before it held positions relative to body origins, rounded them at 100 m to 7.6e-6 m, a velocity
// error of 0.018 m/s in each substep, and ended with 668 J at 100 m and 1475 J (118 tets
// inverted) at 1000 m, against 16.9 J at the origin. Now it ends with 15.8731 J at both (the
// bunny's rest lengths, volumes and rest shapes come from positions placed in double at 1000 m, so
// a few of them round to another float than at the origin, and the bits are not the same as they
// are in TranslatedWorldStepsTheSameBits). Asserted: the two within 1% of each other, and
// within a factor of 2 of the reference's 16.38 J (the colour order's difference).
TEST(XpbdTwin, SoftBunnyFarFromTheOriginStepsAsAtTheOrigin) {
  auto world = [](double d) {
    SoftBodyWorld w;
    w.physics.ground_height = 0;
    w.physics.substeps = 40;
    w.physics.damping = 0.5;
    Body b;
    b.mesh = kBunny;
    b.translate = Vec3d(d, 0.52, d);
    b.density = 1000;
    b.young_modulus = 2e4;
    b.poisson_ratio = 0.3;
    b.static_friction = 0.6;
    b.dynamic_friction = 0.4;
    add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
    return w;
  };
  constexpr int kFrames = 180;
  std::vector<double> ke;
  for (const double d : {0.0, 1000.0}) {
    const SoftBodyWorld w = world(d);
    auto o = opt::make_optimized_simulation(w);
    for (int f = 0; f < kFrames; ++f) o->step_frame();
    ke.push_back(diagnose(w, o->state(), kFrames, kFrames * w.physics.dt).kinetic_energy);
  }
  const SoftBodyWorld w = world(0);
  ref::ReferenceSimulation r(w);
  for (int f = 0; f < kFrames; ++f) r.step_frame();
  const double ke_ref = diagnose(w, r.state(), kFrames, kFrames * w.physics.dt).kinetic_energy;
  std::printf("kinetic energy after 3 s: twin %.6g J at the origin, %.6g J at 1000 m; reference %.6g J\n", ke[0], ke[1], ke_ref);
  EXPECT_NEAR(ke[1], ke[0], 0.01 * ke[0]);
  EXPECT_LE(ke[1], 2 * ke_ref);
  EXPECT_GE(ke[1], 0.5 * ke_ref);
}

// A body that travels far from where it started takes a new origin at a frame's start (when its
// box centre is farther from the origin than its largest half-extent), so its coordinates stay
// the size of the body. A bunny thrown at 300 m/s and spinning at 2 rad/s, no gravity, 1 s: its
// edges and volume at the end as those of the same bunny spinning in place. Without the new
// origins its coordinates would reach 300 m, rounded to 3e-5 m.
TEST(XpbdTwin, FastBodyKeepsItsPrecision) {
  auto world = [](double speed) {
    SoftBodyWorld w;
    w.physics.gravity = Vec3d::Zero();
    Body b;
    b.mesh = kBunny;
    b.edge_compliance = 1e-6;
    b.volume_compliance = 0;
    b.velocity = Vec3d(speed, 0, 0);
    add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
    for (std::size_t i = 0; i < w.x.size(); ++i) w.v[i] += Vec3d(0, 2, 0).cross(w.x[i]);
    return w;
  };
  std::vector<FrameDiagnostics> d;
  for (const double speed : {0.0, 300.0}) {
    const SoftBodyWorld w = world(speed);
    auto o = opt::make_optimized_simulation(w);
    for (int f = 0; f < 60; ++f) o->step_frame();
    d.push_back(diagnose(w, o->state(), 60, 1.0));
  }
  std::printf("after 1 s: edge strain %.3g / %.3g, volume error %.3g / %.3g (in place / at 300 m/s)\n", d[0].max_edge_strain,
              d[1].max_edge_strain, d[0].max_abs_volume_error, d[1].max_abs_volume_error);
  EXPECT_LE(d[1].max_edge_strain, 2 * d[0].max_edge_strain + 1e-6);
  EXPECT_LE(d[1].max_abs_volume_error, 2 * d[0].max_abs_volume_error + 1e-6);
}

// The caveat for worlds whose gravity step is below float's resolution: the chain of
// HangingChainClosedFormInFloat (1 m, pinned at the top) at 10 substeps a frame has 2 u X / (g h²)
// = 0.0022 and no caveat; at 1000 substeps (the conformance case simulate.mass_ratio_chain) 22,
// and the caveat names its body and that factor; without gravity there is nothing to resolve.
TEST(XpbdTwin, FloatCaveatWhereGravitysStepIsBelowRounding) {
  SoftBodyWorld w = test::chain_world(10, 0.1, 0.1, 1e-3);
  EXPECT_TRUE(opt::float_caveats(w).empty());
  w.physics.substeps = 1000;
  const std::vector<std::string> c = opt::float_caveats(w);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NE(c[0].find("/bodies/0: "), std::string::npos) << c[0];
  EXPECT_NE(c[0].find("21.9 times gravity's own effect"), std::string::npos) << c[0];
  w.physics.gravity = Vec3d::Zero();
  EXPECT_TRUE(opt::float_caveats(w).empty());
}

// The volume criterion on the optimized path (the reference's test, same settings).
TEST(XpbdTwin, ZeroVolumeComplianceKeepsVolumeWhileFalling) {
  SoftBodyWorld w = bunnies(1, false, 0, 0);
  for (auto& c : w.edge_compliance) c = 0;
  w.physics.substeps = 40;
  w.physics.iterations = 4;
  for (auto& x : w.x) x.y() += 0.4;  // the reference test's drop: lowest point 0.5 m up
  auto sim = opt::make_optimized_simulation(w);
  double worst = 0;
  for (int f = 1; f <= 120; ++f) {
    sim->step_frame();
    const FrameDiagnostics d = diagnose(w, sim->state(), f, f / 60.0);
    worst = std::max(worst, std::abs(d.volume_ratio - 1));
    EXPECT_EQ(d.inverted_tets, 0) << "frame " << f;
  }
  EXPECT_LE(worst, 1e-3);
}

// Stress, as for the reference: a frame 10x too long stays finite and below the energy gravity
// can supply; no particle ends inside the ground.
TEST(XpbdTwin, TimeStepTenTimesTooLargeStaysFinite) {
  SoftBodyWorld w = bunnies(2, false, 1, 0.5);
  w.physics.dt = 10.0 / 60;
  double M = 0, supply = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    M += 1 / w.inv_mass[i];
    supply += 9.81 * w.x[i].y() / w.inv_mass[i];
  }
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 1; f <= 60; ++f) {
    sim->step_frame();
    const FrameDiagnostics d = diagnose(w, sim->state(), f, f / 6.0);
    ASSERT_EQ(d.non_finite, 0) << "frame " << f;
    EXPECT_LE(d.kinetic_energy, supply) << "frame " << f;
    EXPECT_EQ(d.max_ground_penetration, 0.0) << "frame " << f;
  }
  EXPECT_GT(M, 0);
}

namespace {
// Steps the float twin on w for `frames` frames (stopping at a non-finite particle): the last
// frame's diagnostics and state, and the largest kinetic energy seen in max_kinetic.
std::pair<FrameDiagnostics, SimState> run_float(const SoftBodyWorld& w, int frames, double& max_kinetic) {
  auto sim = opt::make_optimized_simulation(w);
  FrameDiagnostics d;
  for (int f = 1; f <= frames; ++f) {
    sim->step_frame();
    d = diagnose(w, sim->state(), f, f * w.physics.dt);
    if (d.non_finite) break;
    max_kinetic = std::max(max_kinetic, d.kinetic_energy);
  }
  return {d, sim->state()};
}
}  // namespace

// The two recoveries of the reference's stress tests, in float: (1) after the frame 10x too long,
// the normal step in free space (no gravity, no ground, damping 2/s, 10 s) gives back the rest
// shape: no inverted tet, volume within 0.1%, edges within 0.1% (measured 0, 1.0000, 2.0e-6 after
// 41 inverted); (2) the mirrored compliant bunny (edges 1e-5 m/N, volumes 1e-10 m⁵/N) recovers
// with its kinetic energy below the mirror's elastic energy U0 = 7.25e5 J (measured max 5.3e4 J;
// the bounds are derived in tests/reference/xpbd_test.cpp).
TEST(XpbdTwin, StressedBunnyRecoversItsRestShape) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  {
    SoftBodyWorld w;
    w.physics.ground_height = 0;
    w.physics.dt = 10.0 / 60;
    Body b;
    b.mesh = kBunny;
    b.translate = Vec3d(0, 1, 0);
    add_body(w, mesh, b, "/bodies/0");
    double M = 0, supply = 0, max_kinetic = 0;
    for (std::size_t i = 0; i < w.x.size(); ++i) {
      M += 1 / w.inv_mass[i];
      supply += 9.81 * w.x[i].y() / w.inv_mass[i];
    }
    const auto [d, s] = run_float(w, 60, max_kinetic);
    ASSERT_EQ(d.non_finite, 0);
    EXPECT_LE(max_kinetic, supply);
    max_kinetic = 0;
    const auto [e, s2] = run_float(test::normal_step_in_free_space(w, s), 600, max_kinetic);
    ASSERT_EQ(e.non_finite, 0);
    EXPECT_LE(max_kinetic, supply);
    EXPECT_EQ(e.inverted_tets, 0);
    EXPECT_NEAR(e.volume_ratio, 1.0, 1e-3);
    EXPECT_LT(e.max_edge_strain, 1e-3);
    std::printf("dt x10: %d inverted; then free: %d inverted, volume %.5f, edge strain %.3g, max KE %.3g J (bound %.3g)\n",
                d.inverted_tets, e.inverted_tets, e.volume_ratio, e.max_edge_strain, max_kinetic, supply);
    EXPECT_GT(M, 0);
  }
  {
    SoftBodyWorld w;
    w.physics.gravity = Vec3d::Zero();
    w.physics.damping = 2;
    Body b;
    b.mesh = kBunny;
    b.edge_compliance = 1e-5;
    b.volume_compliance = 1e-10;
    add_body(w, mesh, b, "/bodies/0");
    Vec3d c = Vec3d::Zero();
    for (const auto& p : w.x) c += p / static_cast<double>(w.x.size());
    for (auto& p : w.x) p.x() = 2 * c.x() - p.x();
    double U0 = 0, max_kinetic = 0;
    for (double V0 : w.tet_rest_volume) U0 += (2 * V0) * (2 * V0) / (2 * 1e-10);
    const auto [d, s] = run_float(w, 300, max_kinetic);
    ASSERT_EQ(d.non_finite, 0);
    EXPECT_LE(max_kinetic, U0);
    EXPECT_EQ(d.inverted_tets, 0);
    EXPECT_NEAR(d.volume_ratio, 1.0, 1e-3);
    EXPECT_LT(d.max_edge_strain, 0.02);
    std::printf("mirrored, compliant: %d inverted, volume %.5f, edge strain %.3g, max KE %.3g J (U0 %.3g)\n",
                d.inverted_tets, d.volume_ratio, d.max_edge_strain, max_kinetic, U0);
  }
}

// The inversion recovery (reference/xpbd/xpbd.cpp, step 2b) in float, on the two states the
// reference's tests show it is for: (1) the mirrored bunny with both compliances 0 (no gravity,
// damping 2/s, 10 s) and (2) the frame 10x too long from 2 m up, then the normal step in free space
// for 10 s. Both must end at the rest shape: no inverted tet, volume within 0.1%, edges within 0.1%,
// and stay finite on the way. (Before the recovery existed the reference kept 624 and 645 tets
// inverted in these two cases.) Measured: 0 inverted, volume 1.00000, edges 2.3e-6 and 2.5e-6.
TEST(XpbdTwin, InvertedBunnyRecoversInFloat) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  double ymin = std::numeric_limits<double>::infinity();
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  Body b;
  b.mesh = kBunny;
  {
    SoftBodyWorld w;
    add_body(w, mesh, b, "/bodies/0");
    w = test::normal_step_in_free_space(w, SimState{w.x, w.v, 0});
    Vec3d c = Vec3d::Zero();
    for (const auto& p : w.x) c += p / static_cast<double>(w.x.size());
    for (auto& p : w.x) p.x() = 2 * c.x() - p.x();
    double max_kinetic = 0;
    const auto [d, s] = run_float(w, 600, max_kinetic);
    ASSERT_EQ(d.non_finite, 0);
    EXPECT_EQ(d.inverted_tets, 0);
    EXPECT_NEAR(d.volume_ratio, 1.0, 1e-3);
    EXPECT_LT(d.max_edge_strain, 1e-3);
    std::printf("float, mirrored with compliance 0: %d inverted, volume %.5f, edge strain %.3g, max KE %.3g J\n",
                d.inverted_tets, d.volume_ratio, d.max_edge_strain, max_kinetic);
  }
  {
    SoftBodyWorld w;
    w.physics.ground_height = 0;
    w.physics.dt = 10.0 / 60;
    b.translate = Vec3d(0, 2 - ymin, 0);
    add_body(w, mesh, b, "/bodies/0");
    double max_kinetic = 0;
    const auto [d, s] = run_float(w, 60, max_kinetic);
    ASSERT_EQ(d.non_finite, 0);
    EXPECT_EQ(d.max_ground_penetration, 0.0);
    double max_back = 0;
    const auto [e, s2] = run_float(test::normal_step_in_free_space(w, s), 600, max_back);
    ASSERT_EQ(e.non_finite, 0);
    EXPECT_EQ(e.inverted_tets, 0);
    EXPECT_NEAR(e.volume_ratio, 1.0, 1e-3);
    EXPECT_LT(e.max_edge_strain, 1e-3);
    std::printf("float, dt x10 from 2 m: max KE %.3g J, %d inverted; then free: %d inverted, volume %.5f, edge strain "
                "%.3g, max KE %.3g J\n",
                max_kinetic, d.inverted_tets, e.inverted_tets, e.volume_ratio, e.max_edge_strain, max_back);
  }
}

// The reference's BlockOnAnInclineSticksBelowTheStaticAngle in float: a 0.1 m block on the ground,
// gravity tilted to tan θ = 0.4, below μ_s = 0.5 and below 0.444, where the block holds even with
// its uphill corners sliding (xpbd.cpp), 10 substeps × 2 and × 4 iterations: once in contact it
// does not move between 0.33 s and 1 s beyond float rounding — a stuck particle is put back to
// x_prev through x += (F − Δp_t) − F, which lands within about ½ ulp (6e-9 m at |x| ≤ 0.2 m) of it,
// so the mean position can walk by at most that per substep: 400 substeps × 6e-9 m = 2.4e-6 m. And
// its total shift stays below 1e-4 m, as the reference's. At tan θ 0.45, where only uphill corners
// that stay still hold it, the outcome depends on how the sweeps converge: measured in float, it slid
// 0.65 m at 4 and 8 iterations and 0.61 m at 16, and held at 32 (2e-6 m); the reference, in its
// order, holds it from 8. Printed, not asserted.
TEST(XpbdTwin, BlockOnAnInclineSticksInFloat) {
  for (const auto& [tan_theta, iterations] :
       {std::pair{0.4, 2}, std::pair{0.4, 4}, std::pair{0.45, 8}, std::pair{0.45, 32}}) {
    const SoftBodyWorld w = conform::block_on_incline_world(tan_theta, iterations);
    auto sim = opt::make_optimized_simulation(w);
    double early = 0;
    for (int f = 1; f <= 60; ++f) {
      sim->step_frame();
      if (f == 20) early = test::mean_x(sim->state().x) - test::mean_x(w.x);
    }
    const double stuck = test::mean_x(sim->state().x) - test::mean_x(w.x);
    if (tan_theta < 0.444) {
      EXPECT_LT(std::abs(stuck), 1e-4) << "tan " << tan_theta << ", " << iterations << " iterations";
      EXPECT_NEAR(stuck, early, 2.4e-6) << "tan " << tan_theta << ", " << iterations << " iterations";
    }
    std::printf("float block on an incline, tan %.2f, %d iterations: stuck at %.3g m, moved %.3g m after 0.33 s\n",
                tan_theta, iterations, stuck, stuck - early);
  }
}

// The reference's BlockOnAnInclineFrictionDoesNotGrowWithIterations in float: above the static
// angle the slide must not depend on the iterations, within the same bracket (the float rounding of
// the slide, ~1e-7 m a substep at most, is far inside it).
TEST(XpbdTwin, BlockOnAnInclineFrictionDoesNotGrowWithIterationsInFloat) {
  test::expect_slide_inside_the_sweeps_bracket(
      [](double tan_theta, int iterations) {
        const SoftBodyWorld w = conform::block_on_incline_world(tan_theta, iterations);
        auto sim = opt::make_optimized_simulation(w);
        for (int f = 0; f < 30; ++f) sim->step_frame();
        return test::mean_x(sim->state().x) - test::mean_x(w.x);
      },
      "float block on an incline");
}

// The reference's XpbdBodies.BlockOnASlabSticksFromFourIterations in float: the block on the pinned
// slab at tan θ 0.4 sticks from 4 iterations (once in contact it moves between 0.33 s and 1 s by
// no more than float's walk of ½ ulp a substep, 6e-9 m at |x| ≤ 0.5 m, over its 40 × substeps
// substeps; measured at 16 iterations it walks 1.5e-6 m there, and 40 × 16 2.4e-6 m a second over
// 8 s), and above the static angle, at 10 substeps, it slides inside the reference's bracket
// at 1, 4 and 16 iterations. (At 40 substeps float's rounding of positions, 2 u |x| against the
// h² g = 1.7e-6 m a substep that friction acts on, is 3.5% of the slide: measured 0.4030–0.4056 m
// against the reference's 0.4018–0.4021 m at tan θ 0.7, past the bracket's 0.40267; not asserted.)
// The float twin's edge contacts (the reference's rule, body_contact.h) on the crossed bars of
// XpbdBodies.CrossedEdgesDoNotPassThrough, the same checks; and with physics.edge_contacts off the
// edges pass through (vertex contacts alone), which is what the flag trades for speed.
TEST(XpbdTwin, CrossedEdgesDoNotPassThroughInFloat) {
  test::expect_crossed_edges_hold([](const SoftBodyWorld& w) { return opt::make_optimized_simulation(w); }, "optimized");
  SoftBodyWorld off = test::crossed_bars_world(0.01, 1.0);
  off.physics.edge_contacts = false;
  auto sim = opt::make_optimized_simulation(off);
  for (int f = 0; f < 6; ++f) sim->step_frame();  // 0.1 s at 1 m/s: 9 cm past the 1 cm gap
  EXPECT_GT(ref::BodyContacts(off).overlap(sim->state().x.data()).max_edge_depth, 1e-2) << "without edge contacts";
}

TEST(XpbdTwin, BlockOnASlabSticksFromFourIterationsInFloat) {
  auto slide = [](double tan_theta, int substeps, int iterations, int frames, double* at20) {
    SoftBodyWorld w = test::block_on_slab_world(tan_theta, substeps);
    w.physics.iterations = iterations;
    auto sim = opt::make_optimized_simulation(w);
    const double x0 = test::mean_x(w.x, w.bodies[1]);
    for (int f = 1; f <= frames; ++f) {
      sim->step_frame();
      if (f == 20 && at20) *at20 = test::mean_x(sim->state().x, w.bodies[1]) - x0;
    }
    return test::mean_x(sim->state().x, w.bodies[1]) - x0;
  };
  for (const auto& [substeps, iterations] : {std::pair{10, 4}, std::pair{10, 16}, std::pair{40, 4}}) {
    double early = 0;
    const double stuck = slide(0.4, substeps, iterations, 60, &early);
    EXPECT_LT(std::abs(stuck), 1e-4) << substeps << " substeps, " << iterations << " iterations";
    EXPECT_NEAR(stuck, early, 40.0 * substeps * 6e-9) << substeps << " substeps, " << iterations << " iterations";
    std::printf("float block on slab, tan 0.4, %d × %d: stuck at %.3g m, moved %.3g m after 0.33 s\n", substeps, iterations,
                stuck, stuck - early);
  }
  test::expect_slide_inside_the_sweeps_bracket(
      [&](double tan_theta, int iterations) { return slide(tan_theta, 10, iterations, 30, nullptr); }, "float block on slab");
}

namespace {

// The Ten Minute Physics anchors (../shared/anchors, MIT): verts "x y z" and tets "a b c d" per line.
TetMesh read_anchor(const std::string& stem) {
  TetMesh m;
  std::ifstream v(stem + ".verts.txt"), t(stem + ".tets.txt");
  double x, y, z;
  while (v >> x >> y >> z) m.vertices.emplace_back(x, y, z);
  int a, b, c, d;
  while (t >> a >> b >> c >> d) m.tets.push_back({a, b, c, d});
  return m;
}

std::set<std::array<int, 3>> sorted_triangles(const std::vector<std::array<int, 3>>& tris) {
  std::set<std::array<int, 3>> out;
  for (auto f : tris) {
    std::sort(f.begin(), f.end());
    out.insert(f);
  }
  return out;
}

}  // namespace

// Cross-check with Ten Minute Physics' own bunny and dragon: our world builder finds exactly their
// edge lists and boundary faces (as recorded in the anchors), and both solvers drop each body 0.5 m
// keeping the total volume within 0.1% (40 substeps x 4 iterations, compliance 0, as for ours).
TEST(XpbdAnchors, TenMinutePhysicsBunnyAndDragon) {
  const std::string dir = test::shared_dir();
  if (dir.empty()) GTEST_SKIP() << "../shared is absent: the Ten Minute Physics cross-check is skipped";
  for (const char* name : {"tmp-bunny/bunny_tet", "tmp-dragon/dragon_tet"}) {
    const std::string stem = dir + "/anchors/" + name;
    const TetMesh mesh = read_anchor(stem);
    ASSERT_FALSE(mesh.tets.empty()) << stem;
    SoftBodyWorld w;
    w.physics.ground_height = 0;
    w.physics.substeps = 40;
    w.physics.iterations = 4;
    double ymin = kInf;
    for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
    Body b;
    b.mesh = stem;
    b.translate = Vec3d(0, 0.5 - ymin, 0);
    add_body(w, mesh, b, "/bodies/0");
    // Their edges: the unique tet edges, one per line.
    std::ifstream ef(stem + ".edges.txt");
    std::set<std::pair<int, int>> theirs;
    int i, j;
    while (ef >> i >> j) theirs.insert({std::min(i, j), std::max(i, j)});
    std::set<std::pair<int, int>> ours;
    for (const auto& e : w.edges) ours.insert({e[0], e[1]});
    EXPECT_EQ(ours, theirs) << name;
    // Their boundary faces.
    std::ifstream sf(stem + ".surface_tris.txt");
    std::vector<std::array<int, 3>> faces;
    int a, c, d;
    while (sf >> a >> c >> d) faces.push_back({a, c, d});
    EXPECT_EQ(sorted_triangles(w.bodies[0].surface), sorted_triangles(faces)) << name;
    // The dragon's tetrahedralizer left 9 pairs of tets on one side of a common face, around the
    // slivers 1459 and 2953 (counted with a script over its tets.txt); add_body counts them.
    EXPECT_EQ(w.bodies[0].overlapping_pairs, std::string(name) == "tmp-dragon/dragon_tet" ? 9 : 0) << name;
    for (int impl = 0; impl < 2; ++impl) {
      std::unique_ptr<Simulation> sim;
      if (impl == 0) sim = std::make_unique<ref::ReferenceSimulation>(w);
      else sim = opt::make_optimized_simulation(w);
      double worst = 0;
      for (int f = 1; f <= 36; ++f) {  // the impact is at frame 19 (0.32 s)
        sim->step_frame();
        const FrameDiagnostics diag = diagnose(w, sim->state(), f, f / 60.0);
        ASSERT_EQ(diag.non_finite, 0);
        worst = std::max(worst, std::abs(diag.volume_ratio - 1));
      }
      EXPECT_LE(worst, 1e-3) << name << (impl == 0 ? " reference" : " optimized");
      std::printf("%s %s: worst volume error %.3g\n", name, impl == 0 ? "reference" : "optimized", worst);
    }
  }
}

// Culling the SDF world by its parts' boxes changes no bit: the same bunny dropped onto a bed of
// 100 spheres and a box (a program part, not a closed form) given as a top-level union (split into
// 101 culled parts), as unions nested two deep and coloured (the same 101 objects), and with
// culling off (every part at every particle).
TEST(XpbdTwin, SdfCullingChangesNoBit) {
  SdfNode bed;
  bed.kind = SdfKind::Union;
  for (int i = 0; i < 100; ++i) {
    SdfNode s;
    s.kind = SdfKind::Sphere;
    s.radius = 0.15;
    s.transform.translate = Vec3d(0.3 * (i % 10) - 1.5, 0.0, 0.3 * (i / 10) - 1.5);
    bed.children.push_back(s);
  }
  SdfNode block;
  block.kind = SdfKind::Box;
  block.half_extents = Vec3d(0.2, 0.1, 0.2);
  block.transform.translate = Vec3d(0.1, 0.0, -0.05);  // top about 0.14 m up, near the spheres' tops
  block.transform.rotate_deg = Vec3d(10, 30, 0);
  bed.children.push_back(block);
  SdfNode nested;
  nested.kind = SdfKind::Union;
  nested.color = Vec3d(1, 0, 0);
  for (int half = 0; half < 2; ++half) {
    SdfNode u;
    u.kind = SdfKind::Union;
    u.children.assign(bed.children.begin() + 50 * half, bed.children.begin() + 50 * (half + 1));
    nested.children.push_back(u);
  }
  nested.children.push_back(block);
  std::vector<const SdfNode*> objects;
  union_objects(nested, &objects, true);
  EXPECT_EQ(objects.size(), 101u);
  std::vector<SimState> out;
  for (int form = 0; form < 3; ++form) {
    SoftBodyWorld w = bunnies(1, false, 0, 0.5);
    w.sdf = form == 1 ? nested : bed;
    opt::OptimizedXpbdOptions o;
    o.cull_sdf = form != 2;
    auto sim = opt::make_optimized_simulation(w, o);
    for (int f = 0; f < 30; ++f) sim->step_frame();
    out.push_back(sim->state());
  }
  EXPECT_GT(out[0].contacts, 0) << "the bunny should reach the spheres";
  double to_block = kInf;
  for (const Vec3d& x : out[0].x) to_block = std::min(to_block, ref::distance(block, x));
  EXPECT_LT(to_block, 1e-3) << "the bunny should rest on the box too (its normal from the program's stencil)";
  EXPECT_TRUE(bitwise_equal(out[0], out[1])) << "nested unions";
  EXPECT_TRUE(bitwise_equal(out[0], out[2])) << "unculled";
}

// The colouring: no two constraints of a colour share a particle, every active constraint has a
// colour, and the greedy colours are evened out (optimized/cpu/xpbd.cpp colour()): on the coarse
// bunny no colour is above the cap (the mean rounded up to 8: 88 edges, 32 tets) and the smallest
// tet colour holds 19 (the greedy colouring's last ones held 2).
TEST(XpbdColouring, ColoursShareNoParticleAndAreEvenedOut) {
  const SoftBodyWorld w = bunnies(1, false, 0, 0);
  const opt::XpbdColouring c = opt::colouring_summary(w);
  EXPECT_EQ(c.edge_colours, 24);
  EXPECT_EQ(c.tet_colours, 43);
  auto check = [&](const auto& cons, const std::vector<int>& colour, int colours, std::size_t cap, std::size_t smallest,
                   const char* what) {
    std::vector<std::size_t> size(static_cast<std::size_t>(colours), 0);
    std::set<std::pair<int, int>> taken;  // (colour, particle)
    for (std::size_t k = 0; k < cons.size(); ++k) {
      ASSERT_GE(colour[k], 0) << what << " " << k << " has no colour";
      ASSERT_LT(colour[k], colours);
      ++size[static_cast<std::size_t>(colour[k])];
      for (int p : cons[k]) EXPECT_TRUE(taken.insert({colour[k], p}).second) << what << " " << k << " shares particle " << p;
    }
    EXPECT_LE(*std::max_element(size.begin(), size.end()), cap) << what;
    EXPECT_GE(*std::min_element(size.begin(), size.end()), smallest) << what;
  };
  check(w.edges, c.edge_colour, c.edge_colours, 88, 1, "edge");
  check(w.tets, c.tet_colour, c.tet_colours, 32, 19, "tet");
}

// The sweeps' AVX-512 build (x86-64-v4, 32 vector registers) and the AVX2 one do the same lane
// operations without FMA, so they give the same bits: two bunnies with volume constraints and two
// Neo-Hookean ones (each kernel, groups of 16, 8 and single lanes), on the ground and an SDF box,
// with friction, at 1 iteration and at 3 (λ taken from the sweep before), 40 frames each.
TEST(XpbdTwin, SameBitsWithOrWithoutAvx512) {
  if (!opt::avx512_sweeps_available())
    GTEST_SKIP() << "this build or CPU has no AVX-512 sweeps: both runs would take the AVX2 ones";
  for (const bool nh : {false, true})
    for (const int iterations : {1, 3}) {
      SoftBodyWorld w = bunnies(2, nh, 2, 0.5);
      w.physics.iterations = iterations;
      std::vector<SimState> out;
      for (const bool wide : {true, false}) {
        opt::OptimizedXpbdOptions o;
        o.avx512 = wide;
        auto sim = opt::make_optimized_simulation(w, o);
        for (int f = 0; f < 40; ++f) sim->step_frame();
        out.push_back(sim->state());
      }
      EXPECT_GT(out[0].contacts, 0) << "the bunnies should land";
      EXPECT_TRUE(bitwise_equal(out[0], out[1])) << (nh ? "Neo-Hookean" : "volume") << ", " << iterations << " iterations";
    }
}

namespace {
// A bunny resting on the ground, damping 5/s, sleeping below 1 mm/s for 30 frames.
SoftBodyWorld sleepy_bunny_on_the_ground() {
  SoftBodyWorld w = bunnies(1, false, 0, 0.8);
  double ymin = kInf;
  for (const auto& p : w.x) ymin = std::min(ymin, p.y());
  for (auto& p : w.x) p.y() -= ymin;  // on the ground
  w.physics.damping = 5;
  w.physics.sleep_speed = 1e-3;
  w.physics.sleep_frames = 30;
  return w;
}
}  // namespace

// Sleeping: a bunny at rest on the ground falls asleep (no more stepping, velocities exactly 0) and
// stays where it was; without a sleep speed it never does. Scene key physics.sleep.
TEST(XpbdTwin, RestingBodyFallsAsleep) {
  SoftBodyWorld w = sleepy_bunny_on_the_ground();
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 300; ++f) sim->step_frame();
  const SimState a = sim->state();
  for (int f = 0; f < 10; ++f) sim->step_frame();
  const SimState b = sim->state();
  EXPECT_TRUE(bitwise_equal(a, b)) << "asleep: nothing moves";
  double vmax = 0;
  for (const auto& v : b.v) vmax = std::max(vmax, v.norm());
  EXPECT_EQ(vmax, 0.0);
  // The same without sleeping keeps stepping: float noise moves it (tests above: KE ~ 1e-6 J).
  w.physics.sleep_speed = 0;
  auto awake = opt::make_optimized_simulation(w);
  for (int f = 0; f < 301; ++f) awake->step_frame();
  double vmax_awake = 0;
  for (const auto& v : awake->state().v) vmax_awake = std::max(vmax_awake, v.norm());
  EXPECT_GT(vmax_awake, 0.0);
  // Asleep, it rests where the awake one rests, within the sleep speed times the time left.
  EXPECT_LT(max_difference(b, awake->state()), 1e-3 * 5.0 + 1e-6);
}

// A body on a moving pin never sleeps: the bunny resting on the ground, one vertex pinned and
// moving at 0.01 mm/s, 1% of the sleep speed of 1 mm/s. Were it put to sleep (every particle below
// the sleep speed for 30 frames, as in RestingBodyFallsAsleep), its pin would stop on its path;
// awake, the pinned vertex is on the path after 300 frames (5 s: 0.05 mm along x) within the float
// rounding of its coordinates relative to the body's origin, ½ ulp of 1 m a coordinate.
TEST(XpbdTwin, BodyOnAMovingPinNeverSleeps) {
  SoftBodyWorld w = sleepy_bunny_on_the_ground();
  PinMotion slow;
  slow.particles = {0};
  slow.centre = w.x[0];
  slow.velocity = Vec3d(1e-5, 0, 0);
  w.pin_motions = {slow};
  w.inv_mass[0] = 0;
  w.v[0] = slow.velocity;
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 300; ++f) sim->step_frame();
  const SimState s = sim->state();
  const double t = 300 * w.physics.substeps * (w.physics.dt / w.physics.substeps);
  EXPECT_LT((s.x[0] - pin_path(slow, w.x[0], t)).norm(), 6e-8 * std::sqrt(3.0));
  EXPECT_GT(s.x[0].x() - w.x[0].x(), 4.9e-5) << "the pin went on moving";
}

// A moving pin in contact: the slab of XpbdBodies.BunnyDroppedOnASlabRestsOnIt (tests/reference), every vertex pinned and moving
// up at 0.5 m/s (a lift), with the bunny resting 1 mm above it, no ground, damping 2/s. The lift
// carries the bunny: the body contacts push the bunny's vertices out of the slab and never move the
// slab's (inverse mass 0), so the bunny must end the 2 s riding on it. Its lowest point within
// 1 cm of the slab's top (0.2 + 1.0 m at the end), as the resting case's bound (the sag of the bunny
// on its contacts and the h² g re-entry; here the lift's h v = 0.83 mm a substep too), and its
// centre of mass moving at the lift's speed within 5% (the impact's ringing, damped at 2/s,
// e^-4 of it left after 2 s). A lift that passed through the bunny (contacts ignoring a
// moving w = 0 body) would leave it falling: velocity about −17 m/s after 2 s.
TEST(XpbdBodies, MovingSlabCarriesTheBunny) {
  const SoftBodyWorld w = conform::lifted_slab_world(kBunny);
  for (const bool twin : {false, true}) {
    std::unique_ptr<Simulation> sim;
    if (twin) sim = opt::make_optimized_simulation(w);
    else sim = std::make_unique<ref::ReferenceSimulation>(w);
    for (int f = 0; f < 120; ++f) sim->step_frame();
    const SimState s = sim->state();
    const FrameDiagnostics d = diagnose(w, s, 120, 2.0);
    const double lowest = test::lowest_y(w, s, 1);
    double m = 0, vy = 0;
    for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) {
      const auto k = static_cast<std::size_t>(i);
      m += 1 / w.inv_mass[k];
      vy += s.v[k].y() / w.inv_mass[k];
    }
    vy /= m;
    std::printf("%s: the bunny's lowest point %.4f m (the slab's top 1.2 m), its velocity %.4f m/s (the lift's 0.5), %d inside, "
                "inverted %d\n",
                twin ? "optimized" : "reference", lowest, vy, test::penetrating_vertices(w, s), d.inverted_tets);
    EXPECT_EQ(d.non_finite, 0);
    EXPECT_NEAR(lowest, 1.2, 0.01) << (twin ? "optimized" : "reference");
    EXPECT_NEAR(vy, 0.5, 0.025) << (twin ? "optimized" : "reference");
  }
}

// Body against body in the optimized solver: the reference's routine between the substep's two
// halves. A bunny dropped onto a slab lying on the ground (conform::bunny_on_slab_world).
namespace {

double com_y(const SoftBodyWorld& w, const SimState& s, int b) {
  const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(b)];
  double m = 0, y = 0;
  for (int i = r.vertex_begin; i < r.vertex_end; ++i) {
    m += 1 / w.inv_mass[static_cast<std::size_t>(i)];
    y += s.x[static_cast<std::size_t>(i)].y() / w.inv_mass[static_cast<std::size_t>(i)];
  }
  return y / m;
}

// Whether every particle of body b has velocity exactly 0 (asleep).
bool still(const SoftBodyWorld& w, const SimState& s, int b) {
  const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(b)];
  for (int i = r.vertex_begin; i < r.vertex_end; ++i)
    if (!s.v[static_cast<std::size_t>(i)].isZero(0)) return false;
  return true;
}

// The world of bunny_on_slab_world (the bunny dropped from 1.5 m, damping 5/s, sleep below 1 cm/s
// for 10 frames) stepped 240 frames: the first frame the slab (body 0) is still, the first after it
// that it moves again (−1: none), and the bunny's lift over the slab at the end, with sleeping and
// without. `each` sees every frame's state.
struct SleepAndWake {
  int asleep_at = -1, woken_at = -1;
  double lift = 0, lift_awake = 0;
};
SleepAndWake sleep_and_wake(const SoftBodyWorld& w, const std::function<void(int, const SimState&)>& each) {
  SleepAndWake r;
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 1; f <= 240; ++f) {
    sim->step_frame();
    each(f, sim->state());
    const bool slab = still(w, sim->state(), 0);
    if (slab && r.asleep_at < 0) r.asleep_at = f;
    if (!slab && r.asleep_at > 0 && r.woken_at < 0) r.woken_at = f;
  }
  SoftBodyWorld awake = w;
  awake.physics.sleep_speed = 0;
  auto sim2 = opt::make_optimized_simulation(awake);
  for (int f = 0; f < 240; ++f) sim2->step_frame();
  r.lift = com_y(w, sim->state(), 1) - com_y(w, sim->state(), 0);
  r.lift_awake = com_y(w, sim2->state(), 1) - com_y(w, sim2->state(), 0);
  return r;
}
SoftBodyWorld sleepy_bunny_over_a_slab() {
  SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 1.5);
  w.physics.damping = 5;
  w.physics.sleep_speed = 1e-2;
  w.physics.sleep_frames = 10;
  return w;
}

}  // namespace

// The same bits for 1, 2 and 8 threads with bodies in contact (the contact pass is serial, in body
// order), and the outcome of the reference: after 4 s the bunny resting on the slab, its centre of
// mass above the slab's by the reference's lift within 1 cm (trajectories part at contact
// thresholds, so not a trajectory bound; measured 0.4351 m against 0.4353 m), no inverted tet.
TEST(XpbdBodies, BunnyOnASlabSameBitsAndTheReferencesOutcome) {
  const SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.1);
  const std::vector<SimState> results = same_bits_on_1_2_and_8_threads(w, 240);
  ref::ReferenceSimulation ref_sim(w);
  for (int f = 0; f < 240; ++f) ref_sim.step_frame();
  const double lift = com_y(w, results[0], 1) - com_y(w, results[0], 0);
  const double ref_lift = com_y(w, ref_sim.state(), 1) - com_y(w, ref_sim.state(), 0);
  EXPECT_NEAR(lift, ref_lift, 0.01);
  EXPECT_EQ(diagnose(w, results[0], 240, 4).inverted_tets, 0);
  std::printf("on the slab, optimized: lift %.4f m (reference %.4f m)\n", lift, ref_lift);
}

namespace {
// Appends the coarse bunny at `at` (edges 1e-6 m/N, volume compliance 0, friction 0.5/0.3) as the
// next body.
void add_bunny(SoftBodyWorld& w, const Vec3d& at) {
  Body b;
  b.mesh = kBunny;
  b.translate = at;
  b.edge_compliance = 1e-6;
  b.volume_compliance = 0;
  b.static_friction = 0.5;
  b.dynamic_friction = 0.3;
  add_body(w, io::read_tetgen(kBunny), b, "/bodies/" + std::to_string(w.bodies.size()));
}
}  // namespace

// The contact pass runs the pairs that share no body in parallel (rounds that keep the order of
// those that do). A pile — the slab, then three bunnies dropped one above the other, offset in x —
// puts pairs such as (slab, bunny 1) and (bunny 2, bunny 3) in one round: the same bits for 1, 2
// and 8 threads. The pile does not stand (the bunnies slide off each other, in both solvers; the
// friction between bodies is one pass per substep, see docs/xpbd.md), so the physics asserted is
// only: finite, in contact, nothing below the ground; the heights are printed beside the
// reference's.
TEST(XpbdBodies, PileOfBunniesSameBitsForAnyThreadCount) {
  SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.1);
  for (int k = 2; k <= 3; ++k)
    add_bunny(w, Vec3d(k == 2 ? 0.15 : -0.1, 0.2 + 0.1 + 0.5 + 1.1 * (k - 1), 0.05 * k));
  constexpr int kFrames = 150;
  const std::vector<SimState> results = same_bits_on_1_2_and_8_threads(w, kFrames);
  const FrameDiagnostics d = diagnose(w, results[0], kFrames, 4);
  EXPECT_EQ(d.non_finite, 0);
  EXPECT_GT(d.contacts, 0);
  ref::ReferenceSimulation ref_sim(w);
  for (int f = 0; f < kFrames; ++f) ref_sim.step_frame();
  double lowest = kInf;
  for (const Vec3d& x : results[0].x) lowest = std::min(lowest, x.y());
  EXPECT_GT(lowest, -1e-2);
  for (int k = 1; k <= 3; ++k)
    std::printf("pile: body %d's centre of mass %.4f m above the slab's (reference %.4f m)\n", k,
                com_y(w, results[0], k) - com_y(w, results[0], 0), com_y(w, ref_sim.state(), k) - com_y(w, ref_sim.state(), 0));
}

// Bodies that cannot touch another in a frame step their whole frame alone, the others island by
// island, substep by substep with the body pass: the slab and its bunny with a bunny dropped onto
// them (one island), one more 3 m to the side (it never meets the others), and two bunnies 6 m to
// the side, one dropped onto the other (a second island), give the same bits as stepping every
// body in lockstep whenever two may meet (lockstep_all, the behaviour before islands), for 1 and 2
// threads.
TEST(XpbdBodies, BodiesThatCannotMeetStepAloneWithTheSameBits) {
  SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.1);
  add_bunny(w, Vec3d(0.15, 1.9, 0.1));
  add_bunny(w, Vec3d(3, 1.0, 0));
  add_bunny(w, Vec3d(6, 0.3, 0));
  add_bunny(w, Vec3d(6.1, 1.0, 0.05));
  std::vector<SimState> results;
  for (const bool lockstep : {false, true})
    for (int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      opt::OptimizedXpbdOptions o;
      o.lockstep_all = lockstep;
      auto sim = opt::make_optimized_simulation(w, o);
      arena.execute([&] {
        for (int f = 0; f < 120; ++f) sim->step_frame();
      });
      results.push_back(sim->state());
    }
  EXPECT_TRUE(bitwise_equal(results[0], results[1])) << "split, 1 vs 2 threads";
  EXPECT_TRUE(bitwise_equal(results[0], results[2])) << "split vs lockstep, 1 thread";
  EXPECT_TRUE(bitwise_equal(results[0], results[3])) << "split, 1 thread, vs lockstep, 2 threads";
  EXPECT_GT(results[0].contacts, 0);
}

// The optimized search for body contacts (per-body box hierarchies, optimized/cpu/body_contact.h)
// against the reference's (a grid per pair) inside the whole solver: the slab and its bunny with
// two more bunnies dropped onto them, 90 frames (the pile forms: contacts every substep from
// frame 20 on), give the same bits either way.
TEST(XpbdBodies, ContactSearchGivesTheReferenceSearchsBits) {
  SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.1);
  add_bunny(w, Vec3d(0.15, 1.0, 0.1));
  add_bunny(w, Vec3d(-0.1, 1.6, -0.05));
  auto run = [](const SoftBodyWorld& world, bool reference_search, int frames) {
    opt::OptimizedXpbdOptions o;
    o.reference_contact_search = reference_search;
    auto sim = opt::make_optimized_simulation(world, o);
    for (int f = 0; f < frames; ++f) sim->step_frame();
    return sim->state();
  };
  const std::vector<SimState> results = {run(w, false, 90), run(w, true, 90)};
  EXPECT_TRUE(bitwise_equal(results[0], results[1]));
  // and with 3 iterations, a pass after each sweep, the contacts held from pass to pass
  SoftBodyWorld w3 = w;
  w3.physics.iterations = 3;
  EXPECT_TRUE(bitwise_equal(run(w3, false, 60), run(w3, true, 60)));
  // and the body pass did act: without it the bunnies end elsewhere
  SoftBodyWorld apart = w;
  apart.physics.body_contacts = false;
  auto sim = opt::make_optimized_simulation(apart);
  for (int f = 0; f < 90; ++f) sim->step_frame();
  EXPECT_FALSE(bitwise_equal(results[0], sim->state()));
}

// Sleeping bodies are woken on contact: the slab, at rest on the ground, falls asleep (velocities
// exactly 0) while the bunny falls from 1.5 m above it; the bunny's arrival wakes it (velocities no
// longer 0), and the bunny ends resting on it as without sleeping (lift within 1 cm of the run
// with sleeping off). Measured: asleep at frame 13, woken at frame 58, lift 0.4352 m both ways.
TEST(XpbdBodies, SleepingBodyIsWokenByAContact) {
  const SleepAndWake r = sleep_and_wake(sleepy_bunny_over_a_slab(), [](int, const SimState&) {});
  EXPECT_GT(r.asleep_at, 0) << "the bottom bunny should fall asleep";
  EXPECT_GT(r.woken_at, r.asleep_at) << "and be woken by the top one";
  EXPECT_NEAR(r.lift, r.lift_awake, 0.01);
  std::printf("sleep: asleep at frame %d, woken at frame %d; lift %.4f m (never sleeping: %.4f m)\n", r.asleep_at, r.woken_at,
              r.lift, r.lift_awake);
}

// The attached tet of XpbdPhysics.AttachedTetHangsByAlphaMG in float: its sag α m g is carried by
// gravity's step g h² = 2.7e-5 m a substep, which float rounds at the body's size X = 0.1 m (its
// positions relative to its origin) by up to u X, in x and again in v = Δx/h: within 2 u X/(g h²)
// of the sag, relatively (as HangingChainClosedFormInFloat), 4.4e-4 of 4.1e-5 m.
TEST(XpbdTwin, AttachedTetHangsByAlphaMGInFloat) {
  const double alpha = 1e-4, g = 9.81, h = 1.0 / 600;
  SoftBodyWorld w = conform::attached_tet_world(alpha);
  w.physics.damping = 5;
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 600; ++f) sim->step_frame();
  const double sag = alpha * conform::attached_tet_corner_mass() * g;
  const double tol = sag * 2 * std::ldexp(1.0, -24) * 0.1 / (g * h * h);
  for (int k = 0; k < 4; ++k) {
    const Vec3d d = sim->state().x[static_cast<std::size_t>(4 + k)] - sim->state().x[static_cast<std::size_t>(k)];
    EXPECT_NEAR(d.y(), -sag, tol) << "corner " << k;
  }
  std::printf("attached tet in float: sag %.9g m against %.9g m (tolerance %.3g)\n",
              -(sim->state().x[4] - sim->state().x[0]).y(), sag, tol);
}

// fixtures/scenes/bunny-glued.json: a half-size bunny attached by its head to a bunny hung by its
// ears. Before the first frame's end both solve the same equations in the same order (the
// reference on the colour-ordered world; the attachments in the world's order on both), so they
// differ by rounding only: MatchesTheReferenceInFreeFall's bound with each particle's valence
// counting its attachments. And the attached bodies step as one island: the same bits on 1, 2 and
// 8 threads.
TEST(XpbdTwin, AttachedBodiesMatchTheReferenceWithTheSameBitsOnAnyThreadCount) {
  const SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  ASSERT_GT(w.attachments.size(), 10u);
  std::vector<int> n(w.x.size(), 0);
  for (const auto& e : w.edges)
    for (int i : e) ++n[static_cast<std::size_t>(i)];
  for (const auto& t : w.tets)
    for (int i : t) ++n[static_cast<std::size_t>(i)];
  for (const Attachment& a : w.attachments) {
    ++n[static_cast<std::size_t>(a.particle)];
    for (int i : a.corner) ++n[static_cast<std::size_t>(i)];
  }
  const double nc = *std::max_element(n.begin(), n.end()), u = std::ldexp(1.0, -24);
  ref::ReferenceSimulation ref_sim(opt::colour_ordered(w));
  auto opt_sim = opt::make_optimized_simulation(w);
  for (int f = 1; f <= 5; ++f) {
    ref_sim.step_frame();
    opt_sim->step_frame();
    const double K = f * w.physics.substeps;
    EXPECT_LE(max_difference(opt_sim->state(), ref_sim.state()), K * (K + 1) / 2 * nc * u * max_coordinate(ref_sim.state()))
        << "frame " << f;
  }
  std::printf("glued bunnies after 5 frames: optimized vs reference %.3g m, gap %.3g / %.3g m\n",
              max_difference(opt_sim->state(), ref_sim.state()), diagnose(w, opt_sim->state(), 5, 0).max_attachment_gap,
              diagnose(w, ref_sim.state(), 5, 0).max_attachment_gap);
  same_bits_on_1_2_and_8_threads(w, 20);
}

// The same in float (XpbdBodies.TiedBodiesDoNotCollideWithEachOther): the glued bunnies with body
// contacts on step the same bits as with them off.
TEST(XpbdTwin, TiedBodiesDoNotCollideWithEachOther) {
  SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  SoftBodyWorld with = w;
  with.physics.body_contacts = true;
  auto off = opt::make_optimized_simulation(w), on = opt::make_optimized_simulation(with);
  for (int f = 0; f < 10; ++f) {
    off->step_frame();
    on->step_frame();
  }
  EXPECT_TRUE(bitwise_equal(off->state(), on->state()));
}

// Attached bodies sleep as one tie group (a tie between a sleeping body and a stepped one would move
// a body the frame does not step): with a sleep speed every particle is below from the first frame
// (100 m/s, after 1 frame), the glued bunnies step the first frame as without sleeping, then both
// fall asleep together and nothing moves, velocities exactly 0.
TEST(XpbdTwin, AttachedBodiesSleepTogether) {
  SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  SoftBodyWorld sleepy = w;
  sleepy.physics.sleep_speed = 100;
  sleepy.physics.sleep_frames = 1;
  auto awake = opt::make_optimized_simulation(w), dozing = opt::make_optimized_simulation(sleepy);
  awake->step_frame();
  dozing->step_frame();
  const SimState s1 = dozing->state();
  EXPECT_EQ(max_difference(awake->state(), s1), 0.0) << "the first frame is stepped as without sleeping";
  for (const Vec3d& v : s1.v) ASSERT_TRUE(v.isZero(0)) << "both asleep after it";
  for (int f = 0; f < 3; ++f) dozing->step_frame();
  EXPECT_TRUE(bitwise_equal(dozing->state(), s1)) << "asleep: nothing moves";
}

// ... and wake together. The slab of bunny_on_slab_world (on the ground) with a 0.1 m block tied
// inside it by its 8 vertices (compliance 0), the bunny falling from 1.5 m: the slab and the block
// settle and fall asleep in the same frame, the bunny's arrival wakes the slab and the block with
// it (in no frame is one still while the other moves), and the bunny ends resting on the slab as
// without sleeping (lift within 1 cm, as SleepingBodyIsWokenByAContact). Before tie groups slept,
// the block and the slab never did. Measured: asleep at frame 13, woken at 58, lift 0.4356 m.
TEST(XpbdBodies, TiedBodiesSleepAndWakeTogether) {
  SoftBodyWorld w = sleepy_bunny_over_a_slab();
  Body block;
  block.mesh = "block";
  block.translate = Vec3d(0.4, 0.15, 0.4);  // y in [0.05, 0.15]: inside the slab (x, z in [-0.6, 0.6], y in [0, 0.2])
  block.edge_compliance = 1e-6;
  block.volume_compliance = 0;
  Body::AttachGroup glue;
  glue.vertices = {0, 1, 2, 3, 4, 5, 6, 7};
  glue.pointer = "/bodies/2/attach";
  glue.to = 0;
  block.attach.push_back(glue);
  add_body(w, grid_tet_mesh(1, 1, 1, 0.1), block, "/bodies/2");
  attach(w, block, 2, "tied block");
  ASSERT_EQ(w.attachments.size(), 8u);
  const SleepAndWake r = sleep_and_wake(w, [&](int f, const SimState& s) {
    const bool slab = still(w, s, 0), tied = still(w, s, 2);
    EXPECT_EQ(slab, tied) << "frame " << f << ": the slab " << (slab ? "still" : "moving") << ", the block tied to it "
                          << (tied ? "still" : "moving");
  });
  EXPECT_GT(r.asleep_at, 0) << "the slab and its block should fall asleep";
  EXPECT_GT(r.woken_at, r.asleep_at) << "and be woken by the bunny";
  EXPECT_NEAR(r.lift, r.lift_awake, 0.01);
  std::printf("tied sleep: asleep at frame %d, woken at frame %d; lift %.4f m (never sleeping: %.4f m)\n", r.asleep_at, r.woken_at,
              r.lift, r.lift_awake);
  // The group's wake comes after the pass's parallel rounds: 1, 2 and 8 threads give the same bits
  // through the sleep and the wake.
  same_bits_on_1_2_and_8_threads(w, r.woken_at + 2);
}

namespace {

// Two copies of `block`, the lower moved by `offset` from the upper and tied to it by its vertices
// above y = tie_from (where they overlap), the upper hung by its vertices above y = pin_from.
SoftBodyWorld tied_blocks(const TetMesh& block, const Vec3d& offset, double pin_from, double tie_from, const std::string& source) {
  SoftBodyWorld w;
  Body top;
  top.mesh = source;
  top.edge_compliance = 1e-7;
  Body::PinGroup hang;
  hang.box = std::make_pair(Vec3d(-1, pin_from, -1), Vec3d(1, 1, 1));
  hang.pointer = "/bodies/0/pin";
  top.pins.push_back(hang);
  add_body(w, block, top, "/bodies/0");
  pin(w, top, source);
  Body low = top;
  low.pins.clear();
  low.translate = offset;
  Body::AttachGroup tie;
  tie.box = std::make_pair(Vec3d(-1, tie_from, -1), Vec3d(1, 1, 1));
  tie.pointer = "/bodies/1/attach";
  tie.to = 0;
  low.attach.push_back(tie);
  add_body(w, block, low, "/bodies/1");
  attach(w, low, 1, source);
  return w;
}

}  // namespace

// An island of bodies of 2048 tets or more steps them in parallel (step_island's helpers; smaller
// ones too where the frame has fewer tasks than threads): two slabs of 3456 tets, the lower tied
// to the upper by the cell layer where they overlap, the upper hung by its top; 1, 2 and 8 threads
// give the same bits.
TEST(XpbdTwin, TiedBigBodiesStepInParallelWithTheSameBits) {
  const TetMesh slab = test::box_tets(12, 4, 12, 0.05);
  ASSERT_GE(slab.tets.size(), 2048u);
  const SoftBodyWorld w = tied_blocks(slab, Vec3d(0.01, -0.15, 0.01), -0.01, -0.21, "slabs");
  ASSERT_GT(w.attachments.size(), 100u);
  const std::vector<SimState> results = same_bits_on_1_2_and_8_threads(w, 10);
  EXPECT_LT(diagnose(w, results[0], 10, 10 * w.physics.dt).max_attachment_gap, 1e-3);
}

// Two tied boxes whose edge colours hold 2048 edges and more (3848 here), so that each body's
// sweep solves colours in parallel (for_colour) inside the island's jobs, which helper tasks take
// too (step_island): the same bits on 1, 2 and 8 threads. (A thread waiting on such a colour must
// not take up a helper task whose jobs would wait on the job it is in, so step_island runs each
// job isolated; with the isolation removed this test still passed here, the workers taking the
// helper first, so it does not show that hazard.)
TEST(XpbdTwin, TiedBodiesWithBigColoursStepWithTheSameBitsOnAnyThreadCount) {
  // Blocks spanning y in [-0.36, 0]: the upper hung by its top face, the lower (0.35 m down)
  // tied by its top face, which lies inside the upper block.
  const SoftBodyWorld w = tied_blocks(test::box_tets(20, 18, 20, 0.02), Vec3d(0.005, -0.35, 0.005), -0.01, -0.355, "blocks");
  ASSERT_GT(w.attachments.size(), 100u);
  ASSERT_GE(w.edges.size() / 2, 24u * 2048u) << "the colours must reach for_colour's parallel size";
  const std::vector<SimState> results = same_bits_on_1_2_and_8_threads(w, 2);
  EXPECT_LT(diagnose(w, results[0], 2, 2 * w.physics.dt).max_attachment_gap, 1e-3);
}
