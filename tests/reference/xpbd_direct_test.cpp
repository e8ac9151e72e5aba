// physics.solver = direct (reference/xpbd/direct.cpp): every constraint and contact of a substep
// solved together. Against the closed forms the Gauss–Seidel sweeps miss by their lag, and on the
// stress cases of mass ratio 10⁶ the sweeps cannot carry. Every tolerance is derived beside it.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "conformance/conformance.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"
#include "xpbd_stress.h"

using namespace softmarch;

namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";
constexpr double kG = 9.81;

SoftBodyWorld direct(SoftBodyWorld w) {
  w.physics.solver = Physics::Solver::Direct;
  return w;
}

// A chain of n + 1 particles hanging from its pinned top, settled for 10 s at damping 4/s.
SimState settled(SoftBodyWorld w, int substeps) {
  w.physics.substeps = substeps;
  w.physics.damping = 4;
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  return sim.state();
}

// Mass below spring j of a chain (particles j+1 … n).
double mass_below(const SoftBodyWorld& w, int j) {
  double M = 0;
  for (std::size_t k = static_cast<std::size_t>(j) + 1; k < w.inv_mass.size(); ++k) M += 1 / w.inv_mass[k];
  return M;
}

// The coarse bunny, compliance 0, lowest point `drop` m above the ground, particle masses
// alternating 1 t / 1 g by index (a mass ratio of 10⁶ between neighbours).
SoftBodyWorld alternating_bunny(double drop) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  double ymin = kInf;
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  Body b;
  b.mesh = kBunny;
  b.translate = Vec3d(0, drop - ymin, 0);
  add_body(w, mesh, b, "/bodies/0");
  for (std::size_t i = 0; i < w.inv_mass.size(); ++i) w.inv_mass[i] = (i % 2) ? 1e3 : 1e-3;
  return w;
}

double gravity_supply(const SoftBodyWorld& w) {
  double M = 0, ycom = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    M += 1 / w.inv_mass[i];
    ycom += w.x[i].y() / w.inv_mass[i];
  }
  return M * kG * (ycom / M - *w.physics.ground_height);
}

}  // namespace

// The hanging chain of XpbdPhysics.HangingChainStaticElongation (N = 10, m = 0.1 kg, α = 1e-3 m/N):
// the sweeps settle where spring j over-stretches by (N − 1 − j) g h², the lag of one top-down
// sweep. The direct solve is implicit Euler exactly (a vertical chain's constraints are linear along
// it, so one Gauss–Newton step is the exact solution), whose static state is the physical one: ask
// for x unchanged over a substep with v = 0 and the update gives Jᵀ C/α = −M g, spring j carrying
// the N − j masses below it, s_j = α (N − j) m g, with no h in it. So at every substep count each
// spring must be there to 1e-9 m (the motion left after 10 s at damping 4/s is e^-40 of 0.05 m;
// rounding over 6·10⁴ substeps of ~1e-17 m is ~1e-12 m; the regularization floor δ (w_a + w_b) =
// 2e-8 is below α̃ = α/h² ≥ 36, so it is not reached).
TEST(XpbdDirect, HangingChainHasNoLag) {
  const int n = 10;
  const double m = 0.1, l0 = 0.1, alpha = 1e-3;
  for (int substeps : {1, 10, 40}) {
    const SimState s = settled(direct(test::chain_world(n, m, l0, alpha)), substeps);
    for (int j = 0; j < n; ++j) {
      const double stretch = (s.x[static_cast<std::size_t>(j)].y() - s.x[static_cast<std::size_t>(j + 1)].y()) - l0;
      EXPECT_NEAR(stretch, alpha * (n - j) * m * kG, 1e-9) << "spring " << j << ", substeps " << substeps;
    }
  }
}

// Mass ratio 10⁶ along the chain (1 t and 1 g alternating, α = 1e-6 m/N), where the sweeps' fixed
// point lags by w_{j+1} M_j g h² (MassRatioMillionChainSettlesAtTheGaussSeidelFixedPoint: 136 m at
// 10 substeps, never reached; 1000 substeps for a lag below 1.4 cm). The direct solve has no lag:
// at 10 substeps every spring settles at the physical α g M_j, to 1e-9 m as above (the floor,
// 1e-9 · 1000 = 1e-6, stays below α̃ = 0.36).
TEST(XpbdDirect, MassRatioMillionChainSettlesAtThePhysicalElongation) {
  SoftBodyWorld w = test::chain_world(10, 1, 0.1, 1e-6);
  for (std::size_t i = 1; i < w.inv_mass.size(); ++i) w.inv_mass[i] = (i % 2) ? 1e3 : 1e-3;
  w = direct(w);
  const SimState s = settled(w, 10);
  double worst = 0;
  for (int j = 0; j < 10; ++j) {
    const double got = (s.x[static_cast<std::size_t>(j)] - s.x[static_cast<std::size_t>(j + 1)]).norm() - 0.1;
    const double want = 1e-6 * kG * mass_below(w, j);
    EXPECT_NEAR(got, want, 1e-9) << "spring " << j;
    worst = std::max(worst, std::abs(got - want));
  }
  std::printf("direct, mass ratio 1e6, 10 substeps: worst |stretch - alpha g M| %.3g m\n", worst);
}

