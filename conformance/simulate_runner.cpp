// The simulate cases: a scenario with a closed form (or an invariant) built as a SoftBodyWorld,
// stepped by one backend, and its error measured. The scenarios are the physics tests of
// tests/reference/xpbd_test.cpp in the form every backend can run (only step_frame and state):
//   hanging_chain         |e / (α g m N(N+1)/2 + g h² N(N−1)/2) − 1|: the static elongation
//                         against the closed form with XPBD's one-sweep lag (N = 10, h = 1/600 s)
//   spring_period         |T/T0 − 1 − (ωh)²/3|: the period against implicit Euler's (ω = 10 rad/s)
//   incline_friction      |s/s* − 1|: the distance slid down a 30° SDF plane in 1 s (μ_s 0.5,
//                         μ_d 0.3) against s*, the sweeps' friction law's (incline_slide_of_sweeps)
//   free_flight_momentum  |P − P0 − M g t| / (Σ m|v0| + M g t): a bunny with random velocities
//   bunny_drop_volume     max over frames of |V/V0 − 1|: the coarse bunny dropped 0.5 m with
//                         compliance 0, 40 substeps × 4 iterations (the 0.1%)
//   resting_bunny         the kinetic energy (J) after 5 s on the ground, damping 5/s
// and three stress cases (tests/reference/xpbd_test.cpp derives each):
//   mass_ratio_chain      max over springs of |s_j − (α g M_j + g h² (w_{j+1} M_j − 1))| (m): a
//                         chain of 1 t and 1 g alternating, 1000 substeps, against Gauss–Seidel's
//                         closed-form fixed point
//   time_step_recovery    a bunny dropped 0.5 m with a frame 10x too long (10 s), then 10 s at the
//                         normal step in free space (damping 2/s): the recovery error below
//   time_step_recovery_high  the same from 2 m up, held to finiteness only: the oversized phase
//                         can leave tets inverted (reference 18, float 617), whose energy with
//                         compliance 0 has no bound, so neither phase has one; it needs the
//                         inversion recovery of reference/xpbd/xpbd.cpp (step 2b)
//   mirrored_rigid_recovery  the mirrored bunny with both compliances 0, 10 s, no gravity, damping
//                         2/s: the recovery error below, no energy bound (the mirror's energy has
//                         none with compliance 0); it needs the inversion recovery too
//   mirrored_recovery     a mirrored bunny (every tet inverted) with compliances 1e-5 m/N and
//                         1e-10 m⁵/N, 5 s, no gravity, damping 2/s: the recovery error below
// and two for physics.solver direct (reference/xpbd/direct.cpp; the other backends refuse it, SKIP):
//   mass_ratio_chain_direct  the same chain at 10 substeps: max over springs of |s_j − α g M_j| (m),
//                         the physical elongation (the direct solve has no lag)
//   alternating_bunny_direct  the coarse bunny (compliance 0) with masses alternating 1 t / 1 g,
//                         dropped 5 cm, 0.75 s at 10 substeps: the recovery error below, held to the
//                         gravity supply, 1 if a tet inverted in any frame (the sweeps: 523)
//   stiff_neo_hookean_direct  a Neo-Hookean bar (E 1e7 Pa, stiffness number 3.3) hanging from its
//                         pinned top, released, 5 s at 10 substeps without damping: the most its
//                         kinetic energy exceeded the potential energy released (J, 0 when never;
//                         the sweeps gain 1.6e4 J here)
// and two of body against body (physics.body_contacts):
//   bunny_on_slab         the bunny dropped 0.1 m onto a slab lying on the ground, 3 s: the deepest
//                         vertex of one body left inside the other at the end (m,
//                         BodyContacts::overlap), infinite unless the bunny's lowest point is within
//                         1 cm of the slab's top (it rests on it)
//   head_on_collision     two bunnies thrown at each other in zero gravity (±1 m/s along x, ∓0.5
//                         m/s along y, friction 0.5/0.3), 1.5 s: the largest |P| over the frames
//                         relative to Σ m |v0| (P0 = 0), infinite unless they met (some frame had
//                         contacts) and ended apart (no vertex of one inside the other, no tet
//                         inverted): tests/reference/xpbd_test.cpp, HeadOnCollisionConservesMomentum
// and two of friction on a body of many particles (the block of block_on_incline_world):
//   block_friction_iterations  tan θ 0.7 (above μ_s), 0.5 s at 10 substeps × 1, 4 and 16 iterations:
//                         the spread of the three slides relative to Coulomb's ½ a t²
//                         (tests/reference/xpbd_test.cpp, BlockOnAnInclineFrictionDoesNotGrowWith-
//                         Iterations; before its fix 0.52)
//   block_static_friction  tan θ 0.4 (below μ_s), 1 s at 10 × 4: how far it slid (m)
// and one of the scene format's pins:
//   pinned_hang           fixtures/scenes/bunny-hang.json (the bunny hung by the 11 vertices of its
//                         ears, damping 2/s), 3 s: the most any pinned vertex moved in any frame (m)
//   spinning_pins         fixtures/scenes/bunny-spin.json (the same ears turned about the vertical at
//                         2 rad/s: a moving pin group), 3 s: the most any pinned vertex was off its
//                         path (core/xpbd.h pin_path at t = n h after n substeps) in any frame (m)
//   shaken_pins           fixtures/scenes/bunny-shake.json (the bunny's feet shaken along x at 2 Hz,
//                         5 cm: an oscillating pin group), 3 s: the same measure
//   keyframed_pins        fixtures/scenes/bunny-carry.json (the ears lifted and turned a quarter turn
//                         in 1 s, carried 0.4 m in the next, then held: keyframes), 3 s: the same measure
// and one of attachments between bodies:
//   attached_tet          a tet hung by its four corners from a pinned copy of itself, each
//                         attachment of compliance 1e-4 m/N, damping 5/s, 10 s: the largest
//                         |(x_hung − x_pinned) − (0, −α m g, 0)| over the corners relative to α m g
//                         (the fixed point of the substep map: tests/reference/xpbd_test.cpp,
//                         AttachedTetHangsByAlphaMG)
//   attached_heavy_direct  attached_chain_world: a tet 10⁶ times denser hung by its corners from the
//                         tet of attached_tet (compliance 1e-9 m/N each), physics.solver direct, damping
//                         5/s, 10 s: the largest offset of a corner from its closed-form sag, relative to
//                         it (the sweeps' corrections go almost wholly to the light tet)
// The recovery error is max(max edge strain, |V/V0 − 1|) at the end, 1 when any tet is still
// inverted, and infinite when a particle went non-finite or the kinetic energy passed its bound
// (the energy gravity can supply; the mirror's elastic energy).
// A backend that cannot build the scenario (Bullet: Neo-Hookean bodies, SDF objects it has no
// shape for) is a SKIP with its reason; a backend without a stated tolerance is run and its value
// reported as a SKIP.
#include <chrono>
#include <cstdio>
#include <cmath>
#include <random>

