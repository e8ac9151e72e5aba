// Reference SDF: values at known points, materials, gradients, exactness/Lipschitz/bounds claims.
#include <gtest/gtest.h>

#include "conformance/truth.h"
#include "core/scene.h"
#include "reference/sdf/primitives.h"
#include "reference/sdf/sdf.h"

#include <random>

using namespace softmarch;

namespace {
SdfNode node(const char* json) { return parse_sdf_json(json, "test", ""); }
}  // namespace

TEST(SdfPrimitives, KnownValues) {
  EXPECT_DOUBLE_EQ(ref::sd_sphere({2, 0, 0}, 0.5), 1.5);
  EXPECT_DOUBLE_EQ(ref::sd_box({2, 0, 0}, {1, 1, 1}), 1.0);
  EXPECT_DOUBLE_EQ(ref::sd_box({0, 0, 0}, {1, 2, 3}), -1.0);
  EXPECT_NEAR(ref::sd_box({2, 2, 0}, {1, 1, 1}), std::sqrt(2.0), 1e-15);
  EXPECT_DOUBLE_EQ(ref::sd_plane({0, 3, 0}, {0, 1, 0}, 1), 2.0);
  EXPECT_DOUBLE_EQ(ref::sd_torus({1, 0, 0}, 1, 0.25), -0.25);
  EXPECT_DOUBLE_EQ(ref::sd_capsule({0, 2, 0}, {0, 0, 0}, {0, 1, 0}, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(ref::sd_capsule({1, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0.5), 0.5);  // degenerate segment
  EXPECT_DOUBLE_EQ(ref::sd_capped_cylinder({0, 0, 0}, 1, 2), -1.0);
  EXPECT_DOUBLE_EQ(ref::sd_capped_cone({0, 2, 0}, 1, 1, 0.5), 1.0);
  EXPECT_DOUBLE_EQ(ref::sd_ellipsoid({0, 0, 0}, {1, 2, 3}), -1.0);
  EXPECT_NEAR(ref::sd_octahedron({1, 1, 1}, 1), 2.0 / std::sqrt(3.0), 1e-15);
  EXPECT_DOUBLE_EQ(ref::sd_octahedron({2, 0, 0}, 1), 1.0);
}

TEST(SdfPrimitives, SminBracketsMin) {
  for (double a : {-1.0, 0.0, 0.3})
    for (double b : {-0.5, 0.05, 0.31}) {
      const double s = ref::smin(a, b, 0.2);
      EXPECT_LE(s, std::min(a, b));
      EXPECT_GE(s, std::min(a, b) - 0.2 / 4 - 1e-16);
    }
}

TEST(SdfTree, TransformsAndMaterials) {
  const SdfNode n = node(R"({"op": "union", "children": [
      {"shape": "sphere", "radius": 1, "translate": [3, 0, 0], "scale": 2, "material": {"color": [1, 0, 0]}},
      {"shape": "box", "half_extents": [1, 1, 1], "rotate_deg": [0, 0, 45], "material": {"color": [0, 1, 0]}}]})");
  // the scaled sphere has radius 2 around (3, 0, 0)
  const auto s = ref::evaluate(n, {6, 0, 0});
  EXPECT_NEAR(s.distance, 1.0, 1e-15);
  EXPECT_EQ(s.color, Vec3d(1, 0, 0));
  // the box turned 45 degrees about z reaches sqrt(2) along y
  EXPECT_NEAR(ref::distance(n, {0, -1.5, 0}), 1.5 - std::sqrt(2.0), 1e-12);
  EXPECT_EQ(ref::evaluate(n, {0, -1.5, 0}).color, Vec3d(0, 1, 0));
  EXPECT_EQ(ref::evaluate(node(R"({"shape": "sphere", "radius": 1})"), {0, 0, 0}).color, ref::kDefaultColor);
}

TEST(SdfTree, SmoothBlendsColours) {
  const SdfNode n = node(R"({"op": "smooth_union", "k": 1, "children": [
      {"shape": "sphere", "radius": 1, "translate": [-1, 0, 0], "material": {"color": [1, 0, 0]}},
      {"shape": "sphere", "radius": 1, "translate": [1, 0, 0], "material": {"color": [0, 0, 1]}}]})");
  const auto s = ref::evaluate(n, {0, 2, 0});
  EXPECT_NEAR(s.color.x(), 0.5, 1e-12);
  EXPECT_NEAR(s.color.z(), 0.5, 1e-12);
}