// One particle on a 30° SDF plane (μ_s 0.5, μ_d 0.3) and on a 20° one: the closed forms of
// XpbdPhysics.StaticAndDynamicFrictionOnAnIncline, through the direct solve's SDF contact row
// (C = f/L along ∇f) and its stick rows. At 20° (tan 20° = 0.36 < μ_s) the stick rows hold it;
// each closes all but δ = 1e-9 of the substep's h² g sin θ = 9.3e-6 m, and the residual stays in
// the velocity, so after N = 600 substeps it is at most δ h² g sin θ N² / 2 = 1.7e-9 m from the
// origin (asserted to 2e-9 m). At 30° the cone breaks and the particle slides with μ_d applied in
// the velocity pass on the depth w λ_n: the distance is the sweeps' ½ a t (t − h) + g sin θ h t up
// to the error of λ_n = α̃⁻¹ (b − J Δx), a residual of size δ C formed from terms of size C, so
// accurate to u/δ = 1.1e-7 relative (u the unit roundoff), whatever Δx's accuracy. The friction
// impulse μ_d g cos θ h per substep, off by that much with the same sign every substep in the worst
// case, moves the particle by μ_d g cos θ t²/2 · 1.1e-7 = 1.4e-7 m in t = 1 s (asserted to 1.5e-7 m;
// measured 2.4e-8 m).
TEST(XpbdDirect, ParticleOnAnSdfInclineFollowsCoulomb) {
  const double deg = kPi / 180;
  {
    ref::ReferenceSimulation sim(direct(test::particle_on_incline_world(20 * deg, 0.5, 0.3)));
    for (int f = 0; f < 60; ++f) sim.step_frame();
    EXPECT_LT(sim.state().x[0].norm(), 2e-9) << "static friction should hold";
    std::printf("direct, particle at 20 deg: %.3g m from the origin after 1 s\n", sim.state().x[0].norm());
  }
  const double theta = 30 * deg, mu_d = 0.3;
  const SoftBodyWorld w = direct(test::particle_on_incline_world(theta, 0.5, mu_d));
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 60; ++f) sim.step_frame();
  const double h = w.physics.dt / w.physics.substeps, t = 1.0;
  const Vec3d down_slope(-std::cos(theta), -std::sin(theta), 0);
  const Vec3d x = sim.state().x[0];
  const double want = test::coulomb_slide(theta, mu_d, t, h).discrete;
  EXPECT_NEAR(x.dot(down_slope), want, 1.5e-7);
  EXPECT_NEAR(x.dot(w.sdf->normal), 0.0, 1e-12) << "on the plane";
  std::printf("direct, particle at 30 deg: slid %.12f m, closed form %.12f m\n", x.dot(down_slope), want);
}

// Static friction on a body of many particles at one iteration per substep: the block of
// XpbdPhysics.BlockOnAnInclineSticksBelowTheStaticAngle (0.1 m cube, 8 particles, μ_s 0.5, μ_d 0.3),
// which with one sweep slides below the static angle, since each particle's cone is tested against
// its own share of a load one sweep spreads unevenly. In the direct solve the stick rows of every
// contact are solved with the rest, so each contact's tangential multiplier is its share of the
// whole block's: below the angle (tan θ = 0.45) it must stick (not move at all between 0.33 s and
// 1 s, to 1e-9 m, rounding; measured 1.1e-11 m), above it (tan θ = 0.7) slide at least Coulomb's
// ½ a t² with μ_d. The upper end of that test's bracket, the single particle's discrete
// ½ a t (t − h) + g sin θ h t = 0.40518 m, is exceeded: measured 0.40612 m, 0.23% farther (a known
// deviation, docs/xpbd.md: the block rocks, 2 or 3 of its 4 bottom particles in contact per
// substep; 0.40711 m before the restitution's normal impulse entered Coulomb's bound).
TEST(XpbdDirect, BlockOnAnInclineSticksAtOneIteration) {
  auto slide = [](double tan_theta, int frames, double* at20) {
    return test::mean_x_shift(direct(conform::block_on_incline_world(tan_theta, 1)), frames, at20);
  };
  double early = 0;
  const double stuck = slide(0.45, 60, &early);
  EXPECT_LT(std::abs(stuck), 1e-4);
  EXPECT_NEAR(stuck, early, 1e-9) << "it must not move once in contact";
  const double theta = std::atan(0.7), t = 0.5, h = 1.0 / 600;
  const test::CoulombSlide bracket = test::coulomb_slide(theta, 0.3, t, h);
  const double slid = slide(0.7, 30, nullptr);
  EXPECT_GE(slid, bracket.continuous);
  std::printf("direct, one iteration: tan 0.45 stuck at %.3g m (moved %.3g m after 0.33 s); tan 0.7 slid %.5f m in 0.5 s "
              "(Coulomb bracket %.5f to %.5f)\n",
              stuck, stuck - early, slid, bracket.continuous, bracket.discrete);
}

