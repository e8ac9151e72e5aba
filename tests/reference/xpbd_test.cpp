// The reference XPBD solver against physics with closed forms: the static elongation of a hanging
// chain, the periods of a spring and of a pendulum, rest, momentum, volume conservation, XPBD's
// iteration-independent stiffness against PBD's, a Neo-Hookean bar against linear elasticity, and
// stress cases. Every tolerance is derived in the comment beside it.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>

#include <filesystem>

#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "core/xpbd.h"
#include "oracles/cgal/cgal.h"
#include "reference/tetra/tetra.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"
#include "xpbd_stress.h"

using namespace softmarch;

namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";
constexpr double kG = 9.81;

SoftBodyWorld chain(int n, double m, double l0, double alpha) { return test::chain_world(n, m, l0, alpha); }

SoftBodyWorld bunny_world(const Body& body, const Physics& ph) {
  SoftBodyWorld w;
  w.physics = ph;
  add_body(w, io::read_tetgen(kBunny), body, "/bodies/0");
  return w;
}

Body bunny_body(double edge_compliance, double volume_compliance, Vec3d at = Vec3d::Zero()) {
  Body b;
  b.mesh = kBunny;
  b.translate = at;
  b.edge_compliance = edge_compliance;
  b.volume_compliance = volume_compliance;
  return b;
}

// A chain settled at rest (damping on; the static state does not depend on it): its final state.
SimState settled_chain(int n, double m, double l0, double alpha, int substeps, int iterations, ref::XpbdOptions opts = {}) {
  SoftBodyWorld w = chain(n, m, l0, alpha);
  w.physics.substeps = substeps;
  w.physics.iterations = iterations;
  w.physics.damping = 4.0;  // 1/s: the modes' amplitudes fall as e^(−4 t / 2), e^(−20) after the 10 s below
  ref::ReferenceSimulation sim(w, opts);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  return sim.state();
}

double elongation(const SimState& s, int n, double l0) { return -s.x.back().y() - n * l0; }

// Zero crossings of u(t) sampled every substep, by linear interpolation; the period from the first
// and the last of `count` crossings.
template <class F>
double period_from_crossings(ref::ReferenceSimulation& sim, double h, int count, F u_of) {
  std::vector<double> crossings;
  double prev = u_of(sim.state()), t = 0;
  for (int s = 0; s < 1000000 && static_cast<int>(crossings.size()) < count; ++s) {
    sim.substep(h);
    t += h;
    const double u = u_of(sim.state());
    if ((prev > 0) != (u > 0)) crossings.push_back(t - h * u / (u - prev));
    prev = u;
  }
  EXPECT_EQ(static_cast<int>(crossings.size()), count);
  return 2 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

// A mass m at x = 1 on a spring of rest length 1 and compliance α along x, its other end (particle 0)
// on the pin `motion` (no gravity, 10 substeps): the driven-spring tests.
SoftBodyWorld spring_on_pin(double m, double alpha, PinMotion motion) {
  SoftBodyWorld w;
  w.x = {Vec3d(0, 0, 0), Vec3d(1, 0, 0)};
  w.inv_mass = {0, 1 / m};
  w.edges = {{0, 1}};
  w.edge_rest = {1.0};
  w.edge_compliance = {alpha};
  w.physics.gravity = Vec3d::Zero();
  w.physics.substeps = 10;
  motion.particles = {0};
  w.v = {pin_path_velocity(motion, w.x[0], 0), Vec3d::Zero()};
  w.pin_motions = {motion};
  return w;
}

double mass_of(const SoftBodyWorld& w) {
  double m = 0;
  for (double wi : w.inv_mass) m += wi > 0 ? 1 / wi : 0;
  return m;
}

}  // namespace

// Static elongation of a chain of N masses m on springs of compliance α: spring j from the top
// carries N − j masses, so it stretches by α (N − j) m g, in all α g m N(N+1)/2.
// One top-down Gauss–Seidel sweep per substep has a fixed point that lags: working it out for
// N = 2 (predict ỹ = y + g h², solve edge 0 then edge 1, ask for y unchanged) gives
// s0 = 2αmg + g h² and s1 = αmg; in general spring j over-stretches by (N − 1 − j) g h², in all
// g h² N(N−1)/2, the O(h²) error that halving h divides by 4. The test checks that closed form per
// spring, to 1e-9 m (the residual motion after 10 s of damping at rate 4/s is at most e^-20 of the
// initial 0.05 m, 1e-10 m: the drag v *= 1 − d h damps an oscillating mode's amplitude as
// e^(−d t / 2), and implicit Euler the springs' fast modes further; rounding over 6·10^4 substeps
// of ~1e-17 m each is ~1e-12 m).
TEST(XpbdPhysics, HangingChainStaticElongation) {
  const int n = 10;
  const double m = 0.1, l0 = 0.1, alpha = 1e-3;
  const double exact = alpha * kG * m * n * (n + 1) / 2;
  double prev_error = 0;
  for (int substeps : {5, 10, 20, 40}) {
    const double h = (1.0 / 60) / substeps;
    const SimState s = settled_chain(n, m, l0, alpha, substeps, 1);
    for (int j = 0; j < n; ++j) {
      const double stretch = (s.x[static_cast<std::size_t>(j)].y() - s.x[static_cast<std::size_t>(j + 1)].y()) - l0;
      EXPECT_NEAR(stretch, alpha * (n - j) * m * kG + (n - 1 - j) * kG * h * h, 1e-9) << "spring " << j << ", substeps " << substeps;
    }
    const double error = elongation(s, n, l0) - exact;
    EXPECT_NEAR(error, kG * h * h * n * (n - 1) / 2, 1e-9) << "substeps " << substeps;
    if (prev_error > 0) {
      EXPECT_NEAR(prev_error / error, 4.0, 1e-3) << "O(h^2): halving h divides the error by 4";
    }
    prev_error = error;
  }
}

// A mass on a spring (no gravity): the distance constraint is linear along the spring, so one XPBD
// iteration per substep is exactly implicit Euler, whose phase advances atan(ωh) per step: the
// period is longer by (ωh)²/3 + O((ωh)⁴), and the amplitude shrinks by (1 + (ωh)²)^(−1/2) per step.
// Tolerances: the O((ωh)⁴) term is 1.2e-8 here and linear interpolation of a zero crossing is exact
// to O(h² x'') with x'' = −ω²x = 0 there, so 1e-7 on the period ratio; the amplitude is compared at
// the last crossing's neighbourhood to 1e-6 relative.
TEST(XpbdPhysics, SpringPeriodAndDecay) {
  const double m = 1, alpha = 0.01;  // k = 100 N/m, ω = 10 rad/s
  SoftBodyWorld w = spring_on_pin(m, alpha, PinMotion{});
  w.pin_motions.clear();  // the end held still
  w.x[1] = Vec3d(1.01, 0, 0);
  const double h = w.physics.dt / w.physics.substeps, omega = 1 / std::sqrt(m * alpha), z = omega * h;
  ref::ReferenceSimulation sim(w);
  const double period = period_from_crossings(sim, h, 21, [](const SimState& s) { return s.x[1].x() - 1.0; });
  const double T = 2 * kPi / omega;
  EXPECT_NEAR(period / T - 1, z * z / 3, 1e-7) << "period " << period << " s, exact " << T << " s";
  // Energy decay: after k more steps from rest at amplitude A, implicit Euler's amplitude is
  // A (1 + z²)^(−k/2). Restart from a turning point and compare after 600 steps (one second).
  ref::ReferenceSimulation sim2(w);
  for (int k = 0; k < 600; ++k) sim2.substep(h);
  const SimState s = sim2.state();
  const double energy = 0.5 * m * s.v[1].squaredNorm() + 0.5 / alpha * std::pow(s.x[1].x() - 1.0, 2);
  const double energy0 = 0.5 / alpha * 0.01 * 0.01;
  // The discrete energy oscillates within the step by O(z) of itself around the amplitude decay.
  EXPECT_NEAR(energy / energy0, std::pow(1 + z * z, -600.0), 2 * z);
}

// Moving pins (scene "pin" groups with a velocity: PinMotion). XPBD's predict, projections and
// velocity update use differences of positions only, so it is Galilean invariant: a chain whose
// top pin moves at a constant u, every particle starting at u, is the static chain's motion plus
// u t. No damping (the drag v *= 1 − damping h is toward the world's rest, not the chain's). The
// chain starts unstretched and swings about its sag for 2 s (1200 substeps). In exact arithmetic
// the difference is 0; in double each substep rounds ~40 operations on coordinates below 2.5 m
// (half an ulp: 2.2e-16 m), and the chain's modes do not grow (implicit Euler damps them), so the
// difference stays below 1200 · 40 · 2.2e-16 = 1.1e-11 m; asserted 1e-10 m.
TEST(XpbdPhysics, MovingPinIsGalileanInvariant) {
  const int n = 10;
  const SoftBodyWorld still = chain(n, 0.1, 0.1, 1e-3);
  SoftBodyWorld moving = still;
  const Vec3d u(0.7, 0.3, -0.4);
  for (Vec3d& v : moving.v) v = u;
  PinMotion top;
  top.particles = {0};
  top.centre = moving.x[0];
  top.velocity = u;
  moving.pin_motions = {top};
  ref::ReferenceSimulation a(still), b(moving);
  double worst = 0, worst_v = 0;
  for (int f = 1; f <= 120; ++f) {
    a.step_frame();
    b.step_frame();
    const double t = f * still.physics.dt;
    const SimState sa = a.state(), sb = b.state();
    for (std::size_t i = 0; i <= static_cast<std::size_t>(n); ++i) {
      worst = std::max(worst, (sb.x[i] - (sa.x[i] + u * t)).norm());
      worst_v = std::max(worst_v, (sb.v[i] - (sa.v[i] + u)).norm());
    }
  }
  const SimState sa = a.state();
  std::printf("moving top pin: worst |x - (x_still + u t)| %.3g m, |v - (v_still + u)| %.3g m/s; the still chain's end at %.4f m\n",
              worst, worst_v, sa.x.back().y());
  EXPECT_LT(worst, 1e-10);
  // Velocities are differences over h = 1/600 s: the same rounding divided by h.
  EXPECT_LT(worst_v, 1e-10 * 600);
  EXPECT_LT(sa.x.back().y(), -1.0) << "the still chain sagged below its rest length";
}

