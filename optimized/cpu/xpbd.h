// softmarch/optimized/cpu/xpbd.h — the optimized XPBD solver: the reference's physics (same loop,
// same constraints, same collision and friction rules; reference/xpbd/xpbd.cpp) in float SoA,
// with every body's constraints partitioned by greedy graph colouring. The constraints of one
// colour share no particle, so they are solved 8 at a time (simd.h) and, for big bodies, in
// parallel; bodies are stepped concurrently (TBB). Colour order and the order inside a colour are
// fixed, so the result is bitwise the same for any thread count, and the same as the reference's
// Gauss–Seidel on the colour-ordered world up to float rounding (colour_ordered()).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/xpbd.h"

namespace softmarch::opt {

// The world with each body's edges and tets reordered by colour (stable inside a colour): the
// order the optimized solver uses. The reference stepping this world does the same arithmetic
// in double, which is what the twin test compares against.
SoftBodyWorld colour_ordered(const SoftBodyWorld& world);

struct XpbdColouring {
  int edge_colours = 0, tet_colours = 0;  // the most over the bodies
  // Per edge and per tet of the world: its colour within its body (−1: an inactive constraint).
  std::vector<int> edge_colour, tet_colour;
};
XpbdColouring colouring_summary(const SoftBodyWorld& world);

// The optimized backend's caveats on a world it takes (SimulateBackend::caveats): a body whose
// float positions, of its size relative to its origin, round by more than half of gravity's pull
// in one substep (2 u X > g h², u = 2⁻²⁴): its resting state can be off by more than gravity's
// own effect (tests/optimized/xpbd_test.cpp, HangingChainClosedFormInFloat, derives the bound
// 2 u X / (g h²) on the relative error of a hanging chain's elongation). Empty when none.
std::vector<std::string> float_caveats(const SoftBodyWorld& world);

struct OptimizedXpbdOptions {
  // Cull the SDF world's objects by their boxes against each body's (on by default; off only to
  // test that culling changes no bit).
  bool cull_sdf = true;
  // Solve the constraint colours with the AVX-512 (x86-64-v4) build of the sweeps where the CPU
  // has it (on by default; off only to test that it changes no bit, and where AVX-512 runs slower).
  bool avx512 = true;
  // Step every body substep by substep whenever any two may meet, instead of only those that may
  // (off by default; on only to test that stepping the others alone changes no bit).
  bool lockstep_all = false;
  // Find body contacts with the reference's search (a grid per pair) instead of the per-body box
  // hierarchies of body_contact.h (off by default; on only to test that they give the same bits).
  bool reference_contact_search = false;
};
// Whether this build and this CPU take the sweeps' AVX-512 build (OptimizedXpbdOptions::avx512).
bool avx512_sweeps_available();

std::unique_ptr<Simulation> make_optimized_simulation(const SoftBodyWorld& world, const OptimizedXpbdOptions& opts = {});

// Registers the `optimized` backend of the simulate capability.
void register_simulate_backend(Registry& r);

}  // namespace softmarch::opt
