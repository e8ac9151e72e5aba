// reference/raymarch: sphere tracing against closed forms — hits, misses, caps, rays starting
// inside, normals, shadows, ambient occlusion — and whole images.
#include <gtest/gtest.h>

#include <cmath>

#include "core/render.h"
#include "core/scene.h"
#include "reference/raymarch/raymarch.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

namespace {

SdfNode sphere(double r, Vec3d c = Vec3d::Zero()) {
  SdfNode n;
  n.kind = SdfKind::Sphere;
  n.radius = r;
  n.transform.translate = c;
  return n;
}

SdfNode plane_y(double offset) {  // solid below y = offset
  SdfNode n;
  n.kind = SdfKind::Plane;
  n.normal = Vec3d::UnitY();
  n.offset = offset;
  return n;
}

SdfNode union_of(std::vector<SdfNode> children) {
  SdfNode n;
  n.kind = SdfKind::Union;
  n.children = std::move(children);
  return n;
}

}  // namespace

TEST(SphereTrace, HitsASphereFromOutsideWithinEpsilon) {
  const SdfNode s = sphere(1.0);
  const ref::TracedField f(s);
  RenderSettings rs;
  std::int64_t evals = 0;
  // Head-on from z = −5: t* = 4, and sphere tracing approaches from outside: t ∈ [t* − ε, t*].
  const ref::RayResult r = ref::sphere_trace(f, Vec3d(0, 0, -5), Vec3d::UnitZ(), rs, &evals);
  ASSERT_EQ(r.status, ref::RayStatus::Hit);
  EXPECT_LE(r.t, 4.0);
  EXPECT_GE(r.t, 4.0 - rs.hit_epsilon);
  EXPECT_EQ(evals, r.steps);  // one primitive per evaluation
  // Off-centre at height b: t* = 5 − sqrt(1 − b²), and the same bracket on f.
  for (double b : {0.3, 0.9, 0.99}) {
    const ref::RayResult q = ref::sphere_trace(f, Vec3d(0, b, -5), Vec3d::UnitZ(), rs, &evals);
    ASSERT_EQ(q.status, ref::RayStatus::Hit) << b;
    const double ts = 5 - std::sqrt(1 - b * b);
    EXPECT_LE(q.t, ts) << b;
    const double f_hit = std::sqrt(b * b + (q.t - 5) * (q.t - 5)) - 1;
    EXPECT_GE(f_hit, 0) << b;
    EXPECT_LT(f_hit, rs.hit_epsilon) << b;
  }
}

TEST(SphereTrace, MissesCapsAndStartsInside) {
  const SdfNode s = sphere(1.0);
  const ref::TracedField f(s);
  RenderSettings rs;
  std::int64_t evals = 0;
  EXPECT_EQ(ref::sphere_trace(f, Vec3d(0, 0, -5), -Vec3d::UnitZ(), rs, &evals).status, ref::RayStatus::Miss);
  EXPECT_EQ(ref::sphere_trace(f, Vec3d(0, 1.5, -5), Vec3d::UnitZ(), rs, &evals).status, ref::RayStatus::Miss);
  // A grazing ray (b = 1 + ε/2) needs many steps; with 8 allowed it is capped, not shaded.
  rs.max_steps = 8;
  const ref::RayResult c = ref::sphere_trace(f, Vec3d(0, 1 + 0.5 * rs.hit_epsilon, -5), Vec3d::UnitZ(), rs, &evals);
  EXPECT_EQ(c.status, ref::RayStatus::Capped);
  EXPECT_EQ(c.steps, 8);
  rs.max_steps = 256;
  const ref::RayResult in = ref::sphere_trace(f, Vec3d(0, 0.2, 0), Vec3d::UnitZ(), rs, &evals);
  EXPECT_EQ(in.status, ref::RayStatus::Inside);
  EXPECT_EQ(in.t, 0.0);
}

TEST(SphereTrace, LowerBoundFieldsNeverPassTheSurface) {
  // The ellipsoid is a bound (scaled sphere): steps by f stay in front of the true hit.
  SdfNode e;
  e.kind = SdfKind::Ellipsoid;
  e.radii = {2.0, 0.5, 1.0};
  const ref::TracedField f(e);
  RenderSettings rs;
  std::int64_t evals = 0;
  for (double y : {0.0, 0.2, 0.45}) {
    const ref::RayResult r = ref::sphere_trace(f, Vec3d(0, y, -5), Vec3d::UnitZ(), rs, &evals);
    ASSERT_EQ(r.status, ref::RayStatus::Hit) << y;
    const double ts = 5 - std::sqrt(1 - (y / 0.5) * (y / 0.5));  // (y/0.5)² + (z/1)² = 1
    EXPECT_LE(r.t, ts) << y;
    EXPECT_GT(r.t, ts - 0.01) << y;
  }
}

