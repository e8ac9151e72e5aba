// Contacts from the SDF against Bullet's narrowphase: a small sphere (radius r) pressed into each
// primitive at random placements (rotation, translation, scale) and random points of its surface.
// The SDF says the separation is f(c) − r and the normal is ∇f(c); Bullet's contactPairTest says
// its own. Seeds are fixed and printed on failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "oracles/bullet/bullet.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

namespace {

SdfNode primitive(SdfKind kind) {
  SdfNode n;
  n.kind = kind;
  switch (kind) {
    case SdfKind::Sphere: n.radius = 0.5; break;
    case SdfKind::Box: n.half_extents = Vec3d(0.5, 0.3, 0.4); break;
    case SdfKind::Capsule:
      n.a = Vec3d(-0.3, -0.2, 0.1);
      n.b = Vec3d(0.4, 0.3, -0.2);
      n.radius = 0.25;
      break;
    case SdfKind::CappedCylinder:
      n.radius = 0.4;
      n.half_height = 0.3;
      break;
    case SdfKind::Plane:
      n.normal = Vec3d(1, 2, -0.5).normalized();
      n.offset = 0.2;
      break;
    default: break;
  }
  return n;
}

struct Stats {
  int tested = 0, missing = 0;
  double max_distance_error = 0, max_angle = 0;
};

// Points c = p + δ n near the surface point p (n the outward normal), δ ∈ [−0.6 r, 0.3 r] (|δ| ≥
// 0.05 r), so the sphere penetrates by 0.7 r to 1.6 r; kept only where ∇f is the same at c and
// c − r n (away from edges, corners and the medial axis, where the contact normal is ambiguous).
Stats run(SdfKind kind, std::uint64_t seed, int samples, bool centre_outside) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  const double r = 0.01;
  Stats st;
  for (int k = 0; k < samples; ++k) {
    SdfNode n = primitive(kind);
    n.transform.translate = Vec3d(u(rng), u(rng), u(rng));
    n.transform.rotate_deg = Vec3d(180 * u(rng), 180 * u(rng), 180 * u(rng));
    n.transform.scale = 0.5 + 1.5 * u01(rng);
    Vec3d p = n.transform.translate + 2 * Vec3d(u(rng), u(rng), u(rng)), normal = Vec3d::Zero();
    for (int it = 0; it < 4; ++it) {  // onto the surface along the (exact) gradient
      const ref::SdfSample s = ref::evaluate_with_gradient(n, p);
      if (std::abs(s.distance) < 1e-12) break;  // on the surface the gradient is not defined
      normal = s.gradient.normalized();
      p -= s.distance * normal;
    }
    const double delta = centre_outside ? (0.05 + 0.85 * u01(rng)) * r : (-0.6 + 0.9 * u01(rng)) * r;
    if (normal.isZero() || std::abs(delta) < 0.05 * r) continue;
    const Vec3d c = p + delta * normal;
    const ref::SdfSample at_c = ref::evaluate_with_gradient(n, c);
    const ref::SdfSample deeper = ref::evaluate_with_gradient(n, c - r * normal);
    if ((at_c.gradient.normalized() - deeper.gradient.normalized()).norm() > 1e-9) continue;
    const double expected = at_c.distance - r;
    const auto got = bullet::sphere_contact(n, c, r);
    if (!got) {
      ++st.missing;
      continue;
    }
    ++st.tested;
    st.max_distance_error = std::max(st.max_distance_error, std::abs(got->distance - expected));
    const double cosang = std::clamp(got->normal.normalized().dot(at_c.gradient.normalized()), -1.0, 1.0);
    st.max_angle = std::max(st.max_angle, std::acos(cosang));
  }
  return st;
}

}  // namespace

// Where Bullet is exact in float: sphere, capsule and plane always; the box while the sphere's
// centre is outside it. For a sphere against a convex shape with its centre outside, the SDF's
// f(c) − r is the exact separation, so the two differ by Bullet's float rounding only: positions
// up to X = 3 m carry u X = 1.8e-7 m each, a handful of operations: 1e-6 m. The normal comes from
// points at least 0.05 r = 5e-4 m apart, each off by 1.8e-7 m: within 2 · 1.8e-7 / 5e-4 = 7.2e-4 rad.
// Measured: 3.4e-7 m and 7.8e-7 rad (plane, capsule), 1.8e-7 m and 7.3e-5 rad (box).
TEST(BulletContact, DepthAndNormalAgreeWithTheSdf) {
  const std::uint64_t seed = 2026;
  struct Case {
    SdfKind kind;
    bool centre_outside;
  };
  for (const Case c : {Case{SdfKind::Sphere, true}, Case{SdfKind::Sphere, false}, Case{SdfKind::Capsule, true},
                       Case{SdfKind::Capsule, false}, Case{SdfKind::Plane, true}, Case{SdfKind::Plane, false},
                       Case{SdfKind::Box, true}}) {
    const Stats s = run(c.kind, seed, 300, c.centre_outside);
    const std::string what = std::string(to_string(c.kind)) + (c.centre_outside ? ", centre outside" : ", centre inside") +
                             ", seed " + std::to_string(seed);
    EXPECT_GE(s.tested, 50) << what;
    EXPECT_EQ(s.missing, 0) << what;
    EXPECT_LE(s.max_distance_error, 1e-6) << what;
    EXPECT_LE(s.max_angle, 7.2e-4) << what;
  }
}

// Where Bullet is not exact, measured and kept visible (docs/xpbd.md): the box with the sphere's
// centre inside (btSphereBoxCollisionAlgorithm: depth off by up to 4.2 mm for a 1 cm sphere, normals
// wrong), and the capped cylinder (GJK + EPA on btCylinderShape: up to 2.1 mm with the centre
// outside). The test asserts only that Bullet reports a contact for every case, and prints the errors.
TEST(BulletContact, BoxWithCentreInsideAndCylinderAreBulletsWeakSpots) {
  const std::uint64_t seed = 2026;
  for (const auto& [kind, outside] : {std::pair{SdfKind::Box, false}, std::pair{SdfKind::CappedCylinder, true},
                                      std::pair{SdfKind::CappedCylinder, false}}) {
    const Stats s = run(kind, seed, 300, outside);
    EXPECT_EQ(s.missing, 0);
    std::printf("%s, centre %s: %d contacts, max depth error %.3g m, max normal angle %.3g rad\n", to_string(kind),
                outside ? "outside" : "inside", s.tested, s.max_distance_error, s.max_angle);
  }
}