// Mass ratio 10⁶ inside a body: the coarse bunny (compliance 0) with its particle masses
// alternating 1 t / 1 g by index, its lowest point 5 cm above the ground, 10 substeps, 0.75 s. The
// sweeps cannot carry a heavy particle's load through a light neighbour: it flattens (printed;
// measured 282–577 of 1348 tets inverted over 3 s at 10 and 100 substeps, docs/xpbd.md). The direct
// solve must keep the rest shape: finite, never a tet inverted, total volume within 0.1% (the
// issue's bound for compliance 0) and every edge within 0.1% at the end, out of the ground, and the
// kinetic energy never above what gravity can supply (a dissipative step: implicit Euler).
TEST(XpbdDirect, AlternatingMassBunnyKeepsItsShape) {
  SoftBodyWorld w = alternating_bunny(0.05);
  const double supply = gravity_supply(w);
  const test::StressOutcome gs = test::run_stress(w, 45);
  const test::StressOutcome d = test::run_stress(direct(w), 45);
  ASSERT_TRUE(d.finite);
  EXPECT_EQ(d.trouble, "") << "its one rising residual is at rounding level (direct.cpp, Trouble)";
  EXPECT_EQ(d.max_inverted, 0);
  EXPECT_NEAR(d.last.volume_ratio, 1.0, 1e-3);
  EXPECT_LT(d.last.max_edge_strain, 1e-3);
  EXPECT_EQ(d.max_penetration, 0.0);
  EXPECT_LE(d.max_kinetic, supply);
  EXPECT_GT(d.last.contacts, 0) << "it must have landed";
  std::printf("alternating 1 t / 1 g bunny, 0.75 s: Gauss-Seidel: max inverted %d, volume %.4f, edges %.3g, max KE %.3g J; "
              "direct: max inverted %d, volume %.6f, edges %.3g, max KE %.3g J (gravity supplies %.3g J)\n",
              gs.max_inverted, gs.last.volume_ratio, gs.last.max_edge_strain, gs.max_kinetic, d.max_inverted,
              d.last.volume_ratio, d.last.max_edge_strain, d.max_kinetic, supply);
}

// A frame 10x too long (h = 1/60 s), the bunny's lowest point 2 m up, one Gauss–Newton step per
// substep: it hits the ground at 6.3 m/s, 10 cm per substep. One linearization of 10 cm of motion
// is far from converged, and in the substep of the impact the solve moved particles that had no
// contact row at the linearization into the ground; the projection after the solve then pushed
// each out alone, against the rigid constraints that had moved it in, and the kinetic energy rose
// to 2.32 times what gravity supplies (1.06e4 J against 4566 J, measured before the direct solve
// gave such particles rows in its active set). A dissipative step keeps it below the supply; with
// the rows it peaks at 0.52 (the energy of the fall, as at 2 iterations). The impact frame ends
// with edges strained by 28% at one step (before and after the change; 2 steps: 2e-8), so the shape
// is checked one frame later and at the end (frame 20, 3.3 s): edges within 1e-3 (measured 5.7e-6 and
// 2e-8); one tet is inverted at the end of the impact frame and none after it.
TEST(XpbdDirect, TimeStepTenTimesTooLargeStaysBelowGravitysSupply) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  double ymin = kInf;
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  w.physics.dt = 10.0 / 60;
  Body b;
  b.mesh = kBunny;
  b.translate = Vec3d(0, 2 - ymin, 0);
  add_body(w, mesh, b, "/bodies/0");
  w = direct(w);
  const double supply = gravity_supply(w);
  ref::ReferenceSimulation sim(w);
  double max_kinetic = 0, strain_after_impact = 0;
  int first_contact = 0, max_inverted = 0;
  FrameDiagnostics d;
  for (int f = 1; f <= 20; ++f) {
    sim.step_frame();
    d = diagnose(w, sim.state(), f, f * w.physics.dt);
    ASSERT_EQ(d.non_finite, 0) << "frame " << f;
    EXPECT_EQ(d.max_ground_penetration, 0.0) << "frame " << f;
    // The largest fall of the residual's ratio in a passing test, 0.31 at the impact (direct.cpp,
    // Trouble): far from its range's end, but inside it.
    EXPECT_EQ(sim.trouble(), "") << "frame " << f;
    max_kinetic = std::max(max_kinetic, d.kinetic_energy);
    max_inverted = std::max(max_inverted, d.inverted_tets);
    if (!first_contact && d.contacts > 0) first_contact = f;
    if (first_contact && f == first_contact + 1) strain_after_impact = d.max_edge_strain;
  }
  ASSERT_GT(first_contact, 0) << "it must have landed";
  EXPECT_LE(max_kinetic, supply);
  EXPECT_LT(strain_after_impact, 1e-3);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_LT(d.max_edge_strain, 1e-3);
  std::printf("direct, dt x10 from 2 m, 1 iteration: max KE %.4g J (gravity supplies %.4g, ratio %.3f), max inverted "
              "%d, edges the frame after the impact %.3g, at the end %.3g\n",
              max_kinetic, supply, max_kinetic / supply, max_inverted, strain_after_impact, d.max_edge_strain);
}
// Mass ratio between bodies: the bunny of XpbdBodies.BunnyDroppedOnASlabRestsOnIt made 10³ times
// denser than the slab it falls on (1 cm), and every edge 10³ times stiffer (compliance 1e-9 m/N),
// so that the static state is the one of equal densities: the slab's sag under the bunny is α F per
// edge either way. Under the sweeps the slab's light particles take nearly all of each body
// contact's correction and the slab's load reaches the ground through one sweep: the bunny sinks
// into the slab (measured below and printed). The direct solve, with the contacts between the
// bodies as rows of its system, must rest it on the slab as at equal densities: its lowest point
// within 5 mm of the slab's top (0.2 m; at equal densities 0.1999 m), no tet inverted, at most 5
// vertices inside the other body (as in BunnyDroppedOnASlabRestsOnIt). 20 frames: it lands at
// frame 3.
TEST(XpbdDirect, HeavyBunnyRestsOnAStiffSlab) {
  SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.01);
  for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) w.inv_mass[static_cast<std::size_t>(i)] *= 1e-3;
  for (double& c : w.edge_compliance) c = 1e-9;
  auto run = [&](const SoftBodyWorld& world, int frames, int* max_inverted) {
    ref::ReferenceSimulation sim(world);
    *max_inverted = 0;
    for (int f = 1; f <= frames; ++f) {
      sim.step_frame();
      *max_inverted = std::max(*max_inverted, diagnose(world, sim.state(), f, f * world.physics.dt).inverted_tets);
      EXPECT_EQ(sim.trouble(), "") << "frame " << f;
    }
    return sim.state();
  };
  int inv_gs = 0, inv_d = 0;
  const SimState gs = run(w, 20, &inv_gs);
  const SimState d = run(direct(w), 20, &inv_d);
  const FrameDiagnostics dd = diagnose(w, d, 20, 20 * w.physics.dt);
  EXPECT_EQ(dd.non_finite, 0);
  EXPECT_EQ(inv_d, 0);
  EXPECT_NEAR(test::lowest_y(w, d, 1), 0.2, 5e-3);
  EXPECT_LE(test::penetrating_vertices(w, d), 5);
  std::printf("bunny 1e3 times denser on a slab, edges 1e-9 m/N, 20 frames: Gauss-Seidel: lowest %.4f m, %d inside, max "
              "inverted %d; direct: lowest %.4f m, %d inside, max inverted %d, KE %.3g J\n",
              test::lowest_y(w, gs, 1), test::penetrating_vertices(w, gs), inv_gs, test::lowest_y(w, d, 1),
              test::penetrating_vertices(w, d), inv_d, dd.kinetic_energy);
}

