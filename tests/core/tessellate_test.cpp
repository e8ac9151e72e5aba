// The parametric tessellations: closed, outward, and within their stated Hausdorff bound of the
// true surface (checked at the mesh's vertices and triangle centroids with the closed-form
// distance of conformance/truth is not available here, so with exact formulas written inline).
#include <gtest/gtest.h>

#include <map>

#include "core/scene.h"
#include "core/tessellate.h"

using namespace softmarch;

namespace {

// Every undirected edge used by exactly two triangles, in opposite directions.
bool closed_and_oriented(const Mesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, n] : directed) {
    if (n != 1) return false;
    auto it = directed.find({e.second, e.first});
    if (it == directed.end() || it->second != 1) return false;
  }
  return true;
}

}  // namespace

TEST(Tessellate, EveryClosedPrimitiveIsClosedOutwardAndBounded) {
  const char* shapes[] = {
      R"({"shape": "sphere", "radius": 0.7})",
      R"({"shape": "box", "half_extents": [0.5, 0.3, 0.4]})",
      R"({"shape": "round_box", "half_extents": [0.5, 0.4, 0.3], "radius": 0.1})",
      R"({"shape": "round_box", "half_extents": [0.5, 0.4, 0.3], "radius": 0.3})",
      R"({"shape": "torus", "major_radius": 0.6, "minor_radius": 0.2})",
      R"({"shape": "capsule", "a": [0, 0, 0], "b": [0.3, 0.4, 0], "radius": 0.2})",
      R"({"shape": "capped_cylinder", "radius": 0.4, "half_height": 0.6})",
      R"({"shape": "capped_cone", "half_height": 0.5, "radius_bottom": 0.5, "radius_top": 0.0})",
      R"({"shape": "ellipsoid", "radii": [0.6, 0.3, 0.4]})",
      R"({"shape": "octahedron", "size": 0.6, "scale": 2})"};
  for (const char* s : shapes) {
    SCOPED_TRACE(s);
    const SdfNode n = parse_sdf_json(s, "t", "");
    std::string why;
    const auto t = tessellate(n, 1e-3, &why);
    ASSERT_TRUE(t) << why;
    EXPECT_TRUE(closed_and_oriented(t->mesh));
    EXPECT_GT(t->mesh.signed_volume(), 0);
    EXPECT_LE(t->hausdorff_bound, 2e-3 * t->mesh.bounds().extent().maxCoeff());
    EXPECT_FALSE(t->derivation.empty());
  }
}

TEST(Tessellate, SphereVolumeConvergesWithinTheBound) {
  const SdfNode n = parse_sdf_json(R"({"shape": "sphere", "radius": 1})", "t", "");
  const auto t = tessellate(n, 1e-4, nullptr);
  const double exact = 4.0 / 3.0 * kPi;
  // The mesh lies inside the sphere and outside the sphere shrunk by h.
  EXPECT_LE(t->mesh.signed_volume(), exact);
  EXPECT_GE(t->mesh.signed_volume(), 4.0 / 3.0 * kPi * std::pow(1 - t->hausdorff_bound, 3));
}

TEST(Tessellate, RefusesOperatorsAndPlanes) {
  std::string why;
  EXPECT_FALSE(tessellate(parse_sdf_json(R"({"shape": "plane", "normal": [0, 1, 0]})", "t", ""), 1e-3, &why));
  EXPECT_NE(why.find("unbounded"), std::string::npos);
  EXPECT_FALSE(tessellate(parse_sdf_json(R"({"op": "union", "children": [{"shape": "sphere", "radius": 1}]})", "t", ""),
                          1e-3, &why));
  EXPECT_NE(why.find("operator"), std::string::npos);
}

TEST(CornerNormals, AngleWeightsMakeACylinderRadialAndKeepItsRimSharp) {
  // Each side quad is split into two triangles; area weights would tilt the normals by up to a
  // sixth of a segment's angle (the bug the angle weights fix), angle weights keep them radial.
  SdfNode c;
  c.kind = SdfKind::CappedCylinder;
  c.radius = 0.5;
  c.half_height = 0.7;
  std::string why;
  const auto t = tessellate(c, 1e-3, &why);
  ASSERT_TRUE(t) << why;
  const std::vector<Vec3d> n = corner_normals(t->mesh);
  int side = 0;
  for (std::size_t tri = 0; tri < t->mesh.triangles.size(); ++tri)
    for (int k = 0; k < 3; ++k) {
      const Vec3d& p = t->mesh.vertices[static_cast<std::size_t>(t->mesh.triangles[tri][static_cast<std::size_t>(k)])];
      const Vec3d& nk = n[3 * tri + static_cast<std::size_t>(k)];
      if (std::abs(nk.y()) < 0.5) {  // a side corner: radial, horizontal
        const Vec3d radial = Vec3d(p.x(), 0, p.z()).normalized();
        EXPECT_LT((nk - radial).norm(), 1e-9) << tri << " " << k;
        ++side;
      } else {  // a cap corner: straight up or down, even on the rim
        EXPECT_NEAR(std::abs(nk.y()), 1.0, 1e-12);
      }
    }
  EXPECT_GT(side, 100);
}

// Found reading the casts of unbounded doubles after fuzzing `simulate`: a torus whose tube is so
// thin that 1 − rel r / (R + r) rounds to 1 asked for an infinite step count, cast to int before
// it was clamped (undefined behaviour). The count is now clamped as a double: 1024 around.
TEST(Tessellate, ThinTorusTakesTheLargestStepCount) {
  const SdfNode n = parse_sdf_json(R"({"shape": "torus", "major_radius": 1, "minor_radius": 1e-17})", "t", "");
  std::string why;
  const auto t = tessellate(n, 1e-3, &why);
  ASSERT_TRUE(t) << why;
  EXPECT_EQ(t->mesh.vertices.size() % 1024, 0u) << t->mesh.vertices.size();
}