// A chain carried by keyframes: its top pin moves by T in 0.5 s (one keyframe), then holds. Once
// held the chain settles under damping d = 4/s, so after 20 s it hangs as the chain that never
// moved (the same 20 s from the same start), shifted by T. The drag v *= 1 − d h damps each mode's
// amplitude as e^(−d t / 2) (a damped oscillator's rate, not e^(−d t): measured at 10 s, 1.24e-9 m
// left of the carry's swing, whose e^(−2 · 9.5) = 5.6e-9 of about 0.3 m is 1.7e-9 m), so after
// 19.5 s e^(−39) of at most |T| = 0.37 m, 4e-18 m, and rounding over 1.2·10^5 substeps of ~1e-17 m
// each adds ~1e-12 m; asserted 1e-9 m. Halfway through the carry the pin is at T/2.
TEST(XpbdPhysics, ChainCarriedByKeyframesSettlesWhereTheyLeaveIt) {
  const int n = 10;
  const double m = 0.1, l0 = 0.1, alpha = 1e-3;
  SoftBodyWorld w = chain(n, m, l0, alpha);
  w.physics.damping = 4.0;
  const Vec3d T(0.3, 0.2, -0.1);
  PinMotion carry;
  carry.particles = {0};
  carry.centre = w.x[0];
  carry.keyframes = {{0.5, T, Vec3d::Zero()}};
  w.v[0] = pin_path_velocity(carry, w.x[0], 0);
  w.pin_motions = {carry};
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 15; ++f) sim.step_frame();  // t = 0.25 s
  EXPECT_LT((sim.state().x[0] - (w.x[0] + T / 2)).norm(), 1e-15);
  const double swing = (sim.state().x[static_cast<std::size_t>(n)] - w.x[static_cast<std::size_t>(n)]).norm();
  SoftBodyWorld still_world = chain(n, m, l0, alpha);
  still_world.physics.damping = w.physics.damping;
  ref::ReferenceSimulation still_sim(still_world);
  for (int f = 0; f < 1200; ++f) still_sim.step_frame();
  for (int f = 15; f < 1200; ++f) sim.step_frame();
  const SimState carried = sim.state(), still = still_sim.state();
  double worst = 0;
  for (std::size_t i = 0; i <= static_cast<std::size_t>(n); ++i) worst = std::max(worst, (carried.x[i] - (still.x[i] + T)).norm());
  std::printf("chain carried by %.2f m in 0.5 s: its end had moved %.3g m at 0.25 s; after 20 s %.3g m from the still chain + T\n",
              T.norm(), swing, worst);
  EXPECT_EQ(carried.x[0], w.x[0] + T);
  EXPECT_LT(worst, 1e-9);
}

// A mass on a spring whose pinned end starts to move away at a constant speed u (no gravity):
// relative to the pin the extension obeys e'' = −ω² e with e(0) = 0, e'(0) = u, so the spring
// stretches at most by u/ω = u √(m α), a quarter period after the start. One XPBD iteration per
// substep on this linear constraint is exactly implicit Euler on (e, e'), in the pin's frame (the
// pin's motion is exact and the constraint sees only the difference; see SpringPeriodAndDecay):
//   e_{k+1} = (e_k + h w_k) / (1 + z²),  w_{k+1} = (e_{k+1} − e_k) / h,  e_0 = 0, w_0 = u, z = ω h,
// which the simulation must reproduce to rounding (1e-12 m over the 150 substeps). Against the
// continuum: implicit Euler's amplitude falls by (1 + z²)^(−1/2) a step, so at the first peak,
// k ≈ π/(2z) steps in, by exp(−π z / 4) to first order in z; the peak's sampling between substeps
// and the phase error add O(z²) (z = 1/60: 2.8e-4), so 1e-3 relative after dividing out the decay.
TEST(XpbdPhysics, SpringPulledByAMovingPinStretchesByUOverOmega) {
  const double m = 1, alpha = 0.01, u = 0.3;  // ω = 10 rad/s: the peak 0.03 m at t ≈ 0.157 s
  PinMotion away;
  away.velocity = Vec3d(-u, 0, 0);
  const SoftBodyWorld w = spring_on_pin(m, alpha, away);
  const double h = w.physics.dt / w.physics.substeps, omega = 1 / std::sqrt(m * alpha), z = omega * h;
  ref::ReferenceSimulation sim(w);
  double e = 0, wv = u, peak = 0, peak_recurrence = 0, worst = 0;
  for (int k = 1; k <= 150; ++k) {  // 0.25 s, past the first peak
    sim.substep(h);
    const double e_next = (e + h * wv) / (1 + z * z);
    wv = (e_next - e) / h;
    e = e_next;
    const SimState s = sim.state();
    const double ext = s.x[1].x() - s.x[0].x() - 1.0;
    EXPECT_LT((s.x[0] - Vec3d(-u * k * h, 0, 0)).norm(), 1e-15) << "the pin on its path, substep " << k;
    worst = std::max(worst, std::abs(ext - e));
    peak = std::max(peak, ext);
    peak_recurrence = std::max(peak_recurrence, e);
  }
  std::printf("spring pulled at %.2f m/s: peak stretch %.6g m, u/omega %.6g m, implicit Euler's %.6g m (decay exp(-pi z/4) = %.6f)\n", u,
              peak, u / omega, peak_recurrence, std::exp(-kPi * z / 4));
  EXPECT_LT(worst, 1e-12);
  EXPECT_NEAR(peak / (u / omega) / std::exp(-kPi * z / 4), 1.0, 1e-3);
}

// A mass on a spring whose pinned end oscillates, x_pin(t) = A sin(Ω t) along the spring (no
// gravity): the driven oscillator. In the continuum the extension's steady amplitude is
// A Ω² / |ω² − Ω²|. One XPBD iteration a substep is, in the pin's frame (SpringPulledByAMovingPin…),
// e_{k+1} (1 + z²) = 2 e_k − e_{k−1} − Δ² x_pin,k with z = ω h, Δ² the second difference of the
// pin's path; for x_pin,k = A sin(θ k), θ = Ω h, its steady response is E / A = s / |z² e^{iθ} − s|,
// s = 4 sin²(θ/2) (the closed form of the scheme; → Ω² / (ω² − Ω²) as h → 0). The simulation's
// amplitude over the last two drive periods after 120 s matches it to 1e-4: the free mode started
// by the drive (of amplitude about A Ω / ω + E) decays as implicit Euler's, by (1 + z²)^(−1/2) a
// substep, to e^(−z² k / 2) = 4.5e-5 of it by then, and the sampled peak is within (θ/2)² = 2e-5
// of the true one (measured 9.4e-6). The scheme's amplitude differs from the continuum's by
// second-order terms: the real part of z² e^{iθ} − s is (z² − θ²)(1 + O(z² θ² / (z² − θ²))), 5e-5,
// and its imaginary part z² sin θ adds half its square over (z² − θ²)², 6e-5; asserted to 3e-4
// (measured 1.4e-5).
TEST(XpbdPhysics, SpringDrivenByAnOscillatingPinHasTheDrivenResponse) {
  const double m = 1, alpha = 0.01, A = 0.02, Omega = 5;  // ω = 10 rad/s, driven below resonance
  PinMotion shake;
  shake.amplitude = Vec3d(A, 0, 0);
  shake.frequency = Omega / (2 * kPi);
  const SoftBodyWorld w = spring_on_pin(m, alpha, shake);
  const double h = w.physics.dt / w.physics.substeps, omega = 1 / std::sqrt(m * alpha), z = omega * h, theta = Omega * h;
  const double s = 4 * std::sin(theta / 2) * std::sin(theta / 2);
  const double scheme = A * s / std::abs(std::complex<double>(z * z * std::cos(theta) - s, z * z * std::sin(theta)));
  const double continuum = A * Omega * Omega / (omega * omega - Omega * Omega);
  ref::ReferenceSimulation sim(w);
  const int frames = 7200;                                          // 120 s
  const int window = static_cast<int>(std::ceil(2 * 2 * kPi / Omega / h));  // two drive periods, in substeps
  double peak = 0;
  for (int k = 1; k <= frames * w.physics.substeps; ++k) {
    sim.substep(h);
    if (k > frames * w.physics.substeps - window) {
      const SimState st = sim.state();
      peak = std::max(peak, std::abs(st.x[1].x() - st.x[0].x() - 1.0));
    }
  }
  std::printf("driven spring: amplitude %.7g m, the scheme's closed form %.7g m, the continuum's %.7g m\n", peak, scheme, continuum);
  EXPECT_NEAR(peak / scheme, 1.0, 1e-4);
  EXPECT_NEAR(scheme / continuum, 1.0, 3e-4);
}