// The same heavy bunny with the slab's edges left at 1e-6 m/N: the 200-tonne bunny crushes the slab,
// and the direct solve cannot take it (docs/xpbd.md). What it cannot do must be reported when it
// happens, not passed over: trouble() names the Gauss–Newton step that raised its rows' residual
// (direct.cpp, "Trouble") from the frame the slab gives way (measured: frame 4), empty before it,
// and says that those substeps were solved again by the sweeps. Before that fallback the kinetic
// energy jumped in that frame from 2.15e4 J to 7.6e10 J and the active set reached its cap in frame
// 5; now the run stays finite, its kinetic energy within twice the sweeps' own on the same scene
// to that frame (measured: 3.73e4 against 3.70e4 J); the sweeps let the bunny through the slab.
// (Each such substep costs the direct solve's 30 passes and then the sweeps: 12 frames took 4
// minutes, so the test stops at the first frame with trouble.)
TEST(XpbdDirect, CrushedSlabReportsTheBadStepAndFallsBackToTheSweeps) {
  SoftBodyWorld w = direct(conform::bunny_on_slab_world(kBunny, 0.01));
  for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) w.inv_mass[static_cast<std::size_t>(i)] *= 1e-3;
  ref::ReferenceSimulation sim(w);
  int first = 0, frames = 0;
  std::string what;
  double max_kinetic = 0;
  bool finite = true;
  for (int f = 1; f <= 12 && !first; ++f) {  // to the first frame with trouble
    frames = f;
    sim.step_frame();
    const std::string t = sim.trouble();
    const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
    max_kinetic = std::max(max_kinetic, d.kinetic_energy);
    finite = finite && d.non_finite == 0;
    if (!t.empty() && !first) {
      first = f;
      what = t;
    }
  }
  SoftBodyWorld gs = w;
  gs.physics.solver = Physics::Solver::GaussSeidel;
  const test::StressOutcome sweeps = test::run_stress(gs, frames);
  ASSERT_GT(first, 0) << "no trouble in 12 frames";
  EXPECT_NE(what.find("a Gauss-Newton step raised the residual"), std::string::npos) << what;
  EXPECT_NE(what.find("solved again from their prediction by the Gauss-Seidel sweeps"), std::string::npos) << what;
  EXPECT_TRUE(finite);
  EXPECT_TRUE(sweeps.finite);
  EXPECT_LE(max_kinetic, 2 * sweeps.max_kinetic);
  std::printf("crushed slab: trouble from frame %d: %s\nmax KE over %d frames %.3g J (the sweeps alone: %.3g J)\n", first,
              what.c_str(), frames, max_kinetic, sweeps.max_kinetic);
}