#include "conformance/conformance.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "reference/xpbd/body_contact.h"

namespace softmarch::conform {

namespace {

constexpr double kG = 9.81;

std::string bunny_path() { return std::string(SOFTMARCH_FIXTURES_DIR) + "/bodies/bunny-coarse"; }

SoftBodyWorld bunny(double y_lowest, double edge_compliance, double volume_compliance, double mu) {
  SoftBodyWorld w;
  const TetMesh mesh = io::read_tetgen(bunny_path());
  double ymin = kInf;
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  Body b;
  b.mesh = bunny_path();
  b.translate = Vec3d(0, y_lowest - ymin, 0);
  b.edge_compliance = edge_compliance;
  b.volume_compliance = volume_compliance;
  b.static_friction = mu;
  b.dynamic_friction = mu;
  add_body(w, mesh, b, "/bodies/0");
  return w;
}

struct Scenario {
  SoftBodyWorld world;
  int frames = 0;
  std::string note;
  SoftBodyWorld second;  // time_step_recovery: the world of the second phase (its x, v replaced)
  bool bounded = true;  // time_step_recovery: both phases held to the gravity supply
};

// Reflects every vertex through the plane x = mean x: each tet inverted, each edge at rest.
void mirror(SoftBodyWorld& w) {
  double cx = 0;
  for (const auto& p : w.x) cx += p.x() / static_cast<double>(w.x.size());
  for (auto& p : w.x) p.x() = 2 * cx - p.x();
}

double gravity_supply(const SoftBodyWorld& w) {
  double e = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i)
    if (w.inv_mass[i] > 0) e += kG * (w.x[i].y() - w.physics.ground_height.value_or(0)) / w.inv_mass[i];
  return e;
}

// The recovery error of the header, over `frames` frames of `sim` on world w.
double recovery_error(const SoftBodyWorld& w, Simulation& sim, int frames, double energy_bound) {
  FrameDiagnostics d;
  for (int f = 1; f <= frames; ++f) {
    sim.step_frame();
    d = diagnose(w, sim.state(), f, f * w.physics.dt);
    if (d.non_finite || d.kinetic_energy > energy_bound) return kInf;
  }
  if (d.inverted_tets > 0) return 1;
  return std::max(d.max_edge_strain, std::abs(d.volume_ratio - 1));
}

Scenario build(const std::string& name) {
  Scenario s;
  if (name == "hanging_chain") {
    const int n = 10;
    for (int i = 0; i <= n; ++i) {
      s.world.x.emplace_back(0, -i * 0.1, 0);
      s.world.v.emplace_back(0, 0, 0);
      s.world.inv_mass.push_back(i == 0 ? 0.0 : 10.0);
    }
    for (int i = 0; i < n; ++i) {
      s.world.edges.push_back({i, i + 1});
      s.world.edge_rest.push_back(0.1);
      s.world.edge_compliance.push_back(1e-3);
    }
    s.world.physics.damping = 4;
    s.frames = 600;
  } else if (name == "spring_period") {
    s.world.x = {Vec3d(0, 0, 0), Vec3d(1.01, 0, 0)};
    s.world.v = {Vec3d::Zero(), Vec3d::Zero()};
    s.world.inv_mass = {0, 1};
    s.world.edges = {{0, 1}};
    s.world.edge_rest = {1.0};
    s.world.edge_compliance = {0.01};
    s.world.physics.gravity = Vec3d::Zero();
    s.world.physics.dt = 1.0 / 600;  // one substep per frame, so every substep is observed
    s.world.physics.substeps = 1;
    s.frames = 6000;
  } else if (name == "incline_friction") {
    const double theta = 30 * kPi / 180;
    s.world.x = {Vec3d::Zero()};
    s.world.v = {Vec3d::Zero()};
    s.world.inv_mass = {1.0};
    SoftBodyRange r;
    r.vertex_end = 1;
    r.static_friction = 0.5;
    r.dynamic_friction = 0.3;
    s.world.bodies.push_back(r);
    SdfNode plane;
    plane.kind = SdfKind::Plane;
    plane.normal = Vec3d(-std::sin(theta), std::cos(theta), 0);
    s.world.sdf = plane;
    s.frames = 60;
  } else if (name == "free_flight_momentum") {
    s.world = bunny(1.0, 1e-4, 1e-9, 0);
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-1, 1);
    for (auto& v : s.world.v) v = Vec3d(u(rng), u(rng), u(rng));
    s.frames = 60;
    s.note = "seed 42";
  } else if (name == "bunny_drop_volume") {
    s.world = bunny(0.5, 0, 0, 0);
    s.world.physics.ground_height = 0;
    s.world.physics.substeps = 40;
    s.world.physics.iterations = 4;
    s.frames = 120;
  } else if (name == "alternating_bunny_direct") {
    s.world = bunny(0.05, 0, 0, 0);
    for (std::size_t i = 0; i < s.world.inv_mass.size(); ++i) s.world.inv_mass[i] = (i % 2) ? 1e3 : 1e-3;
    s.world.physics.ground_height = 0;
    s.world.physics.solver = Physics::Solver::Direct;
    s.frames = 45;
  } else if (name == "mass_ratio_chain" || name == "mass_ratio_chain_direct") {
    const int n = 10;
    for (int i = 0; i <= n; ++i) {
      s.world.x.emplace_back(0, -i * 0.1, 0);
      s.world.v.emplace_back(0, 0, 0);
      s.world.inv_mass.push_back(i == 0 ? 0.0 : (i % 2) ? 1e3 : 1e-3);
    }
    for (int i = 0; i < n; ++i) {
      s.world.edges.push_back({i, i + 1});
      s.world.edge_rest.push_back(0.1);
      s.world.edge_compliance.push_back(1e-6);
    }
    s.world.physics.damping = 4;
    s.world.physics.substeps = name == "mass_ratio_chain" ? 1000 : 10;
    if (name == "mass_ratio_chain_direct") s.world.physics.solver = Physics::Solver::Direct;
    s.frames = 600;
  } else if (name == "time_step_recovery" || name == "time_step_recovery_high") {
    const bool high = name == "time_step_recovery_high";
    s.world = bunny(high ? 2.0 : 0.505, 0, 0, 0);  // as in the tests
    s.bounded = !high;
    s.world.physics.ground_height = 0;
    s.world.physics.dt = 10.0 / 60;
    s.frames = 60;  // then 600 at the normal step (run_simulate_case)
    s.second = s.world;
    s.second.physics.dt = 1.0 / 60;
    s.second.physics.damping = 2;
    s.second.physics.gravity = Vec3d::Zero();
    s.second.physics.ground_height.reset();
  } else if (name == "mirrored_recovery" || name == "mirrored_rigid_recovery") {
    const bool rigid = name == "mirrored_rigid_recovery";
    s.world = rigid ? bunny(0.0, 0, 0, 0) : bunny(0.0, 1e-5, 1e-10, 0);
    mirror(s.world);
    s.world.physics.gravity = Vec3d::Zero();
    s.world.physics.damping = 2;
    s.frames = rigid ? 600 : 300;
  } else if (name == "stiff_neo_hookean_direct") {
    // A Neo-Hookean bar (1 × 10 × 1 cells of 0.1 m, E 1e7 Pa, ν 0.3, 1000 kg/m³) hanging from its
    // pinned top face, released from rest without damping, 5 s at 10 substeps, direct solve.
    Body b;
    b.mesh = "bar";
    b.density = 1000;
    b.young_modulus = 1e7;
    b.poisson_ratio = 0.3;
    s.world.physics.damping = 0;
    s.world.physics.solver = Physics::Solver::Direct;
    add_body(s.world, grid_tet_mesh(1, 10, 1, 0.1), b, "/bodies/0");
    for (std::size_t i = 0; i < s.world.x.size(); ++i)
      if (s.world.x[i].y() == 0) s.world.inv_mass[i] = 0;
    s.frames = 300;
    char note[64];
    std::snprintf(note, sizeof note, "stiffness number %.3g", neo_hookean_stiffness(s.world).number);
    s.note = note;
  } else if (name == "block_friction_iterations") {
    s.world = block_on_incline_world(0.7, 1);
    s.frames = 30;
  } else if (name == "block_static_friction") {
    s.world = block_on_incline_world(0.4, 4);
    s.frames = 60;
  } else if (name == "pinned_hang") {
    // Through the scene format: the body's "pin" box (core/xpbd.cpp, pin).
    s.world = build_world(load_scene(std::string(SOFTMARCH_FIXTURES_DIR) + "/scenes/bunny-hang.json"));
    s.frames = 180;
  } else if (name == "spinning_pins" || name == "shaken_pins" || name == "keyframed_pins") {
    const char* scene = name == "spinning_pins" ? "/scenes/bunny-spin.json"
                        : name == "shaken_pins" ? "/scenes/bunny-shake.json"
                                                : "/scenes/bunny-carry.json";
    s.world = build_world(load_scene(std::string(SOFTMARCH_FIXTURES_DIR) + scene));
    s.frames = 180;
  } else if (name == "attached_tet") {
    s.world = attached_tet_world(1e-4);
    s.world.physics.damping = 5;
    s.frames = 600;
  } else if (name == "attached_heavy_direct") {
    s.world = attached_chain_world(1e-9, 1e6);
    s.world.physics.damping = 5;
    s.world.physics.solver = Physics::Solver::Direct;
    s.frames = 600;
  } else if (name == "bunny_on_slab") {
    s.world = bunny_on_slab_world(bunny_path(), 0.1);
    s.frames = 180;
  } else if (name == "head_on_collision") {
    s.world = head_on_collision_world(bunny_path(), true);
    s.frames = 90;
  } else if (name == "resting_bunny") {
    s.world = bunny(0.0, 0, 0, 0.8);
    s.world.bodies[0].dynamic_friction = 0.5;
    s.world.physics.ground_height = 0;
    s.world.physics.damping = 5;
    s.frames = 300;
  }
  return s;
}