// A pendulum on a rigid rod (α = 0): T(θ) = 2π √(L/g) (1 + θ²/16 + 11θ⁴/3072 + O(θ⁶ ≈ 1e-8)).
// XPBD damps the swing (the amplitude falls from 0.050 to 0.046 rad over five periods at 10
// substeps, a first-order effect), and a smaller swing is faster, so the period is compared with
// T at the measured amplitudes (the mean of θ_k² over the half swings). What remains is the
// scheme's phase error, which for the linearized pendulum is implicit Euler's (ωh)²/3, as for the
// spring: within 15% of it (the amplitude's variation inside the window contributes ~1e-7).
TEST(XpbdPhysics, PendulumPeriod) {
  const double L = 1, theta0 = 0.05, omega = std::sqrt(kG / L);
  for (int substeps : {10, 20}) {
    SoftBodyWorld w;
    w.x = {Vec3d(0, 0, 0), Vec3d(L * std::sin(theta0), -L * std::cos(theta0), 0)};
    w.v = {Vec3d::Zero(), Vec3d::Zero()};
    w.inv_mass = {0, 1};
    w.edges = {{0, 1}};
    w.edge_rest = {L};
    w.edge_compliance = {0};
    w.physics.substeps = substeps;
    const double h = w.physics.dt / substeps;
    ref::ReferenceSimulation sim(w);
    double prev = w.x[1].x(), t = 0, swing = 0, theta2_sum = 0, first = 0, last = 0;
    int crossings = 0;
    for (int s = 0; s < 1000000 && crossings < 11; ++s) {
      sim.substep(h);
      t += h;
      const Vec3d p = sim.state().x[1];
      swing = std::max(swing, std::abs(std::atan2(p.x(), -p.y())));
      if ((prev > 0) != (p.x() > 0)) {
        const double tc = t - h * p.x() / (p.x() - prev);
        if (crossings == 0) first = tc;
        else theta2_sum += swing * swing;  // the half swing that ended here
        last = tc;
        swing = 0;
        ++crossings;
      }
      prev = p.x();
    }
    const double period = 2 * (last - first) / 10, theta2 = theta2_sum / 10;
    const double T = 2 * kPi * std::sqrt(L / kG) * (1 + theta2 / 16 + 11 * theta2 * theta2 / 3072);
    const double z2 = omega * omega * h * h;
    EXPECT_NEAR(period / T - 1, z2 / 3, 0.15 * z2 / 3) << substeps << " substeps: period " << period << " s, T(θ) " << T;
  }
}

// With no force and no velocity every constraint is satisfied (C = 0 to rounding), so nothing moves:
// the positions stay bitwise where they started.
TEST(XpbdPhysics, BodyAtRestStaysAtRest) {
  Physics ph;
  ph.gravity = Vec3d::Zero();
  const SoftBodyWorld w = bunny_world(bunny_body(1e-4, 0), ph);
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 60; ++f) sim.step_frame();
  const SimState s = sim.state();
  double moved = 0;
  for (std::size_t i = 0; i < s.x.size(); ++i) moved = std::max(moved, (s.x[i] - w.x[i]).norm());
  // V − V0 is recomputed from the same numbers in the same order, so C is exactly 0 for volumes;
  // |x_a − x_b| − l0 likewise for edges.
  EXPECT_EQ(moved, 0.0);
}

// On the ground, under gravity, with friction: the bunny, set down on its lowest vertex, tips onto
// a resting pose and stops. Once it rests, damping 5/s makes the kinetic energy decay as e^(−10 t):
// after the 4 s that follow the ~1 s of tipping, e^−40 of the ~1 J involved, so the bound 1e-9 J
// leaves room; no particle may end a substep inside the ground (collisions are solved last).
// This test is what rejected solving collisions first (a limit cycle of 4e-4 J, see xpbd.cpp).
TEST(XpbdPhysics, BodyRestingOnTheGroundComesToRest) {
  Physics ph;
  ph.ground_height = 0;
  ph.damping = 5;
  Body b = bunny_body(0, 0);
  b.static_friction = 0.8;
  b.dynamic_friction = 0.5;
  double ymin = kInf;
  for (const auto& p : bunny_world(b, ph).x) ymin = std::min(ymin, p.y());
  b.translate = Vec3d(0, -ymin, 0);  // lowest vertex on the ground
  const SoftBodyWorld w = bunny_world(b, ph);
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 240; ++f) sim.step_frame();
  const SimState a = sim.state();
  for (int f = 0; f < 60; ++f) sim.step_frame();
  const SimState s = sim.state();
  const FrameDiagnostics d = diagnose(w, s, 300, 5.0);
  double drift = 0;
  for (std::size_t i = 0; i < s.x.size(); ++i) drift = std::max(drift, (s.x[i] - a.x[i]).norm());
  EXPECT_LT(d.kinetic_energy, 1e-9);
  EXPECT_LT(drift, 1e-6) << "m moved in the last second";
  EXPECT_EQ(d.max_ground_penetration, 0.0);
  EXPECT_GT(d.contacts, 2) << "resting on at least three particles";
}

// Free flight: every constraint correction has Σ m_i Δx_i = Δλ Σ_i ∇_i C = 0 (C is translation
// invariant), so linear momentum changes only by gravity, M g t. In floating point each of the
// ~60·10·(6 edges + 1 tet + 1 predict) updates per particle rounds by ε|m Δx|; summed over 349
// particles and 600 substeps that is below 1e-10 of Σ m |v|.
TEST(XpbdPhysics, MomentumConservedInFreeFlight) {
  for (const double g : {0.0, kG}) {
    Physics ph;
    ph.gravity = Vec3d(0, -g, 0);
    SoftBodyWorld w = bunny_world(bunny_body(1e-4, 1e-9), ph);
    const std::uint64_t seed = 42;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (auto& v : w.v) v = Vec3d(u(rng), u(rng), u(rng));
    const double M = mass_of(w);
    SimState s0{w.x, w.v, 0};
    const FrameDiagnostics d0 = diagnose(w, s0, 0, 0);
    double scale = 0;
    for (std::size_t i = 0; i < w.v.size(); ++i) scale += w.v[i].norm() / w.inv_mass[i];
    ref::ReferenceSimulation sim(w);
    for (int f = 0; f < 60; ++f) sim.step_frame();
    const FrameDiagnostics d = diagnose(w, sim.state(), 60, 1.0);
    const Vec3d expected = d0.momentum + M * ph.gravity * 1.0;
    EXPECT_LE((d.momentum - expected).norm(), 1e-10 * (scale + M * g)) << "seed " << seed << ", g " << g;
  }
}

// The criterion: zero volume compliance keeps the total volume within 0.1% while a bunny
// (1 m tall, its lowest point 0.5 m up) falls and bounces on the ground (40 substeps, 4 iterations: measured 0.034%; with 20 x 4 it is
// 0.09% and with 10 x 1 2.0%, docs/xpbd.md has the table).
TEST(XpbdPhysics, ZeroVolumeComplianceKeepsVolumeWhileFallingAndBouncing) {
  Physics ph;
  ph.ground_height = 0;
  ph.substeps = 40;
  ph.iterations = 4;
  const SoftBodyWorld w = bunny_world(bunny_body(0, 0, Vec3d(0, 1.0, 0)), ph);
  ref::ReferenceSimulation sim(w);
  double worst = 0;
  int first_contact = -1, left_ground = -1;
  for (int f = 1; f <= 120; ++f) {
    sim.step_frame();
    const FrameDiagnostics d = diagnose(w, sim.state(), f, f * ph.dt);
    worst = std::max(worst, std::abs(d.volume_ratio - 1));
    EXPECT_EQ(d.inverted_tets, 0) << "frame " << f;
    if (d.contacts > 0 && first_contact < 0) first_contact = f;
    if (first_contact > 0 && d.contacts == 0 && left_ground < 0) left_ground = f;
  }
  EXPECT_LE(worst, 1e-3);
  EXPECT_GT(first_contact, 0) << "the bunny never reached the ground";
  EXPECT_GT(left_ground, first_contact) << "the bunny did not bounce";
  std::printf("volume: worst |ratio-1| %.3g, first contact frame %d, left the ground at frame %d\n", worst, first_contact, left_ground);
}

// XPBD's point [M16]: the stiffness a compliance gives does not depend on the iteration count.
// The chain's static elongation with 1 to 8 iterations stays within the one-sweep lag g h² N(N−1)/2
// (2.3% here) of α g m N(N+1)/2, and more sweeps only shrink the lag. Classic PBD with a
// per-iteration stiffness k = 0.25 behaves as 1 − (1 − k)^n per substep: its elongation changes
// several-fold between 1 and 8 iterations.
TEST(XpbdPhysics, StiffnessDoesNotDependOnIterationsUnlikePbd) {
  const int n = 10;
  const double m = 0.1, l0 = 0.1, alpha = 1e-3, h = 1.0 / 600;
  const double exact = alpha * kG * m * n * (n + 1) / 2, lag = kG * h * h * n * (n - 1) / 2;
  ref::XpbdOptions pbd;
  pbd.pbd = true;
  pbd.pbd_stiffness = 0.25;
  std::vector<double> xpbd_e, pbd_e;
  for (int it : {1, 2, 4, 8}) {
    const double e = elongation(settled_chain(n, m, l0, alpha, 10, it), n, l0);
    EXPECT_GE(e - exact, -1e-9) << it << " iterations";
    EXPECT_LE(e - exact, lag + 1e-9) << it << " iterations";
    xpbd_e.push_back(e);
    pbd_e.push_back(elongation(settled_chain(n, m, l0, alpha, 10, it, pbd), n, l0));
    std::printf("iterations %d: XPBD elongation %.6g m, PBD (k = 0.25) %.6g m, exact (XPBD) %.6g m\n", it, e, pbd_e.back(), exact);
  }
  EXPECT_LE(std::abs(xpbd_e.back() - xpbd_e.front()), lag + 1e-9);
  // PBD: a per-substep stiffness 1 − 0.75^n grows 3.6x from n = 1 to 8, so the sag must shrink by
  // at least 2x (measured 8x: the sag is not linear in the per-substep stiffness).
  EXPECT_GT(pbd_e.front() / pbd_e.back(), 2.0) << "PBD's stiffness should depend on the iteration count";
}

namespace {

// One particle on a plane tilted by θ about z (the SDF world), solid below it, with friction.

}  // namespace

