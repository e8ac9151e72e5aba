// Contacts from the SDF against Bullet's narrowphase: a small sphere (radius r) pressed into each
// primitive at random placements (rotation, translation, scale) and random points of its surface.
// The SDF says the separation is f(c) − r and the normal is ∇f(c); Bullet's contactPairTest says
// its own. Seeds are fixed and printed on failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/scene.h"
#include "oracles/bullet/contact.h"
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
  // Bullet's own bracket (contact.h): how far the SDF's value falls outside [separation along
  // Bullet's normal, Bullet's distance] (≤ 0 inside it), the widest gap, and — with the centre
  // outside — how far the normal's angle exceeds the angle that gap allows.
  double bracket_excess = -1, max_gap = 0, angle_excess = -1, max_angle_bound = 0;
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
    // The angle by atan2(|a × b|, a · b), exact near 0 (acos of a dot product near 1 cannot
    // resolve angles below sqrt(2u) = 2.1e-8 rad in double).
    const Vec3d a = got->normal.normalized(), b = at_c.gradient.normalized();
    const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
    st.max_angle = std::max(st.max_angle, angle);
    const double lo = got->separation_along_normal, hi = got->distance;
    st.bracket_excess = std::max({st.bracket_excess, lo - expected, expected - hi});
    st.max_gap = std::max(st.max_gap, hi - lo);
    if (centre_outside) {
      // With p the primitive's point nearest c, h(n) ≥ n·p, so the separation along n is at most
      // |c − p| cos θ − r (θ the angle from the true normal (c − p)/|c − p|), while the signed
      // distance is |c − p| − r: a gap g allows 1 − cos θ ≤ g / |c − p|, |c − p| = f(c).
      const double g = std::max(hi - lo, 0.0) + 1e-12;
      const double bound = std::acos(std::max(-1.0, 1 - g / at_c.distance));
      st.angle_excess = std::max(st.angle_excess, angle - bound);
      st.max_angle_bound = std::max(st.max_angle_bound, bound);
    }
  }
  return st;
}

}  // namespace

// Bullet's double build (contact.h). Sphere–sphere (btSphereSphereCollisionAlgorithm), sphere–box
// (btSphereBoxCollisionAlgorithm) and sphere–plane (btConvexPlaneCollisionAlgorithm, the sphere's
// support point) are analytic;
// the capsule goes through GJK between the sphere's centre and the capsule's segment, both cores
// with their radii as margins, which GJK meets exactly (a point and a segment). For a sphere with
// its centre outside a convex shape, f(c) − r is the exact separation; inside, the SDF's −f(c) is
// the depth Bullet's analytic paths compute. So the two differ by double rounding only:
// - depth: positions up to X = 3 m carry u X = 3.3e-16 m per operation. Tolerance 3000 u X =
//   1e-12 m. Measured 1.9e-15 m or less on every path but the box with the centre inside, 2.8e-13
//   m (its source inside btSphereBoxCollisionAlgorithm not traced);
// - normal: from points at least 0.05 r = 5e-4 m apart, each off by 10 u X: within
//   2 · 3.3e-15 / 5e-4 = 1.3e-11 rad. Measured 2.9e-13 rad (box, outside), 8.6e-13 (box, inside),
//   2.8e-15 or less elsewhere.
// (In Bullet's float build, used before, the box with the centre inside was off by up to 4.2 mm
// with wrong normals: a float artefact, gone here.)
TEST(BulletContact, DepthAndNormalAgreeWithTheSdf) {
  const std::uint64_t seed = 2026;
  struct Case {
    SdfKind kind;
    bool centre_outside;
  };
  for (const Case c : {Case{SdfKind::Sphere, true}, Case{SdfKind::Sphere, false}, Case{SdfKind::Capsule, true},
                       Case{SdfKind::Capsule, false}, Case{SdfKind::Plane, true}, Case{SdfKind::Plane, false},
                       Case{SdfKind::Box, true}, Case{SdfKind::Box, false}}) {
    const Stats s = run(c.kind, seed, 300, c.centre_outside);
    const std::string what = std::string(to_string(c.kind)) + (c.centre_outside ? ", centre outside" : ", centre inside") +
                             ", seed " + std::to_string(seed);
    EXPECT_GE(s.tested, 50) << what;
    EXPECT_EQ(s.missing, 0) << what;
    EXPECT_LE(s.max_distance_error, 1e-12) << what;
    EXPECT_LE(s.max_angle, 1.3e-11) << what;
    std::printf("%s: %d contacts, max depth error %.3g m, max normal angle %.3g rad\n", what.c_str(), s.tested,
                s.max_distance_error, s.max_angle);
  }
}

