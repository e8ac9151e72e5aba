// The `optimized` sdf backend: the flat float program, 8 SIMD lanes, TBB over batches.
#include "optimized/cpu/backend.h"

#include "optimized/cpu/sdf_program.h"
#include "reference/sdf/sdf.h"

namespace softmarch::opt {
namespace {

class ProgramField final : public SdfField {
 public:
  explicit ProgramField(const SdfNode& tree) : program_(tree), info_(ref::analyze(tree)) {}
  void distance(std::span<const Vec3d> points, std::span<double> out) const override { program_.distance(points, out); }
  SdfFieldInfo info() const override { return info_; }  // the same guarantees as the tree

 private:
  SdfProgram program_;
  SdfFieldInfo info_;
};

class OptimizedSdfBackend final : public SdfBackend {
 public:
  std::string name() const override { return "optimized"; }
  BackendRole role() const override { return BackendRole::Optimized; }
  std::string description() const override {
#if SOFTMARCH_SIMD_AVX2
    return "optimized/cpu: flat float program, AVX2 8 lanes, TBB";
#else
    return "optimized/cpu: flat float program, scalar 8-lane fallback, TBB";
#endif
  }
  std::unique_ptr<SdfField> compile(const SdfNode& tree, std::string*) const override {
    return std::make_unique<ProgramField>(tree);
  }
};

}  // namespace

void register_sdf_backend(Registry& r) { r.add(std::make_unique<OptimizedSdfBackend>()); }

}  // namespace softmarch::opt