TEST(SphereTrace, LipschitzAboveOneStepsByFOverL) {
  // A displaced sphere: L = 1 + A ω √3 = 1 + 0.06·14·√3 ≈ 2.45. Stepping by f/L never passes the
  // first crossing, found here by marching in steps of 1e-5 m.
  SdfNode d;
  d.kind = SdfKind::Displace;
  d.amplitude = 0.06;
  d.frequency = 14;
  d.children = {sphere(0.7)};
  const ref::TracedField f(d);
  EXPECT_NEAR(f.lipschitz, 1 + 0.06 * 14 * std::sqrt(3.0), 1e-12);
  RenderSettings rs;
  std::int64_t evals = 0;
  for (double y : {0.0, 0.31, 0.52, 0.66}) {
    const Vec3d o(0.05, y, -3), dir = Vec3d(0.01, 0, 1).normalized();
    const ref::RayResult r = ref::sphere_trace(f, o, dir, rs, &evals);
    double first = kInf;
    for (double t = 0; t < 6; t += 1e-5)
      if (ref::distance(d, o + t * dir) < 0) {
        first = t;
        break;
      }
    if (!std::isfinite(first)) {
      EXPECT_NE(r.status, ref::RayStatus::Hit) << y;
      continue;
    }
    ASSERT_EQ(r.status, ref::RayStatus::Hit) << y;
    EXPECT_LE(r.t, first) << y;
    // f/L < ε at the hit and |∇f| ≥ about 1 − Aω√3·... near the surface: within a few mm.
    EXPECT_GT(r.t, first - 5e-3) << y;
  }
}

TEST(Normals, TetrahedronTechniqueOnASphereAndAPlane) {
  const SdfNode s = sphere(1.0, Vec3d(1, 2, 3));
  const ref::TracedField f(s);
  std::int64_t evals = 0;
  const Vec3d dir = Vec3d(0.3, -0.5, 0.8).normalized();
  const Vec3d n = ref::tetrahedron_normal(f, Vec3d(1, 2, 3) + dir, 1e-3, &evals);
  // The four taps cancel the Hessian's diagonal but not its off-diagonal part: error O(h/r).
  EXPECT_LT((n - dir).norm(), 1e-3);
  EXPECT_EQ(evals, 4);
  const SdfNode p = plane_y(0.5);
  const ref::TracedField g(p);
  EXPECT_LT((ref::tetrahedron_normal(g, Vec3d(3, 0.5, -2), 1e-3, &evals) - Vec3d::UnitY()).norm(), 1e-12);
}

TEST(Shadows, HardAndSoftAgainstGeometry) {
  const SdfNode w = union_of({plane_y(0), sphere(0.5, Vec3d(0, 1, 0))});
  const ref::TracedField f(w);
  RenderSettings rs;
  std::int64_t evals = 0;
  bool capped = false;
  const Vec3d up = Vec3d::UnitY();
  // Straight below the sphere: blocked. Far to the side: lit.
  EXPECT_EQ(ref::hard_shadow(f, Vec3d(0, 1e-3, 0), up, 100, rs, &evals, &capped), 0.0);
  EXPECT_EQ(ref::hard_shadow(f, Vec3d(3, 1e-3, 0), up, 100, rs, &evals, &capped), 1.0);
  EXPECT_FALSE(capped);
  // A point light below the sphere's bottom does not see it (max_t stops the march).
  EXPECT_EQ(ref::hard_shadow(f, Vec3d(0, 1e-3, 0), up, 0.3, rs, &evals, &capped), 1.0);
  // Soft: 0 in the umbra, 1 far away, strictly between at the penumbra's edge; larger k is harder.
  EXPECT_EQ(ref::soft_shadow(f, Vec3d(0, 1e-3, 0), up, 100, 16, rs, &evals, &capped), 0.0);
  EXPECT_DOUBLE_EQ(ref::soft_shadow(f, Vec3d(5, 1e-3, 0), up, 100, 16, rs, &evals, &capped), 1.0);
  const double s8 = ref::soft_shadow(f, Vec3d(0.55, 1e-3, 0), up, 100, 8, rs, &evals, &capped);
  const double s32 = ref::soft_shadow(f, Vec3d(0.55, 1e-3, 0), up, 100, 32, rs, &evals, &capped);
  EXPECT_GT(s8, 0.0);
  EXPECT_LT(s8, 1.0);
  EXPECT_GT(s32, s8);
  // The closest approach 0.05 m at t ≈ 1: k d / t ≈ 8 × 0.05 = 0.4 (Aaltonen's estimate is close).
  EXPECT_NEAR(s8, 8 * (std::hypot(0.55, 0.0) - 0.5), 0.1);
}