// Friction between bodies under the direct solve: the pair's rule of body_contact.cpp, applied once
// per substep after its last solve on the normal correction the substep's multiplier gives
// (direct.cpp), against Coulomb with the bracket of XpbdBodies.BlockSlidingOnASlabFollowsCoulomb:
// the block on a pinned slab, gravity tilted by θ, μ_s 0.5 and μ_d 0.3, 40 substeps, 0.5 s. Above
// the static angle (tan θ 0.7 and 1) the slide must lie between Coulomb's continuous ½ a t²,
// a = g (sin θ − μ_d cos θ), and the single particle's discrete ½ a t (t − h) + g sin θ h t
// (measured: 0.40228 in [0.40183, 0.40267], 0.60749 in [0.60696, 0.60790]). Below it (tan θ 0.4)
// the pair's stick rows (direct.cpp) hold it: measured 0.00000 m at 0.5 s, where the sweeps slide it
// as with μ_d alone (0.11348 against 0.11385; and so did the direct solve before it had the rows:
// 0.11234). Without friction (the coefficients 0) it slides ½ g sin θ t² (the frictionless check:
// the friction is what holds it back).
TEST(XpbdDirect, BlockSlidingOnASlabFollowsCoulomb) {
  auto slide = [](double tan_theta, bool friction) {
    SoftBodyWorld w = direct(test::block_on_slab_world(tan_theta, 40));
    if (!friction)
      for (auto& b : w.bodies) b.static_friction = b.dynamic_friction = 0;
    ref::ReferenceSimulation sim(w);
    for (int f = 1; f <= 30; ++f) {
      sim.step_frame();
      EXPECT_EQ(sim.trouble(), "") << "tan θ " << tan_theta << ", frame " << f;
    }
    EXPECT_EQ(diagnose(w, sim.state(), 30, 0.5).inverted_tets, 0) << "tan θ " << tan_theta;
    return test::mean_x(sim.state().x, w.bodies[1]) - test::mean_x(w.x, w.bodies[1]);
  };
  const double t = 0.5, h = 1.0 / 60 / 40;
  test::expect_block_slide_follows_coulomb([&](double tan_theta) { return slide(tan_theta, true); }, h, "direct, block on slab");
  const double theta = std::atan(0.4);
  const double frictionless = 0.5 * kG * std::sin(theta) * t * t;
  const double free = slide(0.4, false);
  // Frictionless, the discrete slide leads ½ g sin θ t² by at most g sin θ h t (as above, a = g sin θ).
  EXPECT_GE(free, frictionless);
  EXPECT_LE(free, frictionless + kG * std::sin(theta) * h * t);
  std::printf("direct, block on slab, tan θ 0.4, frictionless: slid %.5f m (½ g sin θ t² %.5f)\n", free, frictionless);
  // Below the static angle the stick rows hold it (the sweeps cannot): after settling into contact
  // it does not move at all between 0.33 s and 1 s (to 1e-9 m, rounding), as the ground's stick
  // rows hold the block on the incline (BlockOnAnInclineSticksAtOneIteration).
  const SoftBodyWorld w = direct(test::block_on_slab_world(0.4, 40));
  ref::ReferenceSimulation sim(w);
  double at20 = 0;
  for (int f = 1; f <= 60; ++f) {
    sim.step_frame();
    EXPECT_EQ(sim.trouble(), "") << "held, frame " << f;
    if (f == 20) at20 = test::mean_x(sim.state().x, w.bodies[1]) - test::mean_x(w.x, w.bodies[1]);
  }
  const double held = test::mean_x(sim.state().x, w.bodies[1]) - test::mean_x(w.x, w.bodies[1]);
  EXPECT_LT(std::abs(held), 1e-4);
  EXPECT_NEAR(held, at20, 1e-9) << "it must not move once in contact";
  std::printf("direct, block on slab, tan θ 0.4: held at %.3g m (moved %.3g m after 0.33 s)\n", held, held - at20);
}

// Stiff Neo-Hookean material, where one sweep per substep gains energy (XpbdPhysics.
// NeoHookeanStiffnessNumberMarksTheEnergyGain: the bar at E 1e7 Pa and 10 substeps, stiffness number
// s = 3.3, gained 1.6e4 J; the bunny at 1e6 Pa, s 3.3, 7.7 J). The direct solve with the pair's
// geometric stiffness (direct.cpp, "Geometric stiffness") must not gain any: released from rest, a
// dissipative step keeps KE ≤ g Σ m (y0 − y) in every frame (measured: the bar's largest
// KE − released −0.021 J over 5 s, the bunny's −0.27 J over 1 s; without the geometric stiffness
// the direct solve gained more than the sweeps: the bar 2.9e155 J). No trouble, no inverted tet.
TEST(XpbdDirect, StiffNeoHookeanDoesNotGainEnergy) {
  for (const bool is_bar : {true, false}) {
    const double E = is_bar ? 1e7 : 1e6;
    const SoftBodyWorld w = direct(test::released_neo_hookean_world(is_bar, E, 10));
    const double y0 = test::free_mass_height(w, w.x), s = neo_hookean_stiffness(w).number;
    EXPECT_GT(s, 3.0) << "stiff: the sweeps gain energy here";
    ref::ReferenceSimulation sim(w);
    double gain = -kInf;
    const int frames = is_bar ? 300 : 60;
    for (int f = 1; f <= frames; ++f) {
      sim.step_frame();
      const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
      ASSERT_EQ(d.non_finite, 0) << "frame " << f;
      EXPECT_EQ(d.inverted_tets, 0) << "frame " << f;
      EXPECT_EQ(sim.trouble(), "") << "frame " << f;
      gain = std::max(gain, d.kinetic_energy - kG * (y0 - test::free_mass_height(w, sim.state().x)));
    }
    EXPECT_LE(gain, 0.0) << (is_bar ? "bar" : "bunny");
    std::printf("direct, %s, E %.0e Pa, 10 substeps, s %.3g: max(KE - released) %.3g J over %d frames\n", is_bar ? "bar" : "bunny",
                E, s, gain, frames);
  }
}

