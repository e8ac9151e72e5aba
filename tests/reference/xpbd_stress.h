// Shared by the reference XPBD tests: run a world for some frames and keep what the stress checks
// read (finiteness, the largest kinetic energy, ground penetration and inverted tets, the last frame).
#pragma once

#include <algorithm>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "core/xpbd.h"
#include "reference/xpbd/body_contact.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"

namespace softmarch::test {

struct StressOutcome {
  bool finite = true;  // false from the first frame with a non-finite particle (the run stops there)
  double max_kinetic = 0, max_penetration = 0;
  int max_inverted = 0;
  FrameDiagnostics last;
  std::string trouble;  // the first frame's Simulation::trouble() that was not empty, "" when none
};

inline StressOutcome run_stress(const SoftBodyWorld& w, int frames) {
  StressOutcome o;
  ref::ReferenceSimulation sim(w);
  for (int f = 1; f <= frames; ++f) {
    sim.step_frame();
    o.last = diagnose(w, sim.state(), f, f * w.physics.dt);
    if (o.last.non_finite > 0) {
      o.finite = false;
      break;
    }
    o.max_kinetic = std::max(o.max_kinetic, o.last.kinetic_energy);
    o.max_penetration = std::max(o.max_penetration, o.last.max_ground_penetration);
    o.max_inverted = std::max(o.max_inverted, o.last.inverted_tets);
    if (o.trouble.empty()) o.trouble = sim.trouble();
  }
  return o;
}

// How far the particles of w moved along x on average after `frames` frames (the block on an
// incline); *at20, when given, the same after frame 20.
inline double mean_x_shift(const SoftBodyWorld& w, int frames, double* at20) {
  ref::ReferenceSimulation sim(w);
  for (int f = 1; f <= frames; ++f) {
    sim.step_frame();
    if (f == 20 && at20) *at20 = mean_x(sim.state().x) - mean_x(w.x);
  }
  return mean_x(sim.state().x) - mean_x(w.x);
}

// Body b's lowest point.
inline double lowest_y(const SoftBodyWorld& w, const SimState& s, int b) {
  const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(b)];
  double y = kInf;
  for (int i = r.vertex_begin; i < r.vertex_end; ++i) y = std::min(y, s.x[static_cast<std::size_t>(i)].y());
  return y;
}

// Boundary vertices of either of bodies 0 and 1 inside the other (a push of the vertex contacts
// on a copy counts them).
inline int penetrating_vertices(const SoftBodyWorld& w, const SimState& s) {
  const ref::BodyContacts bc(w);
  std::vector<Vec3d> x = s.x;
  std::vector<char> touched(x.size(), 0);
  using Part = ref::BodyContacts::Part;
  const Aabb b0 = bc.box(0, x.data()), b1 = bc.box(1, x.data());
  const int first = bc.resolve(0, 1, b0, b1, x.data(), w.inv_mass.data(), touched.data(), nullptr, nullptr, true, Part::Vertices);
  return first + bc.resolve(1, 0, bc.box(1, x.data()), bc.box(0, x.data()), x.data(), w.inv_mass.data(), touched.data(), nullptr,
                            nullptr, true, Part::Vertices);
}

// The checks of the crossed-bars tests (test::crossed_bars_world; XpbdBodies and XpbdTwin), given
// a maker of the simulation: at 0.2, 1 and 2 m/s the upper bar's edge meets the lower's with no
// vertex near, and the edge contacts must hold it. Over 0.5 s, after every frame: no vertex of
// either bar inside the other, and the deepest point of an edge through the other body (overlap's
// max_edge_depth) at most v h, one substep's approach, which the pass after the sweeps takes out
// (with vertex contacts alone the edges pass through until vertices meet, 5 cm in); at the end the
// upper bar no longer approaches (mean vertical velocity ≥ 0 less 1 mm/s: restitution 0).
inline void expect_crossed_edges_hold(const std::function<std::unique_ptr<Simulation>(const SoftBodyWorld&)>& make,
                                      const std::string& label) {
  for (const double speed : {0.2, 1.0, 2.0}) {
    const SoftBodyWorld w = crossed_bars_world(0.01, speed);
    const ref::BodyContacts rule(w);
    const double h = w.physics.dt / w.physics.substeps;
    auto sim = make(w);
    double worst = 0;
    int most_inside = 0;
    for (int f = 1; f <= 30; ++f) {
      sim->step_frame();
      const ref::BodyContacts::Overlap o = rule.overlap(sim->state().x.data());
      worst = std::max(worst, o.max_edge_depth);
      most_inside = std::max(most_inside, o.vertices);
    }
    const SoftBodyRange& upper = w.bodies[1];
    double vy = 0;
    for (int i = upper.vertex_begin; i < upper.vertex_end; ++i) vy += sim->state().v[static_cast<std::size_t>(i)].y();
    vy /= upper.vertex_end - upper.vertex_begin;
    EXPECT_EQ(most_inside, 0) << label << ", " << speed << " m/s";
    EXPECT_LE(worst, speed * h) << label << ", " << speed << " m/s";
    EXPECT_GE(vy, -1e-3) << label << ", " << speed << " m/s";
    std::printf("%s, crossed bars at %.1f m/s: deepest edge crossing %.3g m (v h %.3g m), end velocity %.3g m/s\n",
                label.c_str(), speed, worst, speed * h, vy);
  }
}