double mass_of(const SoftBodyWorld& w) {
  double m = 0;
  for (double wi : w.inv_mass) m += wi > 0 ? 1 / wi : 0;
  return m;
}

// Steps the scenario and returns its error measure.
double measure(const std::string& name, const Scenario& s, Simulation& sim) {
  const SoftBodyWorld& w = s.world;
  const double h = w.physics.dt / w.physics.substeps;
  if (name == "hanging_chain") {
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const int n = 10;
    const double e = -sim.state().x.back().y() - n * 0.1;
    const double closed = 1e-3 * kG * 0.1 * n * (n + 1) / 2 + kG * h * h * n * (n - 1) / 2;
    return std::abs(e / closed - 1);
  }
  if (name == "spring_period") {
    std::vector<double> crossings;
    double prev = 0.01, t = 0;
    for (int f = 0; f < s.frames && crossings.size() < 21; ++f) {
      sim.step_frame();
      t += w.physics.dt;
      const double u = sim.state().x[1].x() - 1.0;
      if ((prev > 0) != (u > 0)) crossings.push_back(t - w.physics.dt * u / (u - prev));
      prev = u;
    }
    if (crossings.size() < 21) return kInf;
    const double period = 2 * (crossings.back() - crossings.front()) / 20, omega = 10, z = omega * h;
    return std::abs(period / (2 * kPi / omega) - 1 - z * z / 3);
  }
  if (name == "incline_friction") {
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const double theta = 30 * kPi / 180;
    const double closed = incline_slide_of_sweeps(theta, 0.5, 0.3, h, s.frames * w.physics.substeps);
    return std::abs(sim.state().x[0].dot(Vec3d(-std::cos(theta), -std::sin(theta), 0)) / closed - 1);
  }
  if (name == "free_flight_momentum") {
    const double M = mass_of(w);
    Vec3d p0 = Vec3d::Zero();
    double scale = 0;
    for (std::size_t i = 0; i < w.x.size(); ++i) {
      p0 += w.v[i] / w.inv_mass[i];
      scale += w.v[i].norm() / w.inv_mass[i];
    }
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const double t = s.frames * w.physics.dt;
    const FrameDiagnostics d = diagnose(w, sim.state(), s.frames, t);
    return (d.momentum - p0 - M * w.physics.gravity * t).norm() / (scale + M * kG * t);
  }
  if (name == "pinned_hang") {
    double moved = 0;
    for (int f = 0; f < s.frames; ++f) {
      sim.step_frame();
      for (std::size_t i = 0; i < w.x.size(); ++i) {
        if (!sim.state().x[i].allFinite()) return kInf;
        if (w.inv_mass[i] == 0) moved = std::max(moved, (sim.state().x[i] - w.x[i]).cwiseAbs().maxCoeff());
      }
    }
    return moved;
  }
  if (name == "spinning_pins" || name == "shaken_pins" || name == "keyframed_pins") {
    double off = 0;
    const double sub = w.physics.dt / w.physics.substeps;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      const double t = static_cast<double>(static_cast<long long>(f) * w.physics.substeps) * sub;
      const SimState st = sim.state();
      for (const PinMotion& m : w.pin_motions)
        for (int i : m.particles) {
          const auto k = static_cast<std::size_t>(i);
          if (!st.x[k].allFinite()) return kInf;
          off = std::max(off, (st.x[k] - pin_path(m, w.x[k], t)).cwiseAbs().maxCoeff());
        }
    }
    return w.pin_motions.empty() ? kInf : off;
  }
  if (name == "attached_tet") {
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const double sag = w.attachments[0].compliance * attached_tet_corner_mass() * kG;
    double worst = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const Vec3d d = sim.state().x[4 + k] - sim.state().x[k];
      if (!d.allFinite()) return kInf;
      worst = std::max(worst, (d - Vec3d(0, -sag, 0)).norm() / sag);
    }
    return worst;
  }
  if (name == "attached_heavy_direct") {
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const double alpha = w.attachments[0].compliance, m = attached_tet_corner_mass(), ratio = 1e6;
    const double sag[2] = {alpha * (1 + ratio) * m * kG, alpha * ratio * m * kG};  // body 1 below 0, body 2 below 1
    double worst = 0;
    const std::array<Vec3d, 8> d = attached_chain_offsets(sim.state());
    for (std::size_t j = 0; j < 8; ++j) {
      if (!d[j].allFinite()) return kInf;
      worst = std::max(worst, (d[j] - Vec3d(0, -sag[j / 4], 0)).norm() / sag[j / 4]);
    }
    return worst;
  }
  if (name == "block_static_friction") {
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    double shift = 0;
    for (std::size_t i = 0; i < w.x.size(); ++i) shift += (sim.state().x[i].x() - w.x[i].x()) / static_cast<double>(w.x.size());
    return std::abs(shift);
  }
  if (name == "bunny_drop_volume") {
    double worst = 0;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
      if (d.non_finite) return kInf;
      worst = std::max(worst, std::abs(d.volume_ratio - 1));
    }
    return worst;
  }
  if (name == "alternating_bunny_direct") {
    const double bound = gravity_supply(w);
    FrameDiagnostics d;
    bool inverted = false;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      d = diagnose(w, sim.state(), f, f * w.physics.dt);
      if (d.non_finite || d.kinetic_energy > bound) return kInf;
      inverted = inverted || d.inverted_tets > 0;
    }
    return inverted ? 1 : std::max(d.max_edge_strain, std::abs(d.volume_ratio - 1));
  }
  if (name == "mass_ratio_chain" || name == "mass_ratio_chain_direct") {
    const bool lag = name == "mass_ratio_chain";
    for (int f = 0; f < s.frames; ++f) sim.step_frame();
    const std::vector<Vec3d> x = sim.state().x;
    double worst = 0;
    for (std::size_t j = 0; j + 1 < x.size(); ++j) {
      double M = 0;
      for (std::size_t k = j + 1; k < x.size(); ++k) M += 1 / w.inv_mass[k];
      const double closed = 1e-6 * kG * M + (lag ? kG * h * h * (w.inv_mass[j + 1] * M - 1) : 0.0);
      const double got = (x[j] - x[j + 1]).norm() - 0.1;
      worst = std::max(worst, std::isfinite(got) ? std::abs(got - closed) : kInf);
    }
    return worst;
  }
  if (name == "stiff_neo_hookean_direct") {
    // Released from rest, a dissipative step never has more kinetic energy than the potential
    // energy it has released: the most KE − g Σ m (y0 − y) over the frames, 0 when never above.
    auto height = [&](const std::vector<Vec3d>& x) {
      double y = 0;
      for (std::size_t i = 0; i < x.size(); ++i)
        if (w.inv_mass[i] > 0) y += x[i].y() / w.inv_mass[i];
      return y;
    };
    const double y0 = height(w.x);
    double gain = 0;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
      if (d.non_finite) return kInf;
      gain = std::max(gain, d.kinetic_energy - kG * (y0 - height(sim.state().x)));
    }
    return gain;
  }
  if (name == "bunny_on_slab") {
    FrameDiagnostics d;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      d = diagnose(w, sim.state(), f, f * w.physics.dt);
      if (d.non_finite) return kInf;
    }
    const std::vector<Vec3d> x = sim.state().x;
    double lowest = kInf;
    for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) lowest = std::min(lowest, x[static_cast<std::size_t>(i)].y());
    if (!(std::abs(lowest - 0.2) <= 0.01)) return kInf;  // fell into the slab or through it, or bounced off
    return ref::BodyContacts(w).overlap(x.data()).max_depth;
  }
  if (name == "head_on_collision") {
    double scale = 0, worst = 0;
    for (std::size_t i = 0; i < w.x.size(); ++i) scale += w.v[i].norm() / w.inv_mass[i];
    bool met = false;
    FrameDiagnostics d;
    for (int f = 1; f <= s.frames; ++f) {
      sim.step_frame();
      d = diagnose(w, sim.state(), f, f * w.physics.dt);
      if (d.non_finite) return kInf;
      met = met || d.contacts > 0;
      worst = std::max(worst, d.momentum.norm() / scale);
    }
    if (!met || d.inverted_tets > 0 || ref::BodyContacts(w).overlap(sim.state().x.data()).vertices > 0) return kInf;
    return worst;
  }
  if (name == "mirrored_rigid_recovery") return recovery_error(w, sim, s.frames, kInf);
  if (name == "mirrored_recovery") {
    double U0 = 0;
    for (std::size_t t = 0; t < w.tets.size(); ++t) U0 += 2 * w.tet_rest_volume[t] * w.tet_rest_volume[t] / w.volume_compliance[t];
    return recovery_error(w, sim, s.frames, U0);
  }
  // resting_bunny
  for (int f = 0; f < s.frames; ++f) sim.step_frame();
  return diagnose(w, sim.state(), s.frames, s.frames * w.physics.dt).kinetic_energy;
}

}  // namespace