// The Neo-Hookean bar of XpbdPhysics.NeoHookeanBarSagMatchesElasticity (E 3e5 Pa, ν 0, hanging
// from its top face, 10 s at damping 4/s) under the direct solve, one Gauss–Newton step at 10
// substeps: the geometric stiffness changes the steps, not where they settle, so the sag must
// match the 1D elasticity closed form within the 0.1% that model leaves out (the lumped masses'
// unevenness, the pinned face's lateral restraint), with no sweep lag to add (measured −0.025%,
// the same at 40 substeps; without the geometric stiffness −0.082% at 10, −0.029% at 40).
TEST(XpbdDirect, NeoHookeanBarSagMatchesElasticity) {
  const int layers = 10;
  const double cell = 0.1, L = layers * cell, E = 3e5, rho = 1000, mu = E / 2;
  SoftBodyWorld w = direct(test::hanging_neo_hookean_bar(layers, cell, E, 0.0));
  w.physics.damping = 4;
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  const double sag = test::bar_sag(w, sim.state().x, L);
  const double expected = test::neo_hookean_bar_sag(layers, cell, rho, mu);
  EXPECT_NEAR(sag / expected - 1, 0.0, 1e-3) << "sag " << sag << " m, expected " << expected << " m";
  EXPECT_EQ(sim.trouble(), "");
  std::printf("direct, Neo-Hookean bar: sag %.6g m, expected %.6g m (%.3g)\n", sag, expected, sag / expected - 1);
}

// The shrunk counterexample of XpbdProperty.StressedStartsUnderTheDirectSolveStayFinite
// (tests/optimized/xpbd_property_test.cpp), written out: a rigid block (edges of compliance 0,
// volumes 1e-8) of 1 × 2 × 2 cubes of 12 cm, turned 33° about x so that it starts 18 cm into the
// ground, two of its particles pinned there (below the ground, where no contact can move them),
// thrown at (−2, −2, −2) m/s, 6 substeps × 3 iterations. Its rows cannot all hold: the rigid edges
// from the pins keep their neighbours below the ground that the contact rows push them out of.
// The sweeps settle on a compromise and stay finite (max KE 60 J); the direct solve's Gauss–Newton
// steps raised the rows' residual from the first frame and its state was no longer finite by frame
// 5 (with the pins freed it stayed finite). Now those substeps are solved again by the sweeps
// (xpbd.cpp, substep()): trouble is reported from frame 1 and the run stays finite, its kinetic
// energy within twice the sweeps' own.
TEST(XpbdDirect, PinnedBlockStartedInTheGroundFallsBackToTheSweeps) {
  SoftBodyWorld w;
  w.physics.substeps = 6;
  w.physics.iterations = 3;
  w.physics.damping = 5;
  w.physics.ground_height = 0.0;
  Body b;
  b.mesh = "block";
  b.translate = Vec3d(0, 0.15, 0);
  b.rotate_deg = Vec3d(33, 0, 0);
  b.velocity = Vec3d(-2, -2, -2);
  b.density = 100;
  b.edge_compliance = 0;
  b.volume_compliance = 1e-8;
  add_body(w, grid_tet_mesh(1, 2, 2, 0.12), b, "/bodies/0");
  for (std::size_t i : {9u, 17u}) {
    ASSERT_LT(w.x[i].y(), 0.0) << "particle " << i << " starts below the ground";
    w.inv_mass[i] = 0;
    w.v[i] = Vec3d::Zero();
  }
  const test::StressOutcome sweeps = test::run_stress(w, 10);
  EXPECT_TRUE(sweeps.finite);
  w.physics.solver = Physics::Solver::Direct;
  const test::StressOutcome direct = test::run_stress(w, 10);
  std::printf("sweeps: max KE %.3g J; direct: max KE %.3g J, finite %d, trouble: %s\n", sweeps.max_kinetic, direct.max_kinetic,
              direct.finite, direct.trouble.c_str());
  EXPECT_TRUE(direct.finite);
  EXPECT_NE(direct.trouble.find("solved again from their prediction by the Gauss-Seidel sweeps"), std::string::npos) << direct.trouble;
  EXPECT_LE(direct.max_kinetic, 2 * sweeps.max_kinetic);
}

// Edge contacts under the direct solve (xpbd.cpp, direct_edge_pass: body_contact.cpp's edge rule
// after the solve, without friction): the crossed bars, whose edges meet with no vertex near, hold
// as under the sweeps (test::expect_crossed_edges_hold: no vertex inside, the deepest edge
// crossing at most v h, the upper bar no longer approaching). Before, the direct solve tested
// vertices only and the edges passed through until vertices met, 5 cm in.
TEST(XpbdDirect, CrossedEdgesDoNotPassThrough) {
  test::expect_crossed_edges_hold(
      [](const SoftBodyWorld& w) {
        SoftBodyWorld d = w;
        d.physics.solver = Physics::Solver::Direct;
        return std::make_unique<ref::ReferenceSimulation>(d);
      },
      "direct");
}

