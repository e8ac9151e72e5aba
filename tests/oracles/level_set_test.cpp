// OpenVDB's level-set mesh of SDF objects (oracles/openvdb/level_set.h): closed and outward,
// vertices on the surface, triangles within the stated bound, volumes against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <vector>

#include "core/scene.h"
#include "oracles/openvdb/level_set.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

namespace {

// Every edge is used once in each direction: closed, manifold and consistently oriented.
void expect_closed(const Mesh& m) {
  std::vector<std::pair<int, int>> directed;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) directed.emplace_back(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]);
  std::sort(directed.begin(), directed.end());
  int bad = 0;
  for (std::size_t i = 0; i < directed.size(); ++i) {
    const auto [a, b] = directed[i];
    bad += (i + 1 < directed.size() && directed[i + 1] == directed[i]) ? 1 : 0;  // twice the same way
    bad += std::binary_search(directed.begin(), directed.end(), std::make_pair(b, a)) ? 0 : 1;  // no twin
  }
  EXPECT_EQ(bad, 0) << "edges not used once each way";
}

double area(const Mesh& m) {
  double a = 0;
  for (const auto& t : m.triangles) {
    const Vec3d& p = m.vertices[static_cast<std::size_t>(t[0])];
    a += 0.5 * (m.vertices[static_cast<std::size_t>(t[1])] - p).cross(m.vertices[static_cast<std::size_t>(t[2])] - p).norm();
  }
  return a;
}

// The largest |f| at the triangles' centroids and edge midpoints.
double worst_inside(const SdfNode& n, const Mesh& m) {
  double w = 0;
  for (const auto& t : m.triangles) {
    const Vec3d a = m.vertices[static_cast<std::size_t>(t[0])], b = m.vertices[static_cast<std::size_t>(t[1])],
                c = m.vertices[static_cast<std::size_t>(t[2])];
    for (const Vec3d& p : {Vec3d((a + b + c) / 3), Vec3d((a + b) / 2), Vec3d((b + c) / 2), Vec3d((c + a) / 2)})
      w = std::max(w, std::abs(ref::distance(n, p)));
  }
  return w;
}

}  // namespace

TEST(LevelSet, SphereVerticesOnTheSurfaceAndTrianglesWithinTheBound) {
  const Scene s = parse_scene(R"({"sdf": {"shape": "sphere", "radius": 0.5, "translate": [0.3, -0.2, 1.1]}})", "s.json");
  std::string why;
  vdb::LevelSetStats st;
  const auto t = vdb::level_set_mesh(*s.sdf, 0.0, &why, &st);
  ASSERT_TRUE(t) << why;
  expect_closed(t->mesh);
  EXPECT_NEAR(st.voxel, 1.0 / vdb::kVoxelsPerExtent, 1e-12);
  EXPECT_EQ(st.unprojected, 0);
  EXPECT_LE(st.max_residual, 1e-7 * st.voxel);
  // A sphere: an edge l turns the normal by l/r, so the bound is (l/2) tan(l/2r) ≈ l²/(4r), twice
  // the true sagitta; the deviation measured inside the triangles stays below it.
  const double inside = worst_inside(*s.sdf, t->mesh);
  EXPECT_LE(inside, t->hausdorff_bound) << t->derivation;
  EXPECT_LE(t->hausdorff_bound, st.max_edge * st.max_edge / (4 * 0.5) * 1.01) << t->derivation;
  EXPECT_LE(st.max_edge, 3 * st.voxel);
  // Inscribed: the volume is below the ball's by at most area × the deviation.
  const double v = t->mesh.signed_volume(), v_true = 4.0 / 3.0 * kPi * 0.125;
  EXPECT_LE(v, v_true);
  EXPECT_GE(v, v_true - area(t->mesh) * t->hausdorff_bound);
}

TEST(LevelSet, BoxMinusSphereIsClosedAndHasItsVolume) {
  // A cube of half-side a minus a ball of radius r, a < r < a√2: the cube's corners remain.
  const double a = 0.6, r = 0.75;
  const Scene s = parse_scene(R"({"sdf": {"op": "subtraction", "children": [{"shape": "box", "half_extents": [0.6, 0.6, 0.6]},
                                                                          {"shape": "sphere", "radius": 0.75}]}})", "c.json");
  std::string why;
  vdb::LevelSetStats st;
  const auto t = vdb::level_set_mesh(*s.sdf, 0.0, &why, &st);
  ASSERT_TRUE(t) << why;
  expect_closed(t->mesh);
  EXPECT_LE(st.max_residual, 1e-7 * st.voxel);
  // The creases: a few vertices between two faces may stay unprojected, no more than 1%.
  EXPECT_LE(st.unprojected, st.vertices / 100) << t->derivation;
  EXPECT_LE(worst_inside(*s.sdf, t->mesh), t->hausdorff_bound) << t->derivation;
  // V = 8a³ − |cube ∩ ball|, the intersection by the midpoint rule over (x, y): each column holds
  // 2 min(a, √(r² − x² − y²)) of z; 2000² cells give a relative error far below 1e-5.
  const int n = 2000;
  double cap = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = -a + (i + 0.5) * 2 * a / n, y = -a + (j + 0.5) * 2 * a / n, q = r * r - x * x - y * y;
      if (q > 0) cap += 2 * std::min(a, std::sqrt(q));
    }
  const double v_true = 8 * a * a * a - cap * (2 * a / n) * (2 * a / n);
  EXPECT_NEAR(t->mesh.signed_volume(), v_true, area(t->mesh) * t->hausdorff_bound + 1e-5 * v_true) << t->derivation;
}

TEST(LevelSet, RefusesUnboundedObjectsWithTheirPointer) {
  const Scene s = parse_scene(R"({"sdf": {"op": "subtraction", "children": [{"shape": "plane", "normal": [0, 1, 0], "offset": 0},
                                                                          {"shape": "sphere", "radius": 1}]}})", "u.json");
  std::string why;
  EXPECT_FALSE(vdb::level_set_mesh(*s.sdf, 0.0, &why));
  EXPECT_NE(why.find("/sdf: the object is unbounded"), std::string::npos) << why;
  const Scene big = parse_scene(R"({"sdf": {"shape": "sphere", "radius": 100}})", "b.json");
  EXPECT_FALSE(vdb::level_set_mesh(*big.sdf, 0.01, &why));
  EXPECT_NE(why.find("4096 voxels"), std::string::npos) << why;
  EXPECT_NE(vdb::version().find("OpenVDB 10"), std::string::npos);
}