TEST(AmbientOcclusion, OpenPlaneIsUnoccludedAndACornerIsNot) {
  const SdfNode p = plane_y(0);
  const ref::TracedField f(p);
  std::int64_t evals = 0;
  EXPECT_DOUBLE_EQ(ref::ambient_occlusion(f, Vec3d(0, 0, 0), Vec3d::UnitY(), &evals), 1.0);
  EXPECT_EQ(evals, 5);
  SdfNode wall;
  wall.kind = SdfKind::Plane;
  wall.normal = Vec3d::UnitX();
  wall.offset = -0.05;  // solid x < −0.05, 5 cm from the sample point
  const SdfNode corner = union_of({p, wall});
  const ref::TracedField g(corner);
  const double ao = ref::ambient_occlusion(g, Vec3d(0, 0, 0), Vec3d::UnitY(), &evals);
  EXPECT_LT(ao, 1.0);
  EXPECT_GE(ao, 0.0);
}

TEST(ReferenceRender, DepthColourCapsAndSupersampling) {
  Scene s;
  s.camera.eye = {0, 0, -4};
  s.camera.target = {0, 0, 0};
  s.camera.width = 21;
  s.camera.height = 11;
  s.sdf = sphere(1.0);
  s.sdf->color = Vec3d(0.2, 0.4, 0.6);
  Light l;
  l.direction = Vec3d(0, 0, 1);  // from the camera's side
  s.lights = {l};
  RenderResult r = ref::render(s, s.camera, {});
  ASSERT_EQ(r.color.width, 21);
  ASSERT_EQ(r.depth.height, 11);
  EXPECT_NEAR(r.depth.at(10, 5), 3.0, s.render.hit_epsilon);  // the centre ray: |eye| − r
  EXPECT_TRUE(std::isinf(r.depth.at(0, 0)));
  EXPECT_FLOAT_EQ(r.color.at(0, 0, 2), static_cast<float>(s.render.background.z()));
  // Centre: n = −d = l̂: albedo (ambient + 1) + specular.
  EXPECT_NEAR(r.color.at(10, 5, 1), 0.4 * (0.15 + 1.0) + 0.25, 1e-5);
  EXPECT_EQ(r.stats.rays, 21 * 11);
  EXPECT_EQ(r.stats.hits + r.stats.misses + r.stats.capped + r.stats.started_inside, r.stats.rays);
  std::int64_t hist = 0;
  for (auto h : r.stats.steps_histogram) hist += h;
  EXPECT_EQ(hist, r.stats.rays);
  // max_steps 1 (the centre ray needs 2): capped rays are magenta with depth NaN, and counted.
  s.render.max_steps = 1;
  r = ref::render(s, s.camera, {});
  EXPECT_GT(r.stats.capped, 0);
  EXPECT_TRUE(std::isnan(r.depth.at(10, 5)));
  EXPECT_FLOAT_EQ(r.color.at(10, 5, 0), 1.0f);
  EXPECT_FLOAT_EQ(r.color.at(10, 5, 1), 0.0f);
  // Supersampling: the depth is still the pixel-centre ray's; the colour is a box filter.
  s.render.max_steps = 256;
  s.render.supersample = 2;
  const RenderResult ss = ref::render(s, s.camera, {});
  const RenderResult one = [&] {
    Scene t = s;
    t.render.supersample = 1;
    return ref::render(t, t.camera, {});
  }();
  EXPECT_EQ(ss.depth.data, one.depth.data);
  EXPECT_EQ(ss.stats.rays, 21 * 11 * 4 + 21 * 11);
  // The colour is the box filter of the 2W × 2H image's rays (the same rays, up to rounding).
  Scene big = s;
  big.render.supersample = 1;
  big.camera.width = 42;
  big.camera.height = 22;
  const Image filtered = downsample(ref::render(big, big.camera, {}).color, 2);
  for (std::size_t i = 0; i < filtered.data.size(); ++i) ASSERT_NEAR(ss.color.data[i], filtered.data[i], 1e-5) << i;
}

TEST(ReferenceRender, NoWorldIsBackgroundAndTheCameraInsideHitsAtZero) {
  Scene s;
  s.camera.width = 4;
  s.camera.height = 3;
  RenderResult r = ref::render(s, s.camera, {});
  EXPECT_EQ(r.stats.misses, 12);
  s.sdf = sphere(100.0);
  r = ref::render(s, s.camera, {});
  EXPECT_EQ(r.stats.started_inside, 12);
  for (float t : r.depth.data) EXPECT_EQ(t, 0.0f);
}