// Attachments as rows (direct.cpp, "Attachments between bodies"): conform::attached_chain_world, a
// tet 10⁶ times denser (corner mass M = 4.2e4 kg) hung by its corners from a light tet (m = 0.042
// kg), itself hung from a pinned one, every attachment of compliance α = 1e-9 m/N, damping 5/s,
// 10 s at 10 substeps. At rest the light tet's attachments carry (m + M) g and the heavy one's M g,
// so the sags are α (m + M) g and α M g (4.1e-4 m), with no h in them: the rows are linear, so a
// Gauss–Newton step is implicit Euler exactly, whose static state is the physical one (as the chain
// of HangingChainHasNoLag), and α̃ = α/h² = 3.6e-4 is above the floor δ (w_p + w_corner) = 2.4e-8.
// The tets' own rigid rows carry no load at rest (every corner hangs alike). Left after 10 s at
// 5/s: e^-25 of 4e-4 m, 5e-15 m; each solve's rounding, cond · u · |Δx| ≈ 4e10 · 1.1e-16 · g h² =
// 1.2e-10 m before the iterative refinement, is not carried from substep to substep at rest: asserted
// to 1e-9 m. The sweeps on the same world hand the heavy tet's corrections almost wholly to the
// light one (w_M / (w_M + w_m) = 1e-6), so they settle where the heavy tet has fallen a long way
// past its sag (asserted: more than 1000 times the two sags; measured 13.9 m, the light tet's
// attachments stretched by the lag of MassRatioMillionChain, w_m M g h² a substep).
TEST(XpbdDirect, HeavyTetHungFromALightOneHangsByAlphaMG) {
  const double alpha = 1e-9, ratio = 1e6, m = conform::attached_tet_corner_mass(), M = ratio * m;
  SoftBodyWorld w = conform::attached_chain_world(alpha, ratio);
  w.physics.damping = 5;
  ASSERT_EQ(w.attachments.size(), 8u);
  const double sag[2] = {alpha * (m + M) * kG, alpha * M * kG};
  auto offsets = [&](const SoftBodyWorld& world) {
    ref::ReferenceSimulation sim(world);
    for (int f = 0; f < 600; ++f) sim.step_frame();
    return conform::attached_chain_offsets(sim.state());
  };
  const std::array<Vec3d, 8> got = offsets(direct(w));
  double worst = 0;
  for (std::size_t j = 0; j < 8; ++j) {
    const Vec3d want(0, -sag[j / 4], 0);
    EXPECT_NEAR((got[j] - want).norm(), 0, 1e-9) << "body " << j / 4 + 1 << ", corner " << j % 4;
    worst = std::max(worst, (got[j] - want).norm());
  }
  const std::array<Vec3d, 8> swept = offsets(w);
  EXPECT_GT(-(swept[0] + swept[4]).y(), 1000 * (sag[0] + sag[1])) << "the sweeps' lag";
  std::printf("direct, heavy tet hung by attachments: worst offset from alpha M g %.3g m (sag %.3g m); the sweeps: %.3g m, %.3g m\n",
              worst, sag[1], -swept[0].y(), -swept[4].y());
}

// Found with tests/apps/simulate/glued_direct.json (a half-size bunny 1000 times denser attached by
// its head inside a bunny hung by its ears, physics.solver direct, body contacts): the edge pass
// after the solve (direct_edge_pass) took the tied pair, which overlaps where it is tied, and pushed
// its edges apart against the attachment rows. 7 of the first frame's 10 solves then raised their
// rows' residual (trouble() from frame 1), and the sweeps that took those substeps again tore the
// bunnies (over 3 frames: widest gap 0.035 m, edge strain 7.3; at equal densities 4.8e3 J and edge
// strain 14.6 within 60 frames). The pass now leaves tied pairs out, as the rows' search and the
// sweeps' pass do: no trouble, and the ties hold (measured over 3 frames: widest gap 9.4e-9 m,
// worst edge strain 0.0048; asserted below 1e-6 m and 0.05).
TEST(XpbdDirect, TiedBodiesGetNoEdgeContacts) {
  const SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/tests/apps/simulate/glued_direct.json"));
  ASSERT_EQ(w.physics.solver, Physics::Solver::Direct);
  ASSERT_TRUE(w.physics.body_contacts && w.physics.edge_contacts);
  ASSERT_EQ(w.attachments.size(), 41u);
  ref::ReferenceSimulation sim(w);
  double gap = 0, strain = 0;
  for (int f = 1; f <= 3; ++f) {
    sim.step_frame();
    EXPECT_EQ(sim.trouble(), "") << "frame " << f;
    const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
    gap = std::max(gap, d.max_attachment_gap);
    strain = std::max(strain, d.max_edge_strain);
  }
  EXPECT_LT(gap, 1e-6);
  EXPECT_LT(strain, 0.05);
  std::printf("glued bunnies under the direct solve, 3 frames: widest gap %.3g m, worst edge strain %.3g\n", gap, strain);
}

