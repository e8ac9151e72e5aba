// The `cgal` sdf backend: signed distance to a fine parametric tessellation (core/tessellate.h),
// unsigned distance by CGAL's AABB tree, sign by Side_of_triangle_mesh. Its surface lies within
// the tessellation's Hausdorff bound h of the true surface, so for any point p
// | |f_true(p)| − d_mesh(p) | ≤ h (distance to a set is 1-Lipschitz in the set's Hausdorff metric).
#include "core/tessellate.h"
#include "oracles/cgal/cgal.h"

namespace softmarch::cgal {
namespace {

constexpr double kRelativeError = 2e-4;  // target Hausdorff bound / primitive size

class CgalField final : public SdfField {
 public:
  explicit CgalField(Tessellation t) : tess_(std::move(t)), oracle_(tess_.mesh) {}
  void distance(std::span<const Vec3d> points, std::span<double> out) const override {
    oracle_.signed_distance(points, out);
  }
  SdfFieldInfo info() const override {
    SdfFieldInfo i;
    i.exactness = Exactness::Exact;  // exact distance to its own mesh
    i.lipschitz = 1.0;
    i.bounds = tess_.mesh.bounds();
    i.surface_error = tess_.hausdorff_bound;
    return i;
  }

 private:
  Tessellation tess_;
  TriangleMeshOracle oracle_;
};

class CgalSdfBackend final : public SdfBackend {
 public:
  std::string name() const override { return "cgal"; }
  BackendRole role() const override { return BackendRole::Oracle; }
  std::string description() const override {
    return version() + ": AABB-tree distance and Side_of_triangle_mesh on a parametric tessellation";
  }
  std::unique_ptr<SdfField> compile(const SdfNode& tree, std::string* why) const override {
    auto t = tessellate(tree, kRelativeError, why);
    if (!t) return nullptr;
    return std::make_unique<CgalField>(std::move(*t));
  }
};

}  // namespace

void register_sdf_backend(Registry& r) { r.add(std::make_unique<CgalSdfBackend>()); }

}  // namespace softmarch::cgal