// The capped cylinder goes through GJK (centre outside) and EPA (inside) on btCylinderShape, and
// Bullet's GJK stops before its own REL_ERROR2 test (relative gap 1e-12) is met: on the round side
// its Voronoi simplex solver finds the simplex degenerate and it keeps the previous iterate (exit
// "degenerate 3", 1999 of 2000 points 0.1–10 mm off the side, measured with btGjkPairDetector
// directly; the equal-vertex threshold, 1e-12 in the double build, plays no part: setting it to 0
// changes nothing). So the tolerance is not Bullet's stated one but the duality gap of the iterate
// it stopped at, which its own answer certifies (contact.h): the SDF's signed distance, exact for
// the capped cylinder, must lie in [separation along Bullet's normal, Bullet's distance], to
// double rounding (1e-12 m, as for the analytic paths above). With the centre outside the gap also
// bounds the normal: θ ≤ acos(1 − g / f(c)) (see run()). Inside, EPA's normal has no such bound
// from the gap alone; it is printed, and held only to 0.05 rad, a gross check (axis, height).
// Measured, seed 2026: the gap at most 6.4e-6 m outside and 3.6e-4 m inside; the SDF inside the
// bracket on every sample (at most 2.8e-16 m beyond an end); the depth error 5.8e-6 m outside and
// 1.3e-4 m inside; the normal within 5.0e-3 rad outside (bounds up to 0.084 rad) and 6.0e-3 inside.
TEST(BulletContact, CylinderWithinTheGapBulletsAnswerCertifies) {
  const std::uint64_t seed = 2026;
  for (const bool outside : {true, false}) {
    const Stats s = run(SdfKind::CappedCylinder, seed, 300, outside);
    const std::string what = std::string("capped_cylinder, centre ") + (outside ? "outside" : "inside") + ", seed " +
                             std::to_string(seed);
    EXPECT_EQ(s.missing, 0) << what;
    EXPECT_GE(s.tested, 50) << what;
    EXPECT_LE(s.bracket_excess, 1e-12) << what;
    if (outside) EXPECT_LE(s.angle_excess, 0.0) << what;
    else EXPECT_LT(s.max_angle, 0.05) << what;
    std::printf("%s: %d contacts, max depth error %.3g m, max gap %.3g m, bracket excess %.3g m, max normal angle %.3g rad"
                " (largest bound %.3g)\n",
                what.c_str(), s.tested, s.max_distance_error, s.max_gap, s.bracket_excess, s.max_angle, s.max_angle_bound);
  }
}

TEST(BulletOracle, PointDistancesAgreeWithTheSdf) {
  const char* shapes[] = {R"({"shape": "sphere", "radius": 0.5, "translate": [0.1, 0, 0]})",
                          R"({"shape": "box", "half_extents": [0.5, 0.3, 0.4], "rotate_deg": [10, 20, 30]})",
                          R"({"shape": "capsule", "a": [0, -0.3, 0], "b": [0.2, 0.3, 0], "radius": 0.2})"};
  // Not the capped cylinder: Bullet's GJK on btCylinderShape stops early and overestimates the
  // distance by up to 0.3% (seen: 0.41306 for 0.41185), beyond its stated termination bound.
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (const char* s : shapes) {
    SCOPED_TRACE(s);
    const SdfNode n = parse_sdf_json(s, "t", "");
    int compared = 0;
    for (int i = 0; i < 300; ++i) {
      const Vec3d p(u(rng), u(rng), u(rng));
      const double f = ref::distance(n, p);
      if (f < 0.01) continue;  // separated points only: GJK's distance (EPA depths are looser)
      const auto b = bullet::signed_distance(n, p);
      ASSERT_TRUE(b);
      ++compared;
      // Bullet in double: GJK converges exactly on polytopes and sphere-swept shapes; its
      // termination (squared-distance gain below 1e-12 of |v|²) leaves a relative error of 1e-12
      // of a distance up to 2 m, plus double rounding of positions of 2 m: 1e-11 absolute.
      const double tol = 1e-11;
      EXPECT_NEAR(*b, f, tol) << "at " << p.transpose() << " (seed 2)";
    }
    EXPECT_GT(compared, 100);
  }
  EXPECT_FALSE(bullet::signed_distance(parse_sdf_json(R"({"shape": "torus", "major_radius": 1, "minor_radius": 0.2})", "t", ""),
                                       {2, 0, 0}));
}