// A body hung by two vertices: fixtures/scenes/bunny-glued.json with the small bunny 15 cm lower, so
// that only 2 of its ear-tip vertices lie inside the hung bunny and are tied (compliance 0). Those
// two carry its whole weight M g through the edges around them. The sweeps hand each substep's
// gravity step to the ties one sweep late, and the lag piles up along the body (the mass-ratio
// chain's): its edge strain passes 1 within 8 frames (measured 1.005 at frame 8, 5.8 by frame 20).
// The direct solve has no lag: an edge can at most carry the whole weight, suddenly applied, so its
// strain is below 2 α M g / l_min (α the edge compliance, l_min the shortest rest length; twice the
// static stretch, the overshoot of a suddenly loaded undamped spring). Measured 0.0034 over 8 frames.
TEST(XpbdDirect, BodyHungByTwoVerticesKeepsItsShape) {
  nlohmann::json scene = nlohmann::json::parse(std::ifstream(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  scene["bodies"][1]["translate"] = {0, 0.5, 0};
  for (auto& b : scene["bodies"]) b["mesh"] = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse.node";
  SoftBodyWorld w = build_world(parse_scene(scene.dump(), "few.json"));
  ASSERT_EQ(w.attachments.size(), 2u);
  const SoftBodyRange& hung = w.bodies[1];
  double M = 0, l_min = kInf;
  for (int i = hung.vertex_begin; i < hung.vertex_end; ++i) M += 1 / w.inv_mass[static_cast<std::size_t>(i)];
  for (int e = hung.edge_begin; e < hung.edge_end; ++e) l_min = std::min(l_min, w.edge_rest[static_cast<std::size_t>(e)]);
  const double bound = 2 * w.edge_compliance[static_cast<std::size_t>(hung.edge_begin)] * M * kG / l_min;
  auto worst_strain = [&](const SoftBodyWorld& world) {
    ref::ReferenceSimulation sim(world);
    double worst = 0;
    for (int f = 1; f <= 8; ++f) {
      sim.step_frame();
      worst = std::max(worst, diagnose(world, sim.state(), f, f * world.physics.dt).max_edge_strain);
    }
    return worst;
  };
  const double direct_strain = worst_strain(direct(w)), swept = worst_strain(w);
  EXPECT_LT(direct_strain, bound);
  EXPECT_GT(swept, 0.5) << "the sweeps' lag";
  std::printf("body hung by 2 vertices, 8 frames: worst edge strain %.3g under the direct solve (bound %.3g: M %.3g kg, "
              "l_min %.3g m), %.3g under the sweeps\n",
              direct_strain, bound, M, l_min, swept);
}

// HeavyTetHungFromALightOneHangsByAlphaMG over random mass ratios, compliances and substeps: the
// chain of attached_chain_world with body 2 `ratio` times denser (10⁻⁶ … 10⁶), each attachment's
// compliance either 0 or the one that gives the upper tie a sag s of 1e-5 … 1e-3 m, 5, 10 or 20
// substeps, 1 or 2 iterations, damping 20/s, 2 s. The static state is the closed form with each
// row's effective compliance α_eff = h² max(α/h², δ Σ w |∇C|²) (direct.cpp's floor, δ = 1e-9;
// Σ w |∇C|² = w_m for body 1's ties, w_M + w_m for body 2's): α_eff (m + M) g and α_eff M g. Left
// after 2 s at 20/s: e^-20 of the sag (2e-12 m at most, less with implicit Euler's own damping);
// each solve's rounding, cond · u · g h² (cond ≤ 4e10 as in the unit test, h ≤ 1/300 s) ≤ 5e-10 m,
// not carried from substep to substep at rest: asserted to 1e-9 m plus 1e-6 of the sag (the floor's
// own rounding).
RC_GTEST_PROP(XpbdDirect, AttachedChainSettlesAtItsClosedFormForAnyMassRatio, ()) {
  const double ratio = *rc::gen::element(1e-6, 1e-3, 1.0, 1e3, 1e6);
  const bool rigid = *rc::gen::element(false, true);
  const double s = *rc::gen::element(1e-5, 1e-4, 1e-3);
  const int substeps = *rc::gen::element(5, 10, 20), iterations = *rc::gen::element(1, 2);
  const double m = conform::attached_tet_corner_mass(), M = ratio * m;
  const double alpha = rigid ? 0.0 : s / ((m + M) * kG);  // body 1's sag s, body 2's s M / (m + M)
  RC_LOG() << "ratio " << ratio << ", alpha " << alpha << ", " << substeps << " x " << iterations << "\n";
  SoftBodyWorld w = direct(conform::attached_chain_world(alpha, ratio));
  w.physics.damping = 20;
  w.physics.substeps = substeps;
  w.physics.iterations = iterations;
  const double h = w.physics.dt / substeps;
  auto effective = [&](double W) { return h * h * std::max(alpha / (h * h), 1e-9 * W); };
  const double sag[2] = {effective(1 / m) * (m + M) * kG, effective(1 / M + 1 / m) * M * kG};
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 120; ++f) sim.step_frame();
  RC_ASSERT(sim.trouble().empty());
  const std::array<Vec3d, 8> d = conform::attached_chain_offsets(sim.state());
  for (std::size_t j = 0; j < 8; ++j) {
    RC_LOG() << "body " << j / 4 + 1 << " corner " << j % 4 << ": " << d[j].transpose() << " against sag " << sag[j / 4] << "\n";
    RC_ASSERT((d[j] - Vec3d(0, -sag[j / 4], 0)).norm() <= 1e-9 + 1e-6 * sag[j / 4]);
  }
}