SoftBodyWorld bunny_on_slab_world(const std::string& bunny, double gap) {
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  w.physics.damping = 2;
  w.physics.body_contacts = true;
  Body slab;
  slab.mesh = "slab";
  slab.translate = Vec3d(-0.6, 0.2, -0.6);
  slab.edge_compliance = 1e-6;
  slab.volume_compliance = 0;
  slab.static_friction = 0.5;
  slab.dynamic_friction = 0.3;
  add_body(w, grid_tet_mesh(12, 2, 12, 0.1), slab, "/bodies/0");
  const TetMesh mesh = io::read_tetgen(bunny);
  double ymin = kInf;
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  Body b;
  b.mesh = bunny;
  b.translate = Vec3d(0, 0.2 + gap - ymin, 0);
  b.edge_compliance = 1e-6;
  b.volume_compliance = 0;
  add_body(w, mesh, b, "/bodies/1");
  return w;
}

SoftBodyWorld lifted_slab_world(const std::string& bunny) {
  SoftBodyWorld w = conform::bunny_on_slab_world(bunny, 0.001);
  w.physics.ground_height.reset();
  PinMotion lift;
  lift.velocity = Vec3d(0, 0.5, 0);
  for (int i = w.bodies[0].vertex_begin; i < w.bodies[0].vertex_end; ++i) {
    lift.particles.push_back(i);
    w.inv_mass[static_cast<std::size_t>(i)] = 0;
    w.v[static_cast<std::size_t>(i)] = lift.velocity;
  }
  w.pin_motions = {lift};
  return w;
}

