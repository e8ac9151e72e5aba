// softmarch/optimized/cpu/raymarch.h — the optimized sphere tracer: the same image as
// reference/raymarch, fast. The world is split into objects (the children of top-level unions);
// spheres get a closed-form path, every other object a flat float program (sdf_program.h). A BVH
// over the objects' boxes gives each packet of 8 rays (a 4×2 pixel block) the objects its rays
// can reach, and the interval of t where they can; rays march 8 lanes at a time (simd.h), with
// over-relaxed steps and Keinert et al.'s fall-back, each evaluation of an object's program
// pruned to the cell of space its lanes are in (sdf_program.h PruneTree), over tiles in parallel (TBB). Shadow rays,
// ambient occlusion and per-lane colour evaluation run only when the scene needs them.
// Deterministic: every pixel depends only on its packet, whatever the number of threads.
#pragma once

#include <memory>

#include "core/backend.h"
#include "core/render.h"
#include "core/scene.h"

namespace softmarch::opt {

struct RaymarchLayout {
  int objects = 0, spheres = 0, programs = 0, unbounded = 0, multi_color = 0, bvh_nodes = 0;
  int pruned_cells = 0;  // cells of the programs' pruning trees (sdf_program.h PruneTree)
};

struct OptimizedRaymarchOptions {
  // Each program of 16 instructions or more gets a tree of pruned programs over its box
  // (sdf_program.h PruneTree), and every evaluation of a packet's lanes (primary and shadow
  // steps, normal taps) runs the program of the smallest cell that holds their points: the same
  // bits either way (tested); off only to measure what it saves.
  bool prune = true;
};

// Compiles the scene (objects, programs, BVH) once; render() is then called per frame.
std::unique_ptr<Renderer> make_optimized_renderer(const Scene& scene, RaymarchLayout* layout = nullptr,
                                                  const OptimizedRaymarchOptions& opts = {});

void register_render_backend(Registry& r);

}  // namespace softmarch::opt
