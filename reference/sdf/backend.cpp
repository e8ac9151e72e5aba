// The reference SDF backend: the tree evaluated as it stands, in double precision.
#include "reference/sdf/backend.h"

#include "reference/sdf/sdf.h"

namespace softmarch::ref {
namespace {

class ReferenceField final : public SdfField {
 public:
  explicit ReferenceField(const SdfNode& tree) : tree_(tree), info_(analyze(tree)) {}
  void distance(std::span<const Vec3d> points, std::span<double> out) const override {
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = ref::distance(tree_, points[i]);
  }
  SdfFieldInfo info() const override { return info_; }

 private:
  SdfNode tree_;
  SdfFieldInfo info_;
};

class ReferenceSdfBackend final : public SdfBackend {
 public:
  std::string name() const override { return "reference"; }
  BackendRole role() const override { return BackendRole::Reference; }
  std::string description() const override { return "reference/sdf: Quilez formulas, double, plain recursion"; }
  std::unique_ptr<SdfField> compile(const SdfNode& tree, std::string*) const override {
    return std::make_unique<ReferenceField>(tree);
  }
};

}  // namespace

void register_sdf_backend(Registry& r) { r.add(std::make_unique<ReferenceSdfBackend>()); }

}  // namespace softmarch::ref