namespace {
// A one-tet body whose four corners are attached to body `to` with compliance `alpha`.
Body tet_tied_by_its_corners(int to, double alpha, const std::string& pointer) {
  Body b;
  b.mesh = "tet";
  Body::AttachGroup g;
  g.vertices = {0, 1, 2, 3};
  g.pointer = pointer + "/attach";
  g.to = to;
  g.compliance = alpha;
  b.attach.push_back(g);
  return b;
}
}  // namespace

SoftBodyWorld attached_tet_world(double alpha) {
  TetMesh tet;
  tet.vertices = {Vec3d(0, 0, 0), Vec3d(0.1, 0, 0), Vec3d(0, 0.1, 0), Vec3d(0, 0, 0.1)};
  tet.tets = {{0, 1, 2, 3}};
  if (tet.tet_volume(0) < 0) std::swap(tet.tets[0][1], tet.tets[0][2]);
  SoftBodyWorld w;
  Body fixed;
  fixed.mesh = "tet";
  Body::PinGroup all;
  all.vertices = {0, 1, 2, 3};
  all.pointer = "/bodies/0/pin";
  fixed.pins.push_back(all);
  add_body(w, tet, fixed, "/bodies/0");
  pin(w, fixed, "attached_tet");
  const Body hung = tet_tied_by_its_corners(0, alpha, "/bodies/1");
  add_body(w, tet, hung, "/bodies/1");
  attach(w, fixed, 0, "attached_tet");
  attach(w, hung, 1, "attached_tet");
  return w;
}

