// Shared by the reference XPBD tests: run a world for some frames and keep what the stress checks
// read (finiteness, the largest kinetic energy, ground penetration and inverted tets, the last frame).
#pragma once

#include <algorithm>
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

// Boundary vertices of either of bodies 0 and 1 inside the other (a push on a copy counts them).
inline int penetrating_vertices(const SoftBodyWorld& w, const SimState& s) {
  const ref::BodyContacts bc(w);
  std::vector<Vec3d> x = s.x;
  std::vector<char> touched(x.size(), 0);
  return bc.resolve(0, 1, x.data(), w.inv_mass.data(), touched.data()) +
         bc.resolve(1, 0, x.data(), w.inv_mass.data(), touched.data());
}

}  // namespace softmarch::test
