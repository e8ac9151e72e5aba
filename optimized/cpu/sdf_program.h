// softmarch/optimized/cpu/sdf_program.h — the SDF tree compiled into a flat program of float
// instructions, evaluated 8 points at a time (simd.h) and over batches in parallel with TBB.
// Same formulas as reference/sdf (Quilez), float instead of double, no recursion, no branches
// per lane (selects instead).
#pragma once

#include <span>
#include <vector>

#include "core/math.h"
#include "core/sdf_node.h"
#include "optimized/cpu/sdf_interp.h"

namespace softmarch::opt {

class SdfProgram;

// Pruned programs over a box (the object's), in an octree (after Keeter 2020's hierarchical
// tiles and the per-cell pruned programs of Lipschitz pruning): each cell holds the pruning of
// its parent's program for the ball around the cell, so finding the program for a set of points
// is a descent to the smallest cell that holds their box, not a pruning per use.
class PruneTree {
 public:
  PruneTree() = default;
  // Builds the octree over [lo, hi] for `program`: cells are split while their program has at
  // least `min_size` instructions and the depth is below `max_depth`.
  PruneTree(const SdfProgram& program, const float lo[3], const float hi[3], int max_depth = 4, std::size_t min_size = 16);
  // The code to evaluate at points inside [lo, hi] (the full program's when no cell holds the
  // box), and its primitive count.
  const std::vector<Instr>& code_for(const float lo[3], const float hi[3], int* leaves) const;
  std::size_t cells() const { return nodes_.size(); }

 private:
  struct Node {
    float lo[3], hi[3];
    int child = -1;     // first of 8 children, or -1
    int code = 0;       // index into codes_
  };
  std::vector<Node> nodes_;
  std::vector<std::vector<Instr>> codes_;
  std::vector<int> leaves_;
  const SdfProgram* program_ = nullptr;
};

class SdfProgram {
 public:
  explicit SdfProgram(const SdfNode& tree);
  // Signed distances at `points` (converted to float) into `out`. Deterministic: each point's
  // value depends only on that point, whatever the number of threads.
  void distance(std::span<const Vec3d> points, std::span<double> out) const;
  // One batch of 8 points in SoA float layout (x[8], y[8], z[8]) → d[8].
  void distance8(const float* x, const float* y, const float* z, float* d) const;

  // The program for points given relative to `origin` (world = origin + point; a soft body's float
  // positions, optimized/cpu/xpbd.cpp): each transform of the query point takes its translation
  // less the origin, in double, rounded once to float, so the point's rounding stays that of its
  // size. An instruction that reads the query point itself (a primitive with no transform of its
  // own, a displacement or a clip outside any transform) reads the world point instead (point
  // register point_registers(); *world set), which the caller supplies.
  std::vector<Instr> relative_to(const double origin[3], bool* world) const;
  // Evaluates `code` (relative_to's) at 8 points: x, y, z relative to the origin, xw, yw, zw the
  // world points (read only where *world was set).
  void distance8(const std::vector<Instr>& code, const float* x, const float* y, const float* z, const float* xw,
                 const float* yw, const float* zw, float* d) const;
  std::size_t size() const { return code_.size(); }

  // Pruning for a region (after Keeter 2020's per-tile interval pruning, with Lipschitz bounds in
  // place of interval arithmetic): the instructions needed to evaluate the program at any point
  // within `radius` of `centre` (world units). A min or max whose one operand lies below (above)
  // the other over the whole ball — the operand's float value at the centre ± its world Lipschitz
  // bound × radius, widened by twice a float error bound — keeps only that operand (a copy, or a
  // negation for a subtraction's second operand), and what only the other operand needed is
  // dropped. At every point of the ball the pruned program gives the same bits as the full one.
  // Returns false (and leaves *out alone) when nothing is pruned; *leaves: primitives kept.
  bool prune(const float centre[3], float radius, std::vector<Instr>* out, int* leaves) const;
  // The same, starting from `from` (the program or a pruning of it, for a ball that holds this one).
  bool prune(const std::vector<Instr>& from, const float centre[3], float radius, std::vector<Instr>* out,
             int* leaves) const;
  int leaves() const { return leaves_; }

  const std::vector<Instr>& code() const { return code_; }
  int distance_registers() const { return n_dist_; }
  int point_registers() const { return n_point_; }
  int root() const { return root_; }

 private:
  int compile(const SdfNode& n, int point_reg);
  int emit(const Instr& in, double lipschitz);
  std::vector<Instr> code_;
  int n_dist_ = 0, n_point_ = 1, root_ = 0, leaves_ = 0;
  std::vector<double> point_scale_{1.0};  // per point register: the product of the scales above it
  std::vector<double> lip_, frame_;       // per distance register: world Lipschitz bound, frame scale
  std::vector<Vec3d> translate_;          // per instruction: a transform's translation in double
};

}  // namespace softmarch::opt