// Coulomb friction on an incline, one particle. Per substep the prediction moves the particle by
// h² g: d = h² g cos θ into the plane and h² g sin θ along it. Static friction holds while
// h² g sin θ ≤ μ_s d, i.e. tan θ ≤ μ_s, and then puts the particle back exactly: it never moves.
// Above, static friction takes μ_s d of the slip and kinetic friction gives back up to
// (μ_s − μ_d) d of it (xpbd.cpp), so after a few substeps the particle slides at μ_d: its
// distance is the law's recurrence (incline_slide_of_sweeps, core/xpbd.h), checked to rounding, and lies between the
// bounds that law implies: the particle sliding at μ_d from the first substep, ½ a h² K (K + 1) at
// K substeps (a = g (sin θ − μ_d cos θ)), and the same started ⌈(μ_s − μ_d)/(tan θ − μ_s)⌉ = 3
// substeps late (test::sweeps_slide_floor).
TEST(XpbdPhysics, StaticAndDynamicFrictionOnAnIncline) {
  const double deg = kPi / 180;
  {
    const SoftBodyWorld w = test::particle_on_incline_world(20 * deg, 0.5, 0.3);  // tan 20° = 0.36 < 0.5
    ref::ReferenceSimulation sim(w);
    for (int f = 0; f < 60; ++f) sim.step_frame();
    EXPECT_LT(sim.state().x[0].norm(), 1e-15) << "static friction should hold";
  }
  {
    const double theta = 30 * deg, mu_s = 0.5, mu_d = 0.3;  // tan 30° = 0.58 > μ_s
    const SoftBodyWorld w = test::particle_on_incline_world(theta, mu_s, mu_d);
    ref::ReferenceSimulation sim(w);
    for (int f = 0; f < 60; ++f) sim.step_frame();
    const double h = w.physics.dt / w.physics.substeps, t = 1.0;
    const int K = 60 * w.physics.substeps;
    const Vec3d down_slope(-std::cos(theta), -std::sin(theta), 0);
    const Vec3d x = sim.state().x[0];
    const double slid = x.dot(down_slope), law = incline_slide_of_sweeps(theta, mu_s, mu_d, h, K);
    EXPECT_NEAR(slid, law, 1e-12);
    const double a = 9.81 * (std::sin(theta) - mu_d * std::cos(theta));
    EXPECT_LE(slid, 0.5 * a * h * h * K * (K + 1));
    EXPECT_GE(slid, test::sweeps_slide_floor(theta, mu_s, mu_d, t, h));
    EXPECT_NEAR(x.dot(w.sdf->normal), 0.0, 1e-12) << "on the plane";
    EXPECT_EQ(sim.state().contacts, 1);
    std::printf("particle on an incline, tan 30°: slid %.6f m in 1 s; the law's recurrence %.6f, at μ_d throughout %.6f, "
                "floor %.6f\n",
                slid, law, 0.5 * a * h * h * K * (K + 1), test::sweeps_slide_floor(theta, mu_s, mu_d, t, h));
  }
}

// Static friction on a body of many particles: a 0.1 m block (one cube, 8 particles, 6 tets,
// compliance 0) on the ground, gravity tilted by θ, μ_s 0.5, μ_d 0.3, 10 substeps. Its downhill
// corners carry (cos θ + sin θ)/2 of its weight and its uphill ones (cos θ − sin θ)/2, so from
// tan θ = μ_s/(1 + μ_s) = 0.33 the uphill corners are on their cone's edge and hold only because
// they do not move (xpbd.cpp, kinetic friction); if they slip, their friction falls to μ_d and the
// block holds only up to tan θ = (μ_s + μ_d)/(2 − μ_s + μ_d) = 0.444. So at tan θ 0.4 it must
// stick from 2 iterations (one sweep's lag lets the uphill corners slip: it slides at 1,
// printed), and at tan θ 0.45, between 0.444 and μ_s, where only a converged solve keeps the
// uphill corners still, from 8 (measured: it slides at 1, 2 and 4 iterations, printed). Stuck
// means: after settling into contact (a shift of the order of the first substeps' g h², measured
// 2e-6 to 3e-5 m) it does not move at all between 0.33 s and 1 s (to 1e-9 m, rounding).
TEST(XpbdPhysics, BlockOnAnInclineSticksBelowTheStaticAngle) {
  auto run = [](double tan_theta, int iterations, int frames, double* at20) {
    return test::mean_x_shift(conform::block_on_incline_world(tan_theta, iterations), frames, at20);
  };
  for (const auto& [tan_theta, iterations] : {std::pair{0.4, 2}, std::pair{0.4, 4}, std::pair{0.45, 8}}) {
    double early = 0;
    const double stuck = run(tan_theta, iterations, 60, &early);
    EXPECT_LT(std::abs(stuck), 1e-4) << "tan " << tan_theta << ", " << iterations << " iterations";
    EXPECT_NEAR(stuck, early, 1e-9) << "it must not move once in contact: tan " << tan_theta << ", " << iterations << " iterations";
    std::printf("block on an incline, tan %.2f, %d iterations: stuck at %.3g m (moved %.3g m after 0.33 s)\n", tan_theta,
                iterations, stuck, stuck - early);
  }
  std::printf("block on an incline, sliding where the uphill corners slip: tan 0.4 at 1 iteration %.4f m in 0.5 s; "
              "tan 0.45 at 1, 2, 4 iterations %.4f, %.4f, %.4f m\n",
              run(0.4, 1, 30, nullptr), run(0.45, 1, 30, nullptr), run(0.45, 2, 30, nullptr), run(0.45, 4, 30, nullptr));
}

// The bug this named test keeps: friction against the ground grew with the iteration count. The
// static test compared each sweep's remaining slip with μ_s d, so each sweep's small drift passed it
// again and the friction a contact applied over a substep had no bound: the block above at tan θ
// 0.7 slid 0.40531 m in 0.5 s at 1 iteration, 0.39750 m at 8 and 0.19683 m at 16 (Coulomb 0.40183).
// Now each contact's friction over the substep is kept within its cone, so the slide must not
// depend on the iterations: at 1, 4 and 16 iterations, tan θ 0.7 and 1, inside the bracket of
// the sweeps' law (test::sweeps_slide_floor, the single particle started late; above, the
// velocity pass's single particle, test::coulomb_slide's discrete end, the larger of the two laws').
TEST(XpbdPhysics, BlockOnAnInclineFrictionDoesNotGrowWithIterations) {
  test::expect_slide_inside_the_sweeps_bracket(
      [](double tan_theta, int iterations) {
        return test::mean_x_shift(conform::block_on_incline_world(tan_theta, iterations), 30, nullptr);
      },
      "block on an incline");
}

// A Neo-Hookean bar (E, ν = 0) hanging under its own weight from its pinned top face. With ν = 0,
// λ = 0, λ' = μ, γ = 2; for uniaxial stretch s with free sides the stable Neo-Hookean energy gives
// the lateral stretch a = √(2s − 1)/s and the first Piola stress P(s) = μ (s − (2s − 1)/s³)
// (linearized: 2μ e = E e). Each layer of cells carries the weight below its mid-height (lumped
// masses), so the discrete elongation is Σ_e cell · (s_e − 1) with P(s_e) = ρ g (L − Y_mid,e),
// solved here by bisection. The solver adds the one-sweep lag (for the chain, g h² N(N−1)/2 with
// N = 10 layers: 7.7e-5 m at 40 substeps, 0.5% of the 16 mm sag); 4 iterations shrink it.
TEST(XpbdPhysics, NeoHookeanBarSagMatchesElasticity) {
  const int layers = 10;
  const double cell = 0.1, L = layers * cell, E = 3e5, rho = 1000, mu = E / 2;
  SoftBodyWorld w = test::hanging_neo_hookean_bar(layers, cell, E, 0.0);
  w.physics.substeps = 40;
  w.physics.iterations = 4;
  w.physics.damping = 4;
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  const double sag = test::bar_sag(w, sim.state().x, L);
  const double expected = test::neo_hookean_bar_sag(layers, cell, rho, mu);
  // Measured: −1.6% at 10 substeps, −0.15% at 40, −0.03% at 160 (the one-sweep lag shrinking).
  // Tolerance: the chain's lag bound at 40 substeps, 0.47% of the sag, plus 0.1% for what the 1D
  // model leaves out (the face's uneven lumped masses, the pinned face's lateral restraint).
  const double lag = kG * std::pow(1.0 / 2400, 2) * layers * (layers - 1) / 2;
  EXPECT_NEAR(sag / expected - 1, 0.0, lag / expected + 1e-3) << "sag " << sag << " m, expected " << expected << " m";
  const FrameDiagnostics d = diagnose(w, sim.state(), 600, 10.0);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_LT(d.kinetic_energy, 1e-9) << "settled";
}

// The stiffness number of core/xpbd.h, s = (ω h)² of the stiffest tet's deviatoric mode, against
// what a sweep per substep does with it. The criterion is energy: released from rest under gravity,
// onto the ground or hanging from a pinned face, a dissipative scheme never has more kinetic energy
// than the potential energy it has released, KE ≤ g Σ m (y0 − y) (the elastic energy is ≥ 0 and
// the contact and damping only take energy away). Measured (ν = 0.3, ρ = 1000 kg/m³, damping 0,
// 1 iteration, 5 s), max over frames of KE − released:
//   bar of 0.1 m cells: E 1e6 Pa × 10 substeps, s 0.33: −0.036 J; 3e6 × 20, s 0.24: −0.022 J;
//                       2e6 × 10, s 0.65: +18 J; 3e6 × 10, s 0.98: +665 J; 1e7 × 20, s 0.82: +745 J
//   coarse bunny, 0.1 m drop: 1e5 × 10, s 0.33: −0.27 J; 3e5 × 10, s 0.98: −0.27 J;
//                       1e6 × 20, s 0.82: −0.13 J; 1e6 × 10, s 3.3: +7.7 J; 3e6 × 20, s 2.5: +21 J
// so no run at s ≤ kNeoHookeanStableStiffness = 0.33 gained energy, and every run that did is
// above it: `softmarch simulate` warns above it. Asserted on five of them.
TEST(XpbdPhysics, NeoHookeanStiffnessNumberMarksTheEnergyGain) {
  struct Run {
    bool is_bar;
    double E;
    int substeps;
  };
  for (const Run& r : {Run{true, 1e6, 10}, Run{true, 3e6, 20}, Run{true, 3e6, 10}, Run{false, 1e5, 10}, Run{false, 1e6, 10}}) {
    const SoftBodyWorld w = test::released_neo_hookean_world(r.is_bar, r.E, r.substeps);
    const double y0 = test::free_mass_height(w, w.x), s = neo_hookean_stiffness(w).number;
    ref::ReferenceSimulation sim(w);
    double gain = -kInf;
    for (int f = 1; f <= 300; ++f) {
      sim.step_frame();
      const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
      gain = std::max(gain, d.kinetic_energy - kG * (y0 - test::free_mass_height(w, sim.state().x)));
    }
    const std::string what = std::string(r.is_bar ? "bar" : "bunny") + ", E " + std::to_string(r.E) + " Pa, " +
                             std::to_string(r.substeps) + " substeps, s " + std::to_string(s);
    if (s <= kNeoHookeanStableStiffness) EXPECT_LE(gain, 0.0) << what;
    else EXPECT_GT(gain, 1.0) << what << ": a run above the threshold that gains energy (the warning's reason)";
    std::printf("%s: max(KE - released) %.3g J\n", what.c_str(), gain);
  }
}