double attached_tet_corner_mass() { return 1000 * (0.1 * 0.1 * 0.1 / 6) / 4; }

std::array<Vec3d, 8> attached_chain_offsets(const SimState& s) {
  std::array<Vec3d, 8> d;
  for (std::size_t b = 0; b < 2; ++b)
    for (std::size_t k = 0; k < 4; ++k) d[4 * b + k] = s.x[4 * (b + 1) + k] - s.x[4 * b + k];
  return d;
}

SoftBodyWorld attached_chain_world(double alpha, double ratio) {
  SoftBodyWorld w = attached_tet_world(alpha);
  TetMesh tet;
  tet.vertices = {w.x[0], w.x[1], w.x[2], w.x[3]};
  tet.tets = {w.tets[0]};
  Body heavy = tet_tied_by_its_corners(1, alpha, "/bodies/2");
  heavy.density = 1000 * ratio;
  add_body(w, tet, heavy, "/bodies/2");
  attach(w, heavy, 2, "attached_chain");
  return w;
}

SoftBodyWorld block_on_incline_world(double tan_theta, int iterations) {
  const double theta = std::atan(tan_theta);
  SoftBodyWorld w;
  w.physics.gravity = kG * Vec3d(std::sin(theta), -std::cos(theta), 0);
  w.physics.iterations = iterations;
  w.physics.ground_height = 0;
  Body block;
  block.mesh = "block";
  block.translate = Vec3d(0.05, 0.1, 0.15);  // resting on the ground, y = 0
  block.static_friction = 0.5;
  block.dynamic_friction = 0.3;
  add_body(w, grid_tet_mesh(1, 1, 1, 0.1), block, "/bodies/0");
  return w;
}

