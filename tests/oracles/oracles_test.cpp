// The oracles answer known questions right: CGAL distances and sides, Embree sphere hits, OSMesa's
// raster of a sphere against its analytic silhouette.
#include <gtest/gtest.h>

#include <random>

#include "core/scene.h"
#include "core/tessellate.h"
#include "oracles/cgal/cgal.h"
#include "oracles/embree/embree.h"
#include "oracles/osmesa/osmesa.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

TEST(CgalOracle, DistanceAndSideOfAUnitCube) {
  const auto t = tessellate(parse_sdf_json(R"({"shape": "box", "half_extents": [1, 1, 1]})", "t", ""), 1e-3, nullptr);
  const cgal::TriangleMeshOracle o(t->mesh);
  EXPECT_NEAR(o.unsigned_distance({3, 0, 0}), 2.0, 1e-12);
  EXPECT_NEAR(o.unsigned_distance({2, 2, 0}), std::sqrt(2.0), 1e-12);
  EXPECT_EQ(o.side({0.5, 0.5, 0.5}), -1);
  EXPECT_EQ(o.side({1.5, 0, 0}), 1);
  EXPECT_EQ(o.side({1, 0.3, 0.2}), 0);
}

TEST(CgalOracle, RefusesOpenMeshes) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}};
  EXPECT_THROW(cgal::TriangleMeshOracle{m}, std::invalid_argument);
}

TEST(EmbreeOracle, SphereHitsMatchTheQuadratic) {
  const std::vector<Vec4d> spheres{{0, 0, 5, 1}, {3, 0, 5, 0.5}};
  std::vector<embree::Ray> rays{{{0, 0, 0}, {0, 0, 1}}, {{3, 0, 0}, {0, 0, 1}}, {{0, 3, 0}, {0, 0, 1}}};
  const auto t = embree::sphere_hits(spheres, rays);
  EXPECT_NEAR(t[0], 4.0, 1e-5);  // float: a few ulps of 5
  EXPECT_NEAR(t[1], 4.5, 1e-5);
  EXPECT_EQ(t[2], kInf);
}

TEST(OsmesaOracle, SphereSilhouetteAndDepth) {
  Camera cam;
  cam.eye = {0, 0, -4};
  cam.target = {0, 0, 0};
  cam.width = 64;
  cam.height = 48;
  const auto t = tessellate(parse_sdf_json(R"({"shape": "sphere", "radius": 1})", "t", ""), 1e-4, nullptr);
  const osmesa::Raster r = osmesa::rasterize(t->mesh, cam);
  // The pixel ray through the centre hits the sphere at t = 3.
  const double centre = 0.25 * (static_cast<double>(r.depth.at(31, 23) + r.depth.at(32, 23) + r.depth.at(31, 24) + r.depth.at(32, 24)));
  EXPECT_NEAR(centre, 3.0, 0.01);
  // Coverage: pixel centres inside the analytic silhouette cone (half-angle asin(1/4)) are hit.
  const double ty = std::tan(cam.fov_y_deg * kPi / 360), tx = ty * cam.width / cam.height;
  int disagree = 0;
  for (int j = 0; j < cam.height; ++j)
    for (int i = 0; i < cam.width; ++i) {
      const Vec3d d = Vec3d((2 * (i + 0.5) / cam.width - 1) * tx, (1 - 2 * (j + 0.5) / cam.height) * ty, 1).normalized();
      const double angle = std::acos(d.z()), edge = std::asin(0.25);
      if (std::abs(angle - edge) < 0.01) continue;  // silhouette pixels
      disagree += (angle < edge) != (r.coverage.at(i, j) > 0.5f);
    }
  EXPECT_EQ(disagree, 0);
  EXPECT_NE(osmesa::version().find("OpenGL"), std::string::npos);
}
