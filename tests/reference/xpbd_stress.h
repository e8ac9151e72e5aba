// Shared by the reference XPBD tests: run a world for some frames and keep what the stress checks
// read (finiteness, the largest kinetic energy, ground penetration and inverted tets, the last frame).
#pragma once

#include <algorithm>

#include "core/xpbd.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"

namespace softmarch::test {

struct StressOutcome {
  bool finite = true;  // false from the first frame with a non-finite particle (the run stops there)
  double max_kinetic = 0, max_penetration = 0;
  int max_inverted = 0;
  FrameDiagnostics last;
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

}  // namespace softmarch::test