namespace {

using test::run_stress;
using test::StressOutcome;

}  // namespace

// Stress: each case must stay finite (no NaN or infinity anywhere), keep the particles out of the
// ground, and — where the physics allows — recover. What does not recover is listed in
// docs/xpbd.md under "Known limitations" with the numbers measured; the tests below assert what holds.
namespace {
double initial_drop_energy(const SoftBodyWorld& w) {
  // Gravity can supply at most M g (y_com − ground) with the body's centre of mass on the ground:
  // an upper bound on the kinetic energy when the elastic energy starts at 0 and XPBD dissipates.
  double M = 0, ycom = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    M += 1 / w.inv_mass[i];
    ycom += w.x[i].y() / w.inv_mass[i];
  }
  ycom /= M;
  return M * kG * (ycom - *w.physics.ground_height);
}
}  // namespace

// A frame 10x too long (h = 1/60 s per substep), the bunny's lowest point 0.5 m up: it hits the
// ground at 3.1 m/s and moves 5.2 cm per substep, 0.42 of its median edge (12.4 cm) and 1.7 times
// its shortest (3.1 cm), so its upper layers pass through the lower ones before one Gauss–Seidel sweep carries the ground's
// push up the body: some tets invert (41 of 1348, measured; 50 before the inversion recovery of
// xpbd.cpp step 2b) and stay so while the step stays this large (the step's fixed point). It must stay finite, out of the ground, and below the
// energy gravity can supply. Then the damage must not be permanent: given back the normal step
// (dt = 1/60 s, damping 2/s) in free space — no gravity and no ground, so that neither static
// friction nor the weight can hold a deformation in — for 10 s, it recovers its rest shape: no
// inverted tet, volume within 0.1%, every edge within 0.1% of its rest length (measured 0, 1.0000,
// 2.5e-5; the energy in that phase stays below the same bound: 700 J against 1650 J).
// Resting on the ground instead, it keeps 8% of edge strain where friction holds its foot
// (docs/xpbd.md).
TEST(XpbdStress, TimeStepTenTimesTooLargeStaysFiniteAndRecovers) {
  Physics ph;
  ph.ground_height = 0;
  ph.dt = 10.0 / 60;  // 10x the default frame, so h = 1/60 s per substep
  const SoftBodyWorld w = bunny_world(bunny_body(0, 0, Vec3d(0, 1, 0)), ph);
  const double bound = initial_drop_energy(w);
  ref::ReferenceSimulation sim(w);
  double max_kinetic = 0;
  FrameDiagnostics d;
  for (int f = 1; f <= 60; ++f) {
    sim.step_frame();
    d = diagnose(w, sim.state(), f, f * w.physics.dt);
    ASSERT_EQ(d.non_finite, 0) << "frame " << f;
    EXPECT_EQ(d.max_ground_penetration, 0.0) << "frame " << f;
    max_kinetic = std::max(max_kinetic, d.kinetic_energy);
  }
  EXPECT_LE(max_kinetic, bound);
  std::printf("dt x10: max KE %.3g J (bound %.3g), inverted %d, volume ratio %.4f\n", max_kinetic, bound,
              d.inverted_tets, d.volume_ratio);
  const StressOutcome o = run_stress(test::normal_step_in_free_space(w, sim.state()), 600);
  EXPECT_TRUE(o.finite);
  EXPECT_LE(o.max_kinetic, bound);
  EXPECT_EQ(o.last.inverted_tets, 0);
  EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3);
  EXPECT_LT(o.last.max_edge_strain, 1e-3);
  std::printf("then the normal step in free space: inverted %d, volume ratio %.5f, edge strain %.3g, max KE %.3g J\n",
              o.last.inverted_tets, o.last.volume_ratio, o.last.max_edge_strain, o.max_kinetic);
}

// The same frame 10x too long from higher drops (lowest point 1, 2 and 3 m up): the bunny hits at
// 4.4–7.7 m/s, faster than one sweep carries the ground's push up the body. Before the inversion
// recovery (xpbd.cpp, step 2b) half of it passed through the other half (611–633 of 1348 tets
// inverted, a state rigid edges lock in: Cayley–Menger), the kinetic energy peaked at 2.5–6x what
// gravity supplies, and the normal step never brought it back (629–645 inverted). With it: 18–50
// tets inverted while the step stays this large, the kinetic energy peaks at 1.13, 1.08 and 0.66x
// the supply (2.96e3, 4.94e3, 4.29e3 J against 2618, 4566 and 6514 J; one sweep is not converged,
// so this is not held to the bound), and given the normal step in free space as above it recovers:
// asserted, no inverted tet, volume within 0.1%, edges within 0.1% (measured 0, 1.0000, ≤ 2.0e-5).
// The kinetic energy of that phase is printed, not bounded: a tet left inverted with compliance 0
// has no finite energy (the mirror below), and the float twin, which leaves 617 inverted from 2 m,
// peaks at 5.8e5 J as it turns them back (here ≤ 714 J).
TEST(XpbdStress, TimeStepTenTimesTooLargeFromHigherDropsRecovers) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  double ymin = kInf;
  for (const auto& p : mesh.vertices) ymin = std::min(ymin, p.y());
  for (double H : {1.0, 2.0, 3.0}) {
    Physics ph;
    ph.ground_height = 0;
    ph.dt = 10.0 / 60;
    const SoftBodyWorld w = bunny_world(bunny_body(0, 0, Vec3d(0, H - ymin, 0)), ph);
    const double bound = initial_drop_energy(w);
    ref::ReferenceSimulation sim(w);
    double max_kinetic = 0;
    FrameDiagnostics d;
    for (int f = 1; f <= 60; ++f) {
      sim.step_frame();
      d = diagnose(w, sim.state(), f, f * w.physics.dt);
      ASSERT_EQ(d.non_finite, 0) << "drop " << H << " m, frame " << f;
      EXPECT_EQ(d.max_ground_penetration, 0.0) << "drop " << H << " m, frame " << f;
      max_kinetic = std::max(max_kinetic, d.kinetic_energy);
    }
    const StressOutcome o = run_stress(test::normal_step_in_free_space(w, sim.state()), 600);
    EXPECT_TRUE(o.finite) << "drop " << H << " m";
    EXPECT_EQ(o.last.inverted_tets, 0) << "drop " << H << " m";
    EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3) << "drop " << H << " m";
    EXPECT_LT(o.last.max_edge_strain, 1e-3) << "drop " << H << " m";
    std::printf("dt x10 from %.0f m: max KE %.3g J (gravity supplies %.3g, ratio %.2f), inverted %d; then free: "
                "inverted %d, volume %.5f, edge strain %.3g, max KE %.3g J\n",
                H, max_kinetic, bound, max_kinetic / bound, d.inverted_tets, o.last.inverted_tets, o.last.volume_ratio,
                o.last.max_edge_strain, o.max_kinetic);
  }
}

TEST(XpbdStress, ComplianceZeroAndHugeStayFiniteAndBounded) {
  Physics ph;
  ph.ground_height = 0;
  for (double c : {0.0, 1e3}) {
    const SoftBodyWorld w = bunny_world(bunny_body(c, c, Vec3d(0, 1, 0)), ph);
    const StressOutcome o = run_stress(w, 120);
    EXPECT_TRUE(o.finite) << "compliance " << c;
    EXPECT_LE(o.max_kinetic, initial_drop_energy(w)) << "compliance " << c;
    EXPECT_EQ(o.last.max_ground_penetration, 0.0) << "compliance " << c;
    if (c == 0) {
      EXPECT_EQ(o.last.inverted_tets, 0);
      EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3);
    }
  }
}

