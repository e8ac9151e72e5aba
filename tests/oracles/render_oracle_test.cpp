// The render oracles: Embree's hits and shading of the scene's shapes, and the OSMesa raster of
// their tessellation, against closed forms; what each refuses, and why.
#include <gtest/gtest.h>

#include <cmath>

#include "core/backend.h"
#include "core/render.h"
#include "core/scene.h"
#include "core/tessellate.h"
#include "oracles/embree/embree.h"
#include "oracles/osmesa/osmesa.h"

using namespace softmarch;

namespace {

Scene sphere_scene(int w, int h) {
  Scene s;
  s.camera.eye = {0, 0, -4};
  s.camera.target = {0, 0, 0};
  s.camera.width = w;
  s.camera.height = h;
  SdfNode n;
  n.kind = SdfKind::Sphere;
  n.radius = 1;
  n.color = Vec3d(0.2, 0.4, 0.6);
  n.pointer = "/sdf";
  s.sdf = n;
  Light l;
  l.direction = Vec3d(0, 0, 1);
  s.lights = {l};
  return s;
}

const RenderBackend& backend(const std::string& name) {
  static Registry r = [] {
    Registry x;
    embree::register_render_backends(x);
    osmesa::register_render_backend(x);
    return x;
  }();
  return *r.find_render(name);
}

}  // namespace

TEST(EmbreeRender, AnalyticSphereDepthAndShading) {
  const Scene s = sphere_scene(21, 11);
  std::string why;
  const auto r = backend("embree").prepare(s, &why);
  ASSERT_TRUE(r) << why;
  const RenderResult img = r->render(s.camera, {});
  EXPECT_NEAR(img.depth.at(10, 5), 3.0, 1e-5);  // float t at 3 m
  EXPECT_TRUE(std::isinf(img.depth.at(0, 0)));
  // Closed form of every pixel's hit: t = b − sqrt(b² − (|e|² − r²)), b = −e·d.
  const CameraFrame fr(s.camera);
  for (int j = 0; j < 11; ++j)
    for (int i = 0; i < 21; ++i) {
      const Vec3d d = fr.direction(i + 0.5, j + 0.5);
      const double b = -s.camera.eye.dot(d), disc = b * b - (s.camera.eye.squaredNorm() - 1);
      if (disc > 1e-3) {
        EXPECT_NEAR(img.depth.at(i, j), b - std::sqrt(disc), 2e-5) << i << "," << j;
      } else if (disc < -1e-3) {
        EXPECT_TRUE(std::isinf(img.depth.at(i, j))) << i << "," << j;
      }
    }
  EXPECT_NEAR(img.color.at(10, 5, 1), 0.4 * 1.15 + 0.25, 1e-4);
  // The analytic sphere's normal at the centre faces the camera.
  EXPECT_NEAR(img.normal.at(10, 5, 2), -1.0, 1e-6);
}

TEST(EmbreeRender, MeshBackendIsWithinTheTessellationBound) {
  const Scene s = sphere_scene(21, 11);
  std::string why;
  const RenderResult img = backend("embree-mesh").prepare(s, &why)->render(s.camera, {});
  std::string w2;
  const auto t = tessellate(*s.sdf, embree::kRelativeError, &w2);
  ASSERT_TRUE(t);
  EXPECT_NEAR(img.depth.at(10, 5), 3.0, t->hausdorff_bound + 1e-5);
}

TEST(EmbreeRender, HardShadowsAndWhatItRefuses) {
  Scene s = parse_scene(R"({"camera": {"eye": [0, 3, -3], "target": [0, 0, 0], "width": 32, "height": 18},
    "lights": [{"direction": [0, -1, 0], "shadow": "hard"}],
    "sdf": {"op": "union", "children": [{"shape": "plane", "normal": [0, 1, 0], "offset": 0},
                                        {"shape": "sphere", "radius": 0.5, "translate": [0, 1, 0]}]}})", "s.json");
  std::string why;
  const RenderResult img = backend("embree").prepare(s, &why)->render(s.camera, {});
  EXPECT_GT(img.stats.shadow_rays, 0);
  // The ground under the sphere is in shadow: ambient only (0.8 × 0.15).
  const CameraFrame fr(s.camera);
  int shadowed = 0;
  for (int j = 0; j < 18; ++j)
    for (int i = 0; i < 32; ++i) {
      const Vec3d p = s.camera.eye + img.depth.at(i, j) * fr.direction(i + 0.5, j + 0.5);
      if (std::abs(p.y()) < 1e-3 && std::hypot(p.x(), p.z()) < 0.4) {
        EXPECT_NEAR(img.color.at(i, j, 0), 0.8 * 0.15, 1e-5);
        ++shadowed;
      }
    }
  EXPECT_GT(shadowed, 0);
  s.lights[0].shadow = Light::Shadow::Soft;
  EXPECT_FALSE(backend("embree").prepare(s, &why));
  EXPECT_NE(why.find("soft shadows"), std::string::npos);
  // CSG is meshed by OpenVDB, but only when bounded: a plane minus a sphere is not.
  Scene csg = parse_scene(R"({"sdf": {"op": "subtraction", "children": [{"shape": "plane", "normal": [0, 1, 0], "offset": 0},
                                                                         {"shape": "sphere", "radius": 1.2}]}})", "c.json");
  EXPECT_FALSE(backend("embree").prepare(csg, &why));
  EXPECT_NE(why.find("/sdf: the object is unbounded"), std::string::npos) << why;
}