// The rule for an edge with an end at a vertex contact of the pair (body_contact.cpp, edge
// contacts): it is pushed when the point it would push lies deeper than BodyContacts::deep_edge()
// = 2 |g| h² (what a resting contact re-enters in a substep, twice), else left to the vertex
// contact. The crossed bars (crossed_bars_world) with the upper's bottom edge `depth` below the
// lower's ridge (no vertex near the other body) and, as the held list of the pair (upper, lower),
// a vertex contact at one end of the crossing edge (the bottom-edge vertex at z = 0.05); one pass
// of `resolve(w, rule, x, held)` (a pass over the pair (1, 0), Part::Both, no friction). Checked:
// in zero gravity (deep_edge 0) a 5 mm crossing is pushed out (before, an edge at a vertex contact
// was always left: 5 mm stayed); with gravity (deep_edge 5.45e-5 m at 600 substeps a second) a
// 5 mm crossing is pushed and a 20 µm one is left, which the same pass without the held vertex
// pushes. Pushed means a push and the edges' overlap afterwards below 0.6 of what it was: one push
// takes the point out through the lower bar's nearest face, whose normal is 45° off the vertical,
// so it lifts the edge at the ridge by the depth / √2 and leaves half of the overlap (measured 0.51
// of it; the crossed bars hold over the substeps' passes, CrossedEdgesDoNotPassThrough); not pushed
// means no push and the overlap unchanged, bit for bit.
using ResolveWithHeld =
    std::function<int(const SoftBodyWorld&, const ref::BodyContacts&, std::vector<Vec3d>&, ref::BodyContacts::HeldList*)>;
inline void expect_edge_at_vertex_contact_rule(const ResolveWithHeld& resolve, const std::string& label) {
  struct Case {
    double depth;
    bool gravity, held, pushed;
  };
  for (const Case c : {Case{5e-3, false, true, true}, Case{5e-3, true, true, true}, Case{2e-5, true, true, false},
                       Case{2e-5, true, false, true}}) {
    SoftBodyWorld w = crossed_bars_world(-c.depth, 0);
    if (c.gravity) w.physics.gravity = Vec3d(0, -9.81, 0);
    const ref::BodyContacts rule(w);
    if (c.gravity) {
      EXPECT_NEAR(rule.deep_edge(), 2 * 9.81 / (600.0 * 600.0), 1e-15) << label;
    }
    int v = -1;
    for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i)
      if ((w.x[static_cast<std::size_t>(i)] - Vec3d(0.25, -c.depth, 0.05)).norm() < 1e-9) v = i;
    ASSERT_GE(v, 0) << label << ": the bottom-edge vertex at z = 0.05";
    ref::BodyContacts::HeldList held;
    if (c.held) {
      ref::BodyContacts::Held h;
      h.p = v;
      held.push_back(h);
    }
    std::vector<Vec3d> x = w.x;
    const double before = rule.overlap(x.data()).max_edge_depth;
    const int pushes = resolve(w, rule, x, &held);
    const double after = rule.overlap(x.data()).max_edge_depth;
    const std::string what = label + ", crossing " + std::to_string(c.depth) + " m" + (c.gravity ? ", gravity" : "") +
                             (c.held ? ", an end held" : ", no end held");
    EXPECT_GT(before, 0.5 * c.depth) << what;
    if (c.pushed) {
      EXPECT_GE(pushes, 1) << what;
      EXPECT_LT(after, 0.6 * before) << what;
    } else {
      EXPECT_EQ(pushes, 0) << what;
      EXPECT_EQ(after, before) << what;
    }
    std::printf("%s: edge depth %.3g -> %.3g m, %d pushes\n", what.c_str(), before, after, pushes);
  }
}

}  // namespace softmarch::test