// Mass ratio 10^6 along a chain (1 t and 1 g alternating, compliance 1e-6 m/N, damping 4/s).
// Gauss–Seidel's lag grows with the mass ratio, and it has a closed form. Extending the fixed point
// of HangingChainStaticElongation to any masses (one top-down sweep per substep; ask for every
// position unchanged over a substep): spring j pulls with the impulse p_j = g h² M_j, M_j the mass
// below it, as the physics says; but it is solved after particle j was moved up by w_j p_{j−1}, so
// its static stretch is
//   s_j = α g M_j + g h² (w_{j+1} M_j − 1),
// the physical α g M_j plus a lag that is w_{j+1} M_j g h²: the light particle under a heavy load
// takes nearly all of each correction. (For equal masses it is (N − 1 − j) g h², as before.)
// At 10 substeps the lag of spring 0 would be 136 m, 1362 rest lengths: the chain never reaches
// that state and keeps moving (kinetic energy 1.2e4 J after 10 s, measured); it must stay finite.
// The closed form tells how many substeps a mass ratio needs: at 1000 per frame (h = 1/60000 s)
// the lag is at most 1.4 cm, and the settled chain matches s_j to 1e-8 m per spring (measured
// 1.4e-9 m: the oscillation left after 10 s at damping 4/s, KE 3e-12 J) — within that lag of the
// physical elongation α g M_j.
TEST(XpbdStress, MassRatioMillionChainSettlesAtTheGaussSeidelFixedPoint) {
  auto heavy_light = [] {
    SoftBodyWorld w = chain(10, 1, 0.1, 1e-6);
    for (std::size_t i = 1; i < w.inv_mass.size(); ++i) w.inv_mass[i] = (i % 2) ? 1e3 : 1e-3;
    w.physics.damping = 4;
    return w;
  };
  {
    const StressOutcome o = run_stress(heavy_light(), 600);
    EXPECT_TRUE(o.finite);
    std::printf("mass ratio 1e6, 10 substeps: final KE %.3g J, max edge strain %.3g\n", o.last.kinetic_energy,
                o.last.max_edge_strain);
  }
  SoftBodyWorld w = heavy_light();
  w.physics.substeps = 1000;
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  const double h = w.physics.dt / w.physics.substeps, alpha = 1e-6;
  const std::vector<Vec3d> x = sim.state().x;
  double worst = 0;
  for (int j = 0; j < 10; ++j) {
    double M = 0;
    for (int k = j + 1; k <= 10; ++k) M += 1 / w.inv_mass[static_cast<std::size_t>(k)];
    const double lag = kG * h * h * (w.inv_mass[static_cast<std::size_t>(j + 1)] * M - 1);
    const double s_j = alpha * kG * M + lag;
    const double got = (x[static_cast<std::size_t>(j)] - x[static_cast<std::size_t>(j + 1)]).norm() - 0.1;
    EXPECT_NEAR(got, s_j, 1e-8) << "spring " << j;
    EXPECT_LE(lag, 0.014) << "spring " << j;
    worst = std::max(worst, std::abs(got - s_j));
  }
  std::printf("mass ratio 1e6, 1000 substeps: worst |stretch - closed form| %.3g m\n", worst);
}

// Degenerate initial states, no gravity, damping 2/s, 3 s: flattened onto a plane (every tet of
// volume 0), pairs of coincident particles and the mirror (every tet inverted, every edge at rest
// length) recover the rest shape: no inverted tet, total volume within 0.1%, every edge within 2%
// of its rest length (measured: volume 0.99998, 1.00002, 0.99999; edges 0.60%, 1.03%, 1.29%;
// flat tets count as inverted, V ≤ 0, so the first two use the recovery too). The mirror needs the inversion recovery (xpbd.cpp, step 2b): with rigid edges
// each tet's |V| is fixed by its six edge lengths (the Cayley–Menger determinant), so the exact
// constrained motion can never take a tet through flat, and without it 612 of 1348 tets stayed
// inverted after 3 s, with kinetic energy up to 4.7e6 J. With both compliances 0 the mirror's
// energy has no finite bound to hold the kinetic energy to; it is printed (measured 1.7e5 J), and
// the compliant body of MirroredCompliantBodyRecoversWithinItsEnergy is held to its bound.
TEST(XpbdStress, FlattenedAndCoincidentStatesRecover) {
  Physics free;
  free.gravity = Vec3d::Zero();
  free.damping = 2;
  for (int mode = 0; mode < 3; ++mode) {
    SoftBodyWorld w = bunny_world(bunny_body(0, 0), free);
    Vec3d c = Vec3d::Zero();
    for (const auto& p : w.x) c += p / static_cast<double>(w.x.size());
    for (std::size_t i = 0; i < w.x.size(); ++i) {
      if (mode == 0) w.x[i].y() = c.y();                 // flattened onto a plane
      if (mode == 1 && i % 2 == 1) w.x[i] = w.x[i - 1];  // pairs of coincident particles
      if (mode == 2) w.x[i].x() = 2 * c.x() - w.x[i].x();  // mirrored
    }
    const FrameDiagnostics d0 = diagnose(w, SimState{w.x, w.v, 0}, 0, 0);
    EXPECT_GT(d0.inverted_tets, 0) << "mode " << mode << " should start degenerate";
    const StressOutcome o = run_stress(w, 180);
    EXPECT_TRUE(o.finite) << "mode " << mode;
    EXPECT_EQ(o.last.inverted_tets, 0) << "mode " << mode;
    EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3) << "mode " << mode;
    EXPECT_LT(o.last.max_edge_strain, 0.02) << "mode " << mode;
    std::printf("mode %d (flattened, coincident, mirrored): inverted %d of %zu, volume ratio %.5f, edge strain %.3g, max KE %.3g J\n",
                mode, o.last.inverted_tets, w.tets.size(), o.last.volume_ratio, o.last.max_edge_strain, o.max_kinetic);
  }
}

// Mirrored, with compliant edges (1e-5 m/N) and volumes (1e-10 m⁵/N): the mirrored state's elastic
// energy is then finite, U0 = Σ (2 V0)²/(2 α_V) = 7.25e5 J (the edges are at rest), and the
// rest shape is the only state of energy 0. Converged, XPBD's step is a backward Euler step of that
// energy, which dissipates (and damping takes more), so the kinetic energy could never exceed U0;
// one Gauss–Seidel sweep per substep is not converged, so the test holds it to that bound. And the
// body recovers its rest shape (no gravity, damping 2/s, 5 s): no inverted tet, volume within
// 0.1%, edges within 2%. Measured: max KE 4.6e4 J, 0 inverted, 1.0000, 1.6e-6.
TEST(XpbdStress, MirroredCompliantBodyRecoversWithinItsEnergy) {
  Physics free;
  free.gravity = Vec3d::Zero();
  free.damping = 2;
  SoftBodyWorld w = bunny_world(bunny_body(1e-5, 1e-10), free);
  Vec3d c = Vec3d::Zero();
  for (const auto& p : w.x) c += p / static_cast<double>(w.x.size());
  for (auto& p : w.x) p.x() = 2 * c.x() - p.x();
  const FrameDiagnostics d0 = diagnose(w, SimState{w.x, w.v, 0}, 0, 0);
  EXPECT_EQ(d0.inverted_tets, static_cast<int>(w.tets.size()));
  double U0 = 0;
  for (double V0 : w.tet_rest_volume) U0 += (2 * V0) * (2 * V0) / (2 * 1e-10);
  EXPECT_NEAR(d0.elastic_energy, U0, 1e-9 * U0);
  const StressOutcome o = run_stress(w, 300);
  EXPECT_TRUE(o.finite);
  EXPECT_LE(o.max_kinetic, U0);
  EXPECT_EQ(o.last.inverted_tets, 0);
  EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3);
  EXPECT_LT(o.last.max_edge_strain, 0.02);
  std::printf("mirrored, compliant: max KE %.3g J (U0 %.3g J), inverted %d, volume ratio %.5f, edge strain %.3g\n",
              o.max_kinetic, U0, o.last.inverted_tets, o.last.volume_ratio, o.last.max_edge_strain);
}

// Mirrored (every tet inverted, every edge at rest length) with the Neo-Hookean pair instead of
// edges and volume: stable Neo-Hookean (Smith et al. 2018) has a finite energy and a gradient that
// points out of inversion (∂ det F/∂F = cof F ≠ 0 at det F = −1), so each tet is pushed back through
// flat, and the body turns itself the right way out. No gravity, damping 2/s, 5 s; recovered means
// as above: no inverted tet, volume within 0.1%, every edge within 2% of its rest length (so the
// body is its rest shape moved rigidly). Measured: E = 1e5 Pa at 10 substeps: 0 inverted, volume
// 1.0000, edges 0.4%; E = 1e6 Pa at 40 substeps: 0 inverted, 1.0000, 0.03%. (E = 1e6 Pa at 10
// substeps un-inverts too but keeps ringing, edges 13% off: the stiff-material limit in
// docs/xpbd.md.) With edge and volume constraints the mirrored state does not recover (above).
TEST(XpbdStress, MirroredNeoHookeanBodyRecovers) {
  Physics free;
  free.gravity = Vec3d::Zero();
  free.damping = 2;
  for (const auto& [E, substeps] : {std::pair{1e5, 10}, std::pair{1e6, 40}}) {
    Body b = bunny_body(0, 0);
    b.young_modulus = E;
    b.poisson_ratio = 0.3;
    SoftBodyWorld w = bunny_world(b, free);
    w.physics.substeps = substeps;
    Vec3d c = Vec3d::Zero();
    for (const auto& p : w.x) c += p / static_cast<double>(w.x.size());
    for (auto& p : w.x) p.x() = 2 * c.x() - p.x();
    const FrameDiagnostics d0 = diagnose(w, SimState{w.x, w.v, 0}, 0, 0);
    EXPECT_EQ(d0.inverted_tets, static_cast<int>(w.tets.size()));
    const StressOutcome o = run_stress(w, 300);
    const std::string what = "E " + std::to_string(E) + " Pa, " + std::to_string(substeps) + " substeps";
    EXPECT_TRUE(o.finite) << what;
    EXPECT_EQ(o.last.inverted_tets, 0) << what;
    EXPECT_NEAR(o.last.volume_ratio, 1.0, 1e-3) << what;
    EXPECT_LT(o.last.max_edge_strain, 0.02) << what;
  }
}