TEST(OsmesaRender, SphereDepthColourAndRefusals) {
  const Scene s = sphere_scene(21, 11);
  std::string why;
  const auto r = backend("osmesa").prepare(s, &why);
  ASSERT_TRUE(r) << why;
  const RenderResult img = r->render(s.camera, {});
  std::string w2;
  const double delta = tessellate(*s.sdf, osmesa::kRelativeError, &w2)->hausdorff_bound;
  EXPECT_NEAR(img.depth.at(10, 5), 3.0, delta + 1e-4);
  EXPECT_TRUE(std::isinf(img.depth.at(0, 0)));
  // The shader is shade(): at the centre, albedo (ambient + 1) + specular, in 8 bits.
  EXPECT_NEAR(img.color.at(10, 5, 1), 0.4 * 1.15 + 0.25, 1.0 / 255);
  EXPECT_NEAR(img.color.at(0, 0, 2), s.render.background.z(), 0.5 / 255 + 1e-6);  // 8-bit rounding
  // The float normal pass: at the centre the tessellated sphere faces the camera (its corner
  // normals are exact at the vertices, so within the facet angle 2 acos(1 − 1e-3) = 0.089 rad);
  // a miss has no normal; every hit's normal is a unit vector (not rounded to 8 bits).
  ASSERT_EQ(img.normal.width, 21);
  EXPECT_LT(std::acos(-img.normal.at(10, 5, 2)), 0.09);
  EXPECT_EQ(img.normal.at(0, 0, 0), 0.0f);
  for (int j = 0; j < 11; ++j)
    for (int i = 0; i < 21; ++i)
      if (std::isfinite(img.depth.at(i, j))) {
        const double len = std::hypot(img.normal.at(i, j, 0), img.normal.at(i, j, 1), img.normal.at(i, j, 2));
        EXPECT_NEAR(len, 1.0, 1e-6) << i << "," << j;
      }
  RenderOptions depth_only;
  depth_only.depth_only = true;
  EXPECT_TRUE(r->render(s.camera, depth_only).normal.data.empty());
  Scene sh = s;
  sh.lights[0].shadow = Light::Shadow::Hard;
  EXPECT_FALSE(backend("osmesa").prepare(sh, &why));
  EXPECT_NE(why.find("shadows"), std::string::npos);
  Scene ao = s;
  ao.render.ambient_occlusion = true;
  EXPECT_FALSE(backend("osmesa").prepare(ao, &why));
}

TEST(TessellateWorld, FlattensUnionsAndRefusesOtherOperators) {
  const Scene s = parse_scene(R"({"sdf": {"op": "union", "children": [
      {"shape": "sphere", "radius": 1}, {"op": "union", "children": [{"shape": "box", "half_extents": [1, 1, 1]},
                                                                   {"shape": "plane", "normal": [0, 1, 0], "offset": -1}]}]}})", "s.json");
  std::string why;
  auto o = tessellate_world(*s.sdf, 1e-2, false, Vec3d::Zero(), 50, &why);
  ASSERT_TRUE(o) << why;
  ASSERT_EQ(o->size(), 3u);
  EXPECT_TRUE((*o)[0].analytic_sphere);
  EXPECT_FALSE((*o)[1].analytic_sphere);
  // The plane's square lies on y = −1, normal up.
  for (const Vec3d& v : (*o)[2].mesh.vertices) EXPECT_NEAR(v.y(), -1, 1e-12);
  EXPECT_NEAR((*o)[2].normals[0].y(), 1, 1e-12);
  // Box corner normals stay sharp (crease 30°): every corner normal is an axis.
  for (const Vec3d& n : (*o)[1].normals) EXPECT_NEAR(n.cwiseAbs().maxCoeff(), 1, 1e-9);
  const Scene bad = parse_scene(R"({"sdf": {"op": "union", "children": [{"shape": "sphere", "radius": 1},
      {"op": "smooth_union", "k": 0.1, "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 0.5}]}]}})", "b.json");
  EXPECT_FALSE(tessellate_world(*bad.sdf, 1e-2, false, Vec3d::Zero(), 50, &why));
  EXPECT_NE(why.find("/sdf/children/1"), std::string::npos) << why;
}