namespace {
int grid_side(int n) { return static_cast<int>(std::ceil(std::sqrt(n))); }
}  // namespace

SdfNode landscape(int n) {
  SdfNode world;
  world.kind = SdfKind::Union;
  SdfNode plane;
  plane.kind = SdfKind::Plane;
  plane.normal = Vec3d::UnitY();
  plane.offset = 0;
  world.children.push_back(plane);
  const int side = grid_side(n), rows = (n + side - 1) / side;
  for (int iz = 0; iz < rows; iz += 2)
    for (int ix = 0; ix < side; ix += 2) {
      SdfNode hill;
      hill.kind = SdfKind::Sphere;
      hill.radius = 1.5;
      hill.transform.translate = Vec3d(1.2 * ix + 0.6, 0.2 - 1.5, 1.2 * iz + 0.6);
      world.children.push_back(hill);
    }
  return world;
}

SoftBodyWorld bunnies_on_landscape(const std::string& bunny, int n, int substeps, int iterations, bool body_contacts) {
  SoftBodyWorld w;
  w.physics.body_contacts = body_contacts;
  w.physics.substeps = substeps;
  w.physics.iterations = iterations;
  const TetMesh mesh = io::read_tetgen(bunny);
  const int side = grid_side(n);
  for (int i = 0; i < n; ++i) {
    Body b;
    b.mesh = bunny;
    b.translate = Vec3d(1.2 * (i % side), 0.8, 1.2 * (i / side));  // lowest point 0.3 m up
    b.edge_compliance = 1e-6;
    b.volume_compliance = 0;
    b.static_friction = 0.5;
    b.dynamic_friction = 0.3;
    add_body(w, mesh, b, "/bodies/" + std::to_string(i));
  }
  w.sdf = landscape(n);
  return w;
}