// The fine bunny (>= 20k tets), made here from libcgal-demo's bunny by the project's own
// pipeline exactly as scripts/make-bunny-fixtures.sh does (CGAL edge collapse to 4000 surface
// vertices, interior resolution 22), then dropped 0.1 m at 20 substeps x 2 iterations: finite,
// no inverted tet once the impact is over (73 invert for a frame or two at impact, measured), and
// the total volume within 1%. (Measured 0.56%: Gauss–Seidel converges more
// slowly on 16x the tets, so the coarse bunny's 0.1% needs more iterations here.)
TEST(XpbdFixtures, FineBunnyFromTheProjectsTetrahedralizer) {
  const std::string src = std::string(SOFTMARCH_CGAL_DATA_DIR) + "/data/meshes/bunny00.off";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  conform::register_all_backends();
  const Mesh surface = cgal::simplify_surface(ref::prepare_surface(io::read_surface(src), src, nullptr), 4000);
  ref::TetraOptions opts;
  opts.interior_resolution = 22;
  const TetMesh mesh = ref::tetrahedralize(surface, opts, *Registry::instance().find_delaunay("optimized"), nullptr);
  EXPECT_GE(mesh.tets.size(), 20000u);
  Physics ph;
  ph.ground_height = 0;
  ph.substeps = 20;
  ph.iterations = 2;
  SoftBodyWorld w;
  w.physics = ph;
  Body b;
  b.translate = Vec3d(0, 0.6, 0);
  add_body(w, mesh, b, "/bodies/0");
  ref::ReferenceSimulation sim(w);
  double worst = 0;
  for (int f = 1; f <= 30; ++f) {
    sim.step_frame();
    const FrameDiagnostics d = diagnose(w, sim.state(), f, f * ph.dt);
    ASSERT_EQ(d.non_finite, 0);
    if (f == 30) {
      EXPECT_EQ(d.inverted_tets, 0) << "after the impact";
    }
    worst = std::max(worst, std::abs(d.volume_ratio - 1));
  }
  EXPECT_LE(worst, 1e-2);
  std::printf("fine bunny: %zu vertices, %zu tets; worst volume error %.3g over 30 frames\n", mesh.vertices.size(),
              mesh.tets.size(), worst);
}

// Body against body (reference/xpbd/body_contact.cpp): a bunny dropped onto a slab lying on the
// ground (conform::bunny_on_slab_world), and two bunnies thrown at each other.
// A bunny dropped 0.1 m onto a soft slab lying on the ground rests on the slab: after 3 s its
// lowest point is within 1 cm of the slab's top (0.2 m; the slab's top sags under the bunny by a
// few mm and a vertex re-enters by about h² g = 2.7e-5 m each substep before it is pushed out
// again), where without body contacts it would lie on the ground; no tet inverted, at most 5
// boundary vertices inside the other body (the friction between them, bunny 0, slab 0.5/0.3,
// moves a pushed-out vertex along the slab's triangle, which can take it back in under a
// neighbouring one). Measured: lowest point 0.1967 m, 3 vertices inside (0 without friction).
TEST(XpbdBodies, BunnyDroppedOnASlabRestsOnIt) {
  const SoftBodyWorld w = conform::bunny_on_slab_world(kBunny, 0.1);
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 180; ++f) sim.step_frame();
  const SimState s = sim.state();
  const FrameDiagnostics d = diagnose(w, s, 180, 3.0);
  const double lowest = test::lowest_y(w, s, 1);
  const int inside = test::penetrating_vertices(w, s);
  EXPECT_EQ(d.non_finite, 0);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_NEAR(lowest, 0.2, 0.01);
  EXPECT_LE(inside, 5);
  // Edges through the other body with neither end inside (the edge contacts' measure): deepest
  // 7.3e-5 m measured; without edge contacts 1.13e-3 m (the slab's top edges poke into the
  // bunny's coarse faces between its contact vertices). Bound: 1e-4 m, an order below that.
  const double edge_depth = ref::BodyContacts(w).overlap(s.x.data()).max_edge_depth;
  EXPECT_LE(edge_depth, 1e-4);
  // physics.body_contacts off: the bunny passes through the slab to the ground.
  SoftBodyWorld off = w;
  off.physics.body_contacts = false;
  ref::ReferenceSimulation through(off);
  for (int f = 0; f < 180; ++f) through.step_frame();
  EXPECT_LT(test::lowest_y(off, through.state(), 1), 0.01);
  std::printf("on the slab: bunny's lowest point %.4f m (slab top 0.2 m), %d vertices inside, deepest edge crossing %.3g m, "
              "KE %.3g J\n",
              lowest, inside, edge_depth, d.kinetic_energy);
}

// Edge against edge: two square bars crossed, the upper's bottom edge meeting the lower's top edge
// halfway between vertices of both (test::crossed_bars_world), so that no vertex of either comes
// near the other body until the edges are 5 cm into each other. The edge contacts must stop the
// upper bar at the crossing (test::expect_crossed_edges_hold). Before them the edges passed
// through each other.
TEST(XpbdBodies, CrossedEdgesDoNotPassThrough) {
  test::expect_crossed_edges_hold([](const SoftBodyWorld& w) { return std::make_unique<ref::ReferenceSimulation>(w); },
                                  "reference");
}

// Body contacts conserve momentum: two bunnies thrown at each other in zero gravity (±1 m/s along
// x, and ∓0.5 m/s along y so that they also shear past each other) collide; the total momentum
// stays 0 to round-off (every push and every friction correction has Σ m Δx = 0, so only rounding
// is left), and at the end no boundary vertex is inside the other body and no tet is inverted.
// With friction (μ_s 0.5, μ_d 0.3) the shear between their centres of mass after the collision is
// smaller than without (friction takes relative tangential motion out, it never adds it).
// Measured: |P| at most 9.3e-11 kg m/s for M = 397 kg; the relative y velocity after 1.5 s
// (−1 m/s at the start; the bunnies' curved faces turn part of the x impact into y) −1.47 m/s
// without friction, −1.13 m/s with.
TEST(XpbdBodies, HeadOnCollisionConservesMomentum) {
  double shear[2] = {0, 0};
  for (int fr = 0; fr < 2; ++fr) {
    const SoftBodyWorld w = conform::head_on_collision_world(kBunny, fr == 1);
    ref::ReferenceSimulation sim(w);
    double max_p = 0;
    int contacts = 0;
    for (int f = 0; f < 90; ++f) {
      sim.step_frame();
      const FrameDiagnostics d = diagnose(w, sim.state(), f, 0);
      max_p = std::max(max_p, d.momentum.norm());
      contacts += d.contacts;
    }
    const std::string what = fr ? "with friction" : "without friction";
    EXPECT_GT(contacts, 0) << "they should meet, " << what;
    // Scale: Σ m |v0| = 2 M · 1.1 m/s; double rounding of 900 substeps of corrections: 1e-10 of it.
    double M = 0;
    for (double wi : w.inv_mass) M += 1 / wi;
    EXPECT_LT(max_p, 1e-10 * M) << "momentum, kg m/s, " << what;
    const SimState s = sim.state();
    EXPECT_EQ(test::penetrating_vertices(w, s), 0) << what;
    const FrameDiagnostics d = diagnose(w, s, 90, 1.5);
    EXPECT_EQ(d.inverted_tets, 0) << what;
    Vec3d v[2] = {Vec3d::Zero(), Vec3d::Zero()};
    for (int k = 0; k < 2; ++k) {
      double m = 0;
      for (int i = w.bodies[static_cast<std::size_t>(k)].vertex_begin; i < w.bodies[static_cast<std::size_t>(k)].vertex_end; ++i) {
        v[k] += s.v[static_cast<std::size_t>(i)] / w.inv_mass[static_cast<std::size_t>(i)];
        m += 1 / w.inv_mass[static_cast<std::size_t>(i)];
      }
      v[k] /= m;
    }
    shear[fr] = v[1].y() - v[0].y();
    std::printf("head-on, %s: max |P| %.3g kg m/s of M = %.1f kg, contacts over the run %d, relative y velocity %.3f m/s\n",
                what.c_str(), max_p, M, contacts, shear[fr]);
  }
  EXPECT_LT(std::abs(shear[1]), std::abs(shear[0]) - 0.1) << "friction should take shear out";
}

// Friction between bodies against Coulomb: a block (one 0.1 m cube of 6 tets) on a pinned slab,
// gravity tilted by θ, both bodies μ_s 0.5 and μ_d 0.3 (the pair's are their means), 40 substeps,
// one iteration, 0.5 s. Above the static angle (tan θ = 0.7 and 1) it slides; the distance is
// bracketed by Coulomb's continuous ½ a t², a = g (sin θ − μ_d cos θ), and the discrete solution of
// a single particle under kinetic friction in the velocity pass, ½ a t (t − h) + g sin θ h t
// (test::coulomb_slide), which leads it by at most g sin θ h t. Measured: 0.40211 in [0.40183,
// 0.40267] and 0.60749 in [0.60696, 0.60790]. Below it (tan θ = 0.4) the block holds only from 4
// iterations (BlockOnASlabSticksFromFourIterations); at one it slides as with μ_d alone, ½ a t² =
// 0.1139 m, measured 0.1135 m: the test asserts it is no faster than that and slower than without
// friction.
TEST(XpbdBodies, BlockSlidingOnASlabFollowsCoulomb) {
  test::expect_block_slide_follows_coulomb(
      [](double tan_theta) {
        const SoftBodyWorld w = test::block_on_slab_world(tan_theta, 40);
        ref::ReferenceSimulation sim(w);
        for (int f = 0; f < 30; ++f) sim.step_frame();
        return test::mean_x(sim.state().x, w.bodies[1]) - test::mean_x(w.x, w.bodies[1]);
      },
      1.0 / 60 / 40, "block on slab");
}

