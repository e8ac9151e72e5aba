// SDF primitives (Quilez). Every formula is the exact Euclidean signed distance except the
// ellipsoid, which is a 1-Lipschitz lower bound (see sd_ellipsoid).
#include "reference/sdf/primitives.h"

#include <algorithm>
#include <cmath>

namespace softmarch::ref {

double sd_sphere(const Vec3d& p, double r) { return p.norm() - r; }

// q = |p| − b: outside, the distance to the nearest point is |max(q, 0)|; inside (all q < 0) it is
// the distance to the nearest face, −min_i(−q_i) = max_i q_i.
double sd_box(const Vec3d& p, const Vec3d& b) {
  const Vec3d q = p.cwiseAbs() - b;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// A box of half extents b − r, offset by r (Minkowski sum with a ball).
double sd_round_box(const Vec3d& p, const Vec3d& b, double r) {
  const Vec3d q = p.cwiseAbs() - b + Vec3d::Constant(r);
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - r;
}

double sd_plane(const Vec3d& p, const Vec3d& n, double offset) { return n.dot(p) - offset; }

// The tube of radius r around the circle of radius R in the xz plane: reduce to 2D (ρ − R, y).
double sd_torus(const Vec3d& p, double R, double r) {
  const Vec2d q(std::hypot(p.x(), p.z()) - R, p.y());
  return q.norm() - r;
}

// Distance to the segment a–b (clamped projection parameter h), minus r.
double sd_capsule(const Vec3d& p, const Vec3d& a, const Vec3d& b, double r) {
  const Vec3d pa = p - a, ba = b - a;
  const double bb = ba.dot(ba);
  const double h = bb > 0 ? std::clamp(pa.dot(ba) / bb, 0.0, 1.0) : 0.0;
  return (pa - h * ba).norm() - r;
}

// A 2D box in (ρ, y) of half extents (r, h).
double sd_capped_cylinder(const Vec3d& p, double r, double h) {
  const Vec2d d = Vec2d(std::hypot(p.x(), p.z()), std::abs(p.y())) - Vec2d(r, h);
  return std::min(std::max(d.x(), d.y()), 0.0) + d.cwiseMax(0.0).norm();
}

// In (ρ, y): ca is the offset to the nearest cap disc, cb to the nearest point of the slanted side
// segment from (r1, −h) to (r2, h); the sign is negative when inside both the slab and the side.
double sd_capped_cone(const Vec3d& p, double h, double r1, double r2) {
  const Vec2d q(std::hypot(p.x(), p.z()), p.y());
  const Vec2d k1(r2, h), k2(r2 - r1, 2.0 * h);
  const Vec2d ca(q.x() - std::min(q.x(), q.y() < 0.0 ? r1 : r2), std::abs(q.y()) - h);
  const Vec2d cb = q - k1 + k2 * std::clamp((k1 - q).dot(k2) / k2.dot(k2), 0.0, 1.0);
  const double s = (cb.x() < 0.0 && ca.y() < 0.0) ? -1.0 : 1.0;
  return s * std::sqrt(std::min(ca.dot(ca), cb.dot(cb)));
}

// Ellipsoid as a scaled sphere: f = (|p / r| − 1) · min(r). Its zero set is the ellipsoid, and it
// is 1-Lipschitz (∇f = min(r) (p/r²) / |p/r| and |p/r²| ≤ |p/r| / min(r)), hence a lower bound of
// the distance. Quilez's "improved" k0 (k0 − 1) / k1 (k1 = |p/r²|) is closer to the distance away
// from the centre but has a direction-dependent limit −k0/k1 ∈ [−max r, −min r] at the centre, so
// no Lipschitz bound holds there (found by SdfProperties.LipschitzBoundHolds; kept as
// SdfBadCases.QuilezEllipsoidIsNotLipschitzAtTheCentre). We use the provable bound.
double sd_ellipsoid(const Vec3d& p, const Vec3d& radii) {
  return (p.cwiseQuotient(radii).norm() - 1.0) * radii.minCoeff();
}

double sd_ellipsoid_quilez(const Vec3d& p, const Vec3d& radii) {
  const double k0 = p.cwiseQuotient(radii).norm();
  const double k1 = p.cwiseQuotient(radii.cwiseProduct(radii)).norm();
  if (k1 == 0.0) return -radii.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

// Exact octahedron |x| + |y| + |z| = s: fold into the first octant, find the face region
// (3 p_i < m), and measure to the nearest point of that triangle.
double sd_octahedron(const Vec3d& p_in, double s) {
  const Vec3d p = p_in.cwiseAbs();
  const double m = p.x() + p.y() + p.z() - s;
  Vec3d q;
  if (3.0 * p.x() < m) q = p;
  else if (3.0 * p.y() < m) q = Vec3d(p.y(), p.z(), p.x());
  else if (3.0 * p.z() < m) q = Vec3d(p.z(), p.x(), p.y());
  else return m * 0.57735026918962576;  // m / sqrt(3): distance to the face plane
  const double k = std::clamp(0.5 * (q.z() - q.y() + s), 0.0, s);
  return Vec3d(q.x(), q.y() - s + k, q.z() - k).norm();
}

double primitive_distance(const SdfNode& n, const Vec3d& p) {
  switch (n.kind) {
    case SdfKind::Sphere: return sd_sphere(p, n.radius);
    case SdfKind::Box: return sd_box(p, n.half_extents);
    case SdfKind::RoundBox: return sd_round_box(p, n.half_extents, n.radius);
    case SdfKind::Plane: return sd_plane(p, n.normal, n.offset);
    case SdfKind::Torus: return sd_torus(p, n.major_radius, n.minor_radius);
    case SdfKind::Capsule: return sd_capsule(p, n.a, n.b, n.radius);
    case SdfKind::CappedCylinder: return sd_capped_cylinder(p, n.radius, n.half_height);
    case SdfKind::CappedCone: return sd_capped_cone(p, n.half_height, n.radius_bottom, n.radius_top);
    case SdfKind::Ellipsoid: return sd_ellipsoid(p, n.radii);
    case SdfKind::Octahedron: return sd_octahedron(p, n.size);
    default: return kInf;
  }
}

double smin(double a, double b, double k, double* h_out) {
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  if (h_out) *h_out = h;
  return b + h * (a - b) - k * h * (1.0 - h);
}

}  // namespace softmarch::ref
