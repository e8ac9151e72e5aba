#include <gtest/gtest.h>

#include "core/error.h"
#include "core/mesh.h"

using namespace softmarch;

TEST(Mesh, VolumeBoundsAndValidation) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  EXPECT_NEAR(m.signed_volume(), 1.0 / 6.0, 1e-15);
  EXPECT_EQ(m.bounds().hi, Vec3d(1, 1, 1));
  EXPECT_NO_THROW(m.validate("m"));
  m.triangles.push_back({0, 1, 4});
  EXPECT_THROW(m.validate("m"), InputError);
  m.triangles.pop_back();
  m.vertices[1].x() = std::nan("");
  EXPECT_THROW(m.validate("m"), InputError);
}

TEST(TetMesh, OrientationConvention) {
  TetMesh t;
  t.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  t.tets = {{0, 1, 2, 3}, {0, 2, 1, 3}};
  EXPECT_GT(t.tet_volume(0), 0);  // ((p1−p0)×(p2−p0))·(p3−p0) > 0 is positive
  EXPECT_LT(t.tet_volume(1), 0);
  t.tets.push_back({0, 1, 2, 9});
  EXPECT_THROW(t.validate("t"), InputError);
}

TEST(Aabb, Operations) {
  Aabb a{{0, 0, 0}, {1, 1, 1}}, b{{2, 2, 2}, {3, 3, 3}};
  EXPECT_TRUE(Aabb::intersect(a, b).empty());
  EXPECT_EQ(Aabb::merge(a, b).hi, Vec3d(3, 3, 3));
  EXPECT_TRUE(Aabb().empty());
  EXPECT_FALSE(Aabb::everything().bounded());
  EXPECT_TRUE(a.contains({1, 1, 1}));
  EXPECT_FALSE(a.contains({1.1, 1, 1}));
  EXPECT_TRUE(a.contains({1.1, 1, 1}, 0.2));
}