// Static friction between bodies under the sweeps, the ground's rule carried over (body_contact.cpp):
// the body pass after every sweep, each contact's static correction accumulated over the substep's
// passes and kept within μ_s times its accumulated depth, a contact the pass no longer finds inside
// keeping its friction for the substep, kinetic friction lowered from static by at most the slip.
// The block on the pinned slab at tan θ 0.4 (below 0.444, where it holds even with its uphill
// corners sliding: xpbd.cpp) must stick from 4 iterations, at 10 and at 40 substeps: after
// settling it does not move between 0.33 s and 1 s, to 1e-8 m (measured: at most 9.2e-10 m, and
// the same to 5 digits from 0.5 s to 4 s; sliding even at μ_d would move it 1e-4 m a frame). Before (one pass a substep after
// the sweeps, each pass's static test against its own push) it slid as with μ_d alone at every
// iteration count (0.1135 m in 0.5 s at 40 substeps). Measured at 1 and 2 iterations: it slides
// (printed). Above the static angle the slide must not depend on the iterations: tan θ 0.7 and 1,
// 10 substeps, 1, 4 and 16 iterations, inside [test::sweeps_slide_floor, test::coulomb_slide's
// discrete end].
TEST(XpbdBodies, BlockOnASlabSticksFromFourIterations) {
  auto slide = [](double tan_theta, int substeps, int iterations, int frames, double* at20) {
    SoftBodyWorld w = test::block_on_slab_world(tan_theta, substeps);
    w.physics.iterations = iterations;
    ref::ReferenceSimulation sim(w);
    const double x0 = test::mean_x(w.x, w.bodies[1]);
    for (int f = 1; f <= frames; ++f) {
      sim.step_frame();
      if (f == 20 && at20) *at20 = test::mean_x(sim.state().x, w.bodies[1]) - x0;
    }
    return test::mean_x(sim.state().x, w.bodies[1]) - x0;
  };
  for (int substeps : {10, 40})
    for (int iterations : {4, 16}) {
      double early = 0;
      const double stuck = slide(0.4, substeps, iterations, 60, &early);
      EXPECT_LT(std::abs(stuck), 1e-4) << substeps << " substeps, " << iterations << " iterations";
      EXPECT_NEAR(stuck, early, 1e-8) << substeps << " substeps, " << iterations << " iterations";
      std::printf("block on slab, tan 0.4, %d × %d: stuck at %.3g m, moved %.3g m after 0.33 s\n", substeps, iterations,
                  stuck, stuck - early);
    }
  std::printf("block on slab, tan 0.4, 10 substeps, 1 and 2 iterations: slid %.4f, %.4f m in 0.5 s\n",
              slide(0.4, 10, 1, 30, nullptr), slide(0.4, 10, 2, 30, nullptr));
  test::expect_slide_inside_the_sweeps_bracket(
      [&](double tan_theta, int iterations) { return slide(tan_theta, 10, iterations, 30, nullptr); }, "block on slab");
}

TEST(XpbdBodies, VertexJustInsideAThinOverlapIsFound) {
  SoftBodyWorld w;
  w.physics.body_contacts = true;
  Body a;
  a.mesh = "a";
  a.translate = Vec3d(0.15, 1e-11, 0.15);  // a 0.1 m cube, top at y = 1e-11
  add_body(w, test::box_tets(1, 1, 1, 0.1), a, "/bodies/0");
  Body b;
  b.mesh = "b";
  b.translate = Vec3d(0, 0.1, 0);  // 4 × 1 × 4 cubes of 0.1 m, bottom at y = 0
  add_body(w, test::box_tets(4, 1, 4, 0.1), b, "/bodies/1");
  const ref::BodyContacts bc(w);
  std::vector<Vec3d> x = w.x;
  std::vector<char> touched(x.size(), 0);
  EXPECT_EQ(bc.resolve(0, 1, x.data(), w.inv_mass.data(), touched.data()), 4);
}

// BodyContacts::overlap, the diagnostics' count of what is left inside (softmarch simulate):
// a 0.2 m cube A (2 × 2 × 2 cells, x, z in [0, 0.2], y in [−0.2, 0]) and a 0.1 m cube B placed at
// (0.15, −0.05, 0.15). The overlap is the box [0.15, 0.2] × [−0.15, −0.05] × [0.15, 0.2]: B's boundary
// vertices (0.15, −0.05, 0.15) and (0.15, −0.15, 0.15) are inside A, and A's boundary vertex
// (0.2, −0.1, 0.2) (the midpoint of a cube edge) inside B; each is 0.05 m from the other body's
// nearest face. Moved 0.1 m apart along x, none is inside.
TEST(XpbdBodies, OverlapCountsTheVerticesInsideAndTheDeepest) {
  SoftBodyWorld w;
  w.physics.body_contacts = true;
  Body a;
  a.mesh = "a";
  add_body(w, test::box_tets(2, 2, 2, 0.1), a, "/bodies/0");
  Body b;
  b.mesh = "b";
  b.translate = Vec3d(0.15, -0.05, 0.15);
  add_body(w, test::box_tets(1, 1, 1, 0.1), b, "/bodies/1");
  const ref::BodyContacts bc(w);
  const ref::BodyContacts::Overlap o = bc.overlap(w.x.data());
  EXPECT_EQ(o.vertices, 3);
  EXPECT_NEAR(o.max_depth, 0.05, 1e-12);
  EXPECT_EQ(o.body + o.other, 1) << "the pair (0, 1) or (1, 0)";
  std::vector<Vec3d> apart = w.x;
  for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) apart[static_cast<std::size_t>(i)].x() += 0.1;
  const ref::BodyContacts::Overlap none = bc.overlap(apart.data());
  EXPECT_EQ(none.vertices, 0);
  EXPECT_EQ(none.max_depth, 0.0);
  EXPECT_EQ(none.body, -1);
}

// Attachments (core/xpbd.h Attachment). A tet hung from a pinned copy of itself by its four
// corners, each attachment of compliance α: at rest every substep's predict moves a corner by
// g h² (v = 0), and the attachment's solve (λ = 0 at the substep's start, w the corner's inverse
// mass, α̃ = α/h², the target's w 0) closes C = s + g h² to C α̃/(w + α̃). The sag s is a fixed
// point of that map when s (w + α̃) = (s + g h²) α̃, s = g h² α̃ / w = α m g, with no h² term (the
// chain's lag needs a particle between two constraints). The corners sag alike, so the tet's edges
// and volume stay at rest. The map contracts by α̃/(w + α̃) = 0.6 a substep, so rounding (1.4e-17 m
// at 0.1 m) leaves 2.5 times that; the start's swing, damped at d = 5/s as e^(−d t/2), is e^(−25)
// of 4e-5 m after 10 s: asserted 1e-14 m.
TEST(XpbdPhysics, AttachedTetHangsByAlphaMG) {
  const double alpha = 1e-4, g = 9.81;
  SoftBodyWorld w = conform::attached_tet_world(alpha);
  w.physics.damping = 5;
  ASSERT_EQ(w.attachments.size(), 4u);
  ref::ReferenceSimulation sim(w);
  for (int f = 0; f < 600; ++f) sim.step_frame();
  const double sag = alpha * conform::attached_tet_corner_mass() * g;
  const SimState s = sim.state();
  for (int k = 0; k < 4; ++k) {
    const Vec3d d = s.x[static_cast<std::size_t>(4 + k)] - s.x[static_cast<std::size_t>(k)];
    EXPECT_NEAR(d.y(), -sag, 1e-14) << "corner " << k;
    EXPECT_NEAR(Vec3d(d.x(), 0, d.z()).norm(), 0, 1e-14) << "corner " << k;
  }
  EXPECT_NEAR(diagnose(w, s, 600, 10).max_attachment_gap, sag, 1e-14);
  std::printf("attached tet: sag %.9g m against alpha m g = %.9g m\n", -(s.x[4] - s.x[0]).y(), sag);
}

// An attachment's impulses sum to zero (m_p w_p − Σ m_k b_k w_k = 1 − Σ b = 0), so two attached
// bodies in free flight keep their momentum: the same tet pair, neither pinned, thrown apart along
// x and y without gravity, 1 s. The corrections cancel exactly but for rounding: each of a
// particle's n_r = 6 rounded moves a substep (the predict, 3 edges, its tet, its attachment) changes
// Σ m x by up to m √3 ε X at positions |x| ≤ X (ε = 2⁻⁵³), and P = Σ m (x − x_prev)/h carries each
// substep's into the next, so after K substeps |ΔP| ≤ K · 8 m n_r √3 ε X / h (worst case, every
// rounding the same way; 1e-10 kg m/s at 1 s; measured 2.7e-14, a random walk's √K). A correction
// that did not cancel (an impulse of m w Δλ on one side only) would show as 1e-3 kg m/s. The rigid
// attachment holds them together: the gap at the end is the sweep's residual (both sides move).
TEST(XpbdPhysics, AttachedBodiesKeepTheirMomentumInFreeFlight) {
  SoftBodyWorld w = conform::attached_tet_world(0);
  w.physics.gravity = Vec3d::Zero();
  for (int i = 0; i < 4; ++i) {
    w.inv_mass[static_cast<std::size_t>(i)] = w.inv_mass[static_cast<std::size_t>(4 + i)];
    w.v[static_cast<std::size_t>(i)] = Vec3d(1, 0, 0);
    w.v[static_cast<std::size_t>(4 + i)] = Vec3d(0, -0.5, 0.25 * i);
  }
  const FrameDiagnostics d0 = diagnose(w, SimState{w.x, w.v, 0}, 0, 0);
  ref::ReferenceSimulation sim(w);
  for (int f = 1; f <= 60; ++f) {
    sim.step_frame();
    const FrameDiagnostics d = diagnose(w, sim.state(), f, f * w.physics.dt);
    ASSERT_EQ(d.non_finite, 0);
    double X = 0;
    for (const Vec3d& x : sim.state().x) X = std::max(X, x.cwiseAbs().maxCoeff());
    const double h = w.physics.dt / w.physics.substeps, eps = std::ldexp(1.0, -53);
    const double K = f * w.physics.substeps;
    EXPECT_LT((d.momentum - d0.momentum).norm(), K * 8 * conform::attached_tet_corner_mass() * 6 * std::sqrt(3.0) * eps * X / h)
        << "frame " << f;
  }
  const FrameDiagnostics d = diagnose(w, sim.state(), 60, 1);
  std::printf("attached pair in free flight: |dP| %.3g kg m/s of %.3g, gap %.3g m, strain %.3g\n",
              (d.momentum - d0.momentum).norm(), d0.momentum.norm(), d.max_attachment_gap, d.max_edge_strain);
  EXPECT_LT(d.max_attachment_gap, 1e-3);
}