SoftBodyWorld head_on_collision_world(const std::string& bunny, bool friction) {
  SoftBodyWorld w;
  w.physics.gravity = Vec3d::Zero();
  w.physics.body_contacts = true;
  const TetMesh mesh = io::read_tetgen(bunny);
  for (int k = 0; k < 2; ++k) {
    Body b;
    b.mesh = bunny;
    b.translate = Vec3d(k == 0 ? -0.7 : 0.7, 0, 0.02 * k);
    b.velocity = Vec3d(k == 0 ? 1 : -1, k == 0 ? 0.5 : -0.5, 0);
    b.edge_compliance = 1e-6;
    b.volume_compliance = 0;
    b.static_friction = friction ? 0.5 : 0;
    b.dynamic_friction = friction ? 0.3 : 0;
    add_body(w, mesh, b, "/bodies/" + std::to_string(k));
  }
  return w;
}

const std::vector<std::string>& simulate_scenarios() {
  static const std::vector<std::string> names = {"hanging_chain",        "spring_period",     "incline_friction",
                                                 "free_flight_momentum", "bunny_drop_volume", "resting_bunny",
                                                 "mass_ratio_chain",     "time_step_recovery", "mirrored_recovery",
                                                 "time_step_recovery_high", "mirrored_rigid_recovery",
                                                 "mass_ratio_chain_direct", "alternating_bunny_direct", "bunny_on_slab",
                                                 "stiff_neo_hookean_direct", "head_on_collision",
                                                 "block_friction_iterations", "block_static_friction", "pinned_hang",
                                                 "spinning_pins",        "shaken_pins",  "keyframed_pins",
                                                 "attached_tet", "attached_heavy_direct"};
  return names;
}

Result run_simulate_case(const Case& c, const SimulateBackend& backend, const std::string& suite) {
  PendingResult pending(c, backend.name(), suite);
  Result& r = pending.r;
  auto done = [&](Status st, std::string note) { return pending.done(st, std::move(note)); };
  try {
    if (const std::string why = backend.unavailable_reason(); !why.empty()) return done(Status::Skip, why);
    const Scenario s = build(c.scenario);
    std::string why;
    std::unique_ptr<Simulation> sim = backend.create(s.world, &why);
    if (!sim) return done(Status::Skip, why);
    r.samples = static_cast<std::size_t>(s.frames);
    const auto b0 = std::chrono::steady_clock::now();
    double value;
    if (c.scenario == "time_step_recovery" || c.scenario == "time_step_recovery_high") {
      // Two phases: 60 frames of the oversized step, then a fresh simulation of the same backend
      // from that state at the normal step in free space.
      const double bound = s.bounded ? gravity_supply(s.world) : kInf;
      value = recovery_error(s.world, *sim, s.frames, bound);
      if (std::isfinite(value)) {
        SoftBodyWorld second = s.second;
        second.x = sim->state().x;
        second.v = sim->state().v;
        std::unique_ptr<Simulation> sim2 = backend.create(second, &why);
        if (!sim2) return done(Status::Skip, why);
        value = recovery_error(second, *sim2, 600, bound);
      }
      r.samples = static_cast<std::size_t>(s.frames + 600);
    } else if (c.scenario == "block_friction_iterations") {
      // The same block at 1, 4 and 16 iterations, each a fresh simulation of the backend.
      auto slide = [&](Simulation& run) {
        for (int f = 0; f < s.frames; ++f) run.step_frame();
        double x = 0;
        for (std::size_t i = 0; i < s.world.x.size(); ++i)
          x += (run.state().x[i].x() - s.world.x[i].x()) / static_cast<double>(s.world.x.size());
        return x;
      };
      double lo = slide(*sim), hi = lo;
      for (int iterations : {4, 16}) {
        SoftBodyWorld w = s.world;
        w.physics.iterations = iterations;
        std::unique_ptr<Simulation> more = backend.create(w, &why);
        if (!more) return done(Status::Skip, why);
        const double x = slide(*more);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
      const double theta = std::atan(0.7), t = s.frames * s.world.physics.dt;
      const double coulomb = 0.5 * kG * (std::sin(theta) - 0.3 * std::cos(theta)) * t * t;
      value = std::isfinite(hi - lo) ? (hi - lo) / coulomb : kInf;
      r.samples = static_cast<std::size_t>(3 * s.frames);
    } else {
      value = measure(c.scenario, s, *sim);
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    r.value = value;
    const Tolerance* tol = pending.tolerance(c);
    char measured[96];
    std::snprintf(measured, sizeof measured, "measured %.3g", value);
    if (!tol) {
      std::string why_not = std::string("the case states no tolerance for this backend; ") + measured;
      for (const std::string& caveat : backend.caveats(s.world)) why_not += "; " + caveat;
      return done(Status::Skip, why_not);
    }
    r.tolerance = tol->value;
    r.tolerance_derivation = tol->derivation;
    const bool pass = value <= r.tolerance;
    return done(pass ? Status::Pass : Status::Fail, s.note);
  } catch (const std::exception& e) {
    return done(Status::Fail, std::string("error: ") + e.what());
  }
}

}  // namespace softmarch::conform