TEST(SdfTree, AnalyticGradientMatchesDifferences) {
  const SdfNode m = node(R"({"op": "smooth_union", "k": 0.3, "rotate_deg": [10, 20, 30], "translate": [0.1, 0.2, 0.3], "scale": 1.3, "children": [
      {"shape": "torus", "major_radius": 0.6, "minor_radius": 0.2},
      {"op": "subtraction", "children": [{"shape": "round_box", "half_extents": [0.5, 0.3, 0.4], "radius": 0.05},
        {"shape": "capsule", "a": [0, -1, 0], "b": [0, 1, 0], "radius": 0.1}]}]})");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  int compared = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3d p(u(rng), u(rng), u(rng));
    const Vec3d g = ref::evaluate_with_gradient(m, p).gradient;
    const Vec3d fd = ref::gradient_fd(m, p, 1e-6);
    const Vec3d fd2 = ref::gradient_fd(m, p, 1e-4);
    if ((fd - fd2).norm() > 1e-4) continue;  // near a crease: differences disagree, skip
    ++compared;
    EXPECT_LT((g - fd).norm(), 1e-6) << "at " << p.transpose() << " (seed 3)";
  }
  EXPECT_GT(compared, 1500);
}

TEST(SdfAnalysis, ExactnessLipschitzAndBounds) {
  EXPECT_EQ(ref::exactness(node(R"({"shape": "box", "half_extents": [1, 1, 1]})")), Exactness::Exact);
  EXPECT_EQ(ref::exactness(node(R"({"shape": "ellipsoid", "radii": [1, 2, 4]})")), Exactness::Bound);
  EXPECT_DOUBLE_EQ(ref::lipschitz(node(R"({"shape": "ellipsoid", "radii": [1, 2, 4]})")), 1.0);
  EXPECT_EQ(ref::exactness(node(R"({"op": "union", "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 1}]})")),
            Exactness::Bound);
  EXPECT_EQ(ref::exactness(node(R"({"op": "onion", "thickness": 0.1, "children": [{"shape": "sphere", "radius": 1}]})")),
            Exactness::Exact);
  const Aabb b = ref::bounds(node(R"({"shape": "sphere", "radius": 1, "translate": [1, 2, 3]})"));
  EXPECT_EQ(b.lo, Vec3d(0, 1, 2));
  EXPECT_EQ(b.hi, Vec3d(2, 3, 4));
  const Aabb p = ref::bounds(node(R"({"shape": "plane", "normal": [0, 1, 0], "offset": 2})"));
  EXPECT_EQ(p.hi.y(), 2);
  EXPECT_EQ(p.lo.y(), -kInf);
  EXPECT_FALSE(ref::bounds(node(R"({"shape": "plane", "normal": [0, 1, 1]})")).bounded());
  const Aabb smooth = ref::bounds(node(R"({"op": "smooth_union", "k": 0.4, "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 1}]})"));
  EXPECT_DOUBLE_EQ(smooth.hi.x(), 1.1);  // grown by k/4
}

// Named regression: the ellipsoid at its centre is finite (−min r).
TEST(SdfBadCases, EllipsoidCentreIsFinite) {
  EXPECT_DOUBLE_EQ(ref::sd_ellipsoid({0, 0, 0}, {0.6, 0.3, 0.4}), -0.3);
}

// The shrunk counterexample of SdfProperties.LipschitzBoundHolds (RapidCheck seed
// 12862637221809166355): radii (0.10, 0.12, 0.12), two points 1e-9 from the centre along x and y.
// Quilez's improved formula jumps from −0.10 to −0.12 there; ours does not.
TEST(SdfBadCases, QuilezEllipsoidIsNotLipschitzAtTheCentre) {
  const Vec3d r(0.10, 0.12, 0.12), a(1e-9, 0, 0), b(0, 1e-9, 0);
  const double jump = std::abs(ref::sd_ellipsoid_quilez(a, r) - ref::sd_ellipsoid_quilez(b, r));
  EXPECT_GT(jump, 1e6 * (a - b).norm());  // no Lipschitz bound near 1 survives
  EXPECT_LE(std::abs(ref::sd_ellipsoid(a, r) - ref::sd_ellipsoid(b, r)), (a - b).norm() * (1 + 1e-12));
}

TEST(Truth, EllipsoidDistanceMatchesSphereAndAxes) {
  EXPECT_NEAR(conform::ellipsoid_distance({1, 1, 1}, {2, 0, 0}), 1.0, 1e-12);
  EXPECT_NEAR(conform::ellipsoid_distance({3, 2, 1}, {0, 0, 5}), 4.0, 1e-12);
  EXPECT_NEAR(conform::ellipsoid_distance({3, 2, 1}, {0, 0, 0}), -1.0, 1e-12);
  EXPECT_NEAR(conform::ellipsoid_distance({1.0, 1.0, 1.0}, {0.3, 0.4, 0}), -0.5, 1e-12);
}
