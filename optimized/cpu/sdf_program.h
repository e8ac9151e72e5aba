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

class SdfProgram {
 public:
  explicit SdfProgram(const SdfNode& tree);
  // Signed distances at `points` (converted to float) into `out`. Deterministic: each point's
  // value depends only on that point, whatever the number of threads.
  void distance(std::span<const Vec3d> points, std::span<double> out) const;
  // One batch of 8 points in SoA float layout (x[8], y[8], z[8]) → d[8].
  void distance8(const float* x, const float* y, const float* z, float* d) const;
  std::size_t size() const { return code_.size(); }

  const std::vector<Instr>& code() const { return code_; }
  int distance_registers() const { return n_dist_; }
  int point_registers() const { return n_point_; }
  int root() const { return root_; }

 private:
  int compile(const SdfNode& n, int point_reg);
  std::vector<Instr> code_;
  int n_dist_ = 0, n_point_ = 1, root_ = 0;
};

}  // namespace softmarch::opt
