// The `cuda` sdf backend (host side): compiles the tree with the optimized program compiler and
// runs it through kernel.cu.
#include <memory>
#include <string>
#include <vector>

#include "optimized/cpu/sdf_program.h"
#include "optimized/cuda/backend.h"
#include "optimized/cuda/kernel.h"
#include "reference/sdf/sdf.h"

namespace softmarch::cuda {
namespace {

class CudaField final : public SdfField {
 public:
  explicit CudaField(const SdfNode& tree) : program_(tree), info_(ref::analyze(tree)) {}
  void distance(std::span<const Vec3d> points, std::span<double> out) const override {
    std::vector<float> xyz(points.size() * 3), res(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      for (int k = 0; k < 3; ++k) xyz[3 * i + k] = static_cast<float>(points[i][k]);
    evaluate(program_.code().data(), static_cast<int>(program_.code().size()), program_.root(), xyz.data(), res.data(),
             static_cast<int>(points.size()));
    for (std::size_t i = 0; i < res.size(); ++i) out[i] = res[i];
  }
  SdfFieldInfo info() const override { return info_; }
  bool fits() const {
    return program_.distance_registers() <= kMaxDistanceRegisters && program_.point_registers() <= kMaxPointRegisters;
  }

 private:
  opt::SdfProgram program_;
  SdfFieldInfo info_;
};

class CudaSdfBackend final : public SdfBackend {
 public:
  std::string name() const override { return "cuda"; }
  BackendRole role() const override { return BackendRole::Gpu; }
  std::string description() const override { return "optimized/cuda: the flat float program, one thread per point"; }
  std::string unavailable_reason() const override { return device_problem(); }
  std::unique_ptr<SdfField> compile(const SdfNode& tree, std::string* why) const override {
    auto f = std::make_unique<CudaField>(tree);
    if (!f->fits()) {
      if (why) *why = "the program needs more registers than a CUDA thread holds (" + std::to_string(kMaxDistanceRegisters) +
                      " distances, " + std::to_string(kMaxPointRegisters) + " points)";
      return nullptr;
    }
    return f;
  }
};

}  // namespace

void register_sdf_backend(Registry& r) { r.add(std::make_unique<CudaSdfBackend>()); }

}  // namespace softmarch::cuda
