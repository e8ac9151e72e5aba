#include "conformance/truth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace softmarch::conform {
namespace {

// --- 2D profiles in the meridian half-plane (ρ ≥ 0, y) -----------------------------------------

double segment_distance2(const Vec2d& p, const Vec2d& a, const Vec2d& b) {
  const Vec2d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

// Signed distance to a solid of revolution whose profile is the polygon `poly` (closed, its
// edges on the axis ρ = 0 are not surface). Sign from the even-odd rule.
double profile_distance(const std::vector<Vec2d>& poly, const Vec2d& q) {
  double d = kInf;
  bool inside = false;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec2d& a = poly[i];
    const Vec2d& b = poly[(i + 1) % poly.size()];
    if (!(a.x() == 0 && b.x() == 0)) d = std::min(d, segment_distance2(q, a, b));
    if ((a.y() > q.y()) != (b.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
      if (q.x() < x) inside = !inside;
    }
  }
  return inside ? -d : d;
}

// --- box by clamping ---------------------------------------------------------------------------
double box_distance(const Vec3d& b, const Vec3d& p) {
  const Vec3d closest = p.cwiseMax(-b).cwiseMin(b);
  if (closest != p) return (p - closest).norm();
  double inner = kInf;  // inside: the nearest face
  for (int i = 0; i < 3; ++i) inner = std::min(inner, b[i] - std::abs(p[i]));
  return -inner;
}

// --- point-triangle distance (Ericson, Real-Time Collision Detection, 5.1.5) ------------------
double triangle_distance(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

double octahedron_distance(double s, const Vec3d& p) {
  double d = kInf;
  for (double sx : {-s, s})
    for (double sy : {-s, s})
      for (double sz : {-s, s}) d = std::min(d, triangle_distance(p, {sx, 0, 0}, {0, sy, 0}, {0, 0, sz}));
  return p.cwiseAbs().sum() < s ? -d : d;
}

// --- Eberly: distance from a point to an ellipse / ellipsoid, first quadrant/octant -----------
double robust_length(double a, double b) {
  const double m = std::max(std::abs(a), std::abs(b));
  if (m == 0) return 0;
  return m * std::hypot(a / m, b / m);
}
double robust_length(double a, double b, double c) {
  const double m = std::max({std::abs(a), std::abs(b), std::abs(c)});
  if (m == 0) return 0;
  return m * std::sqrt((a / m) * (a / m) + (b / m) * (b / m) + (c / m) * (c / m));
}

double root2(double r0, double z0, double z1, double g) {
  const double n0 = r0 * z0;
  double s0 = z1 - 1, s1 = g < 0 ? 0 : robust_length(n0, z1) - 1, s = 0;
  for (int i = 0; i < 1100; ++i) {
    s = 0.5 * (s0 + s1);
    if (s == s0 || s == s1) break;
    const double a = n0 / (s + r0), b = z1 / (s + 1);
    g = a * a + b * b - 1;
    if (g > 0) s0 = s;
    else if (g < 0) s1 = s;
    else break;
  }
  return s;
}

// e0 ≥ e1 > 0, y0, y1 ≥ 0; returns the unsigned distance.
double ellipse_distance(double e0, double e1, double y0, double y1) {
  if (y1 > 0) {
    if (y0 > 0) {
      const double z0 = y0 / e0, z1 = y1 / e1, g = z0 * z0 + z1 * z1 - 1;
      if (g == 0) return 0;
      const double r0 = (e0 / e1) * (e0 / e1), s = root2(r0, z0, z1, g);
      const double x0 = r0 * y0 / (s + r0), x1 = y1 / (s + 1);
      return std::hypot(x0 - y0, x1 - y1);
    }
    return std::abs(y1 - e1);
  }
  const double numer0 = e0 * y0, denom0 = e0 * e0 - e1 * e1;
  if (numer0 < denom0) {
    const double xde0 = numer0 / denom0, x0 = e0 * xde0, x1 = e1 * std::sqrt(1 - xde0 * xde0);
    return std::hypot(x0 - y0, x1);
  }
  return std::abs(y0 - e0);
}

double root3(double r0, double r1, double z0, double z1, double z2, double g) {
  const double n0 = r0 * z0, n1 = r1 * z1;
  double s0 = z2 - 1, s1 = g < 0 ? 0 : robust_length(n0, n1, z2) - 1, s = 0;
  for (int i = 0; i < 1100; ++i) {
    s = 0.5 * (s0 + s1);
    if (s == s0 || s == s1) break;
    const double a = n0 / (s + r0), b = n1 / (s + r1), c = z2 / (s + 1);
    g = a * a + b * b + c * c - 1;
    if (g > 0) s0 = s;
    else if (g < 0) s1 = s;
    else break;
  }
  return s;
}

// e0 ≥ e1 ≥ e2 > 0, y ≥ 0 componentwise; unsigned distance.
double ellipsoid_distance_sorted(double e0, double e1, double e2, double y0, double y1, double y2) {
  if (y2 > 0) {
    if (y1 > 0) {
      if (y0 > 0) {
        const double z0 = y0 / e0, z1 = y1 / e1, z2 = y2 / e2, g = z0 * z0 + z1 * z1 + z2 * z2 - 1;
        if (g == 0) return 0;
        const double r0 = (e0 / e2) * (e0 / e2), r1 = (e1 / e2) * (e1 / e2);
        const double s = root3(r0, r1, z0, z1, z2, g);
        const double x0 = r0 * y0 / (s + r0), x1 = r1 * y1 / (s + r1), x2 = y2 / (s + 1);
        return std::sqrt((x0 - y0) * (x0 - y0) + (x1 - y1) * (x1 - y1) + (x2 - y2) * (x2 - y2));
      }
      return ellipse_distance(e1, e2, y1, y2);
    }
    if (y0 > 0) return ellipse_distance(e0, e2, y0, y2);
    return std::abs(y2 - e2);
  }
  const double denom0 = e0 * e0 - e2 * e2, denom1 = e1 * e1 - e2 * e2;
  const double numer0 = e0 * y0, numer1 = e1 * y1;
  if (numer0 < denom0 && numer1 < denom1) {
    const double xde0 = numer0 / denom0, xde1 = numer1 / denom1;
    const double discr = 1 - xde0 * xde0 - xde1 * xde1;
    if (discr > 0) {
      const double x0 = e0 * xde0, x1 = e1 * xde1, x2 = e2 * std::sqrt(discr);
      return std::sqrt((x0 - y0) * (x0 - y0) + (x1 - y1) * (x1 - y1) + x2 * x2);
    }
  }
  return ellipse_distance(e0, e1, y0, y1);
}

double local_truth(const SdfNode& n, const Vec3d& p, bool* ok) {
  *ok = true;
  const double rho = std::hypot(p.x(), p.z());
  switch (n.kind) {
    case SdfKind::Sphere: return p.norm() - n.radius;
    case SdfKind::Box: return box_distance(n.half_extents, p);
    case SdfKind::RoundBox: return box_distance(n.half_extents.array() - n.radius, p) - n.radius;
    case SdfKind::Plane: return n.normal.dot(p) - n.offset;
    case SdfKind::Torus: return std::hypot(rho - n.major_radius, p.y()) - n.minor_radius;
    case SdfKind::Capsule: {
      const Vec3d ab = n.b - n.a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - n.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      return (p - (n.a + t * ab)).norm() - n.radius;
    }
    case SdfKind::CappedCylinder:
      return profile_distance({{0, -n.half_height}, {n.radius, -n.half_height}, {n.radius, n.half_height}, {0, n.half_height}},
                              {rho, p.y()});
    case SdfKind::CappedCone: {
      std::vector<Vec2d> poly{{0, -n.half_height}};
      if (n.radius_bottom > 0) poly.emplace_back(n.radius_bottom, -n.half_height);
      if (n.radius_top > 0) poly.emplace_back(n.radius_top, n.half_height);
      poly.emplace_back(0, n.half_height);
      return profile_distance(poly, {rho, p.y()});
    }
    case SdfKind::Ellipsoid: return ellipsoid_distance(n.radii, p);
    case SdfKind::Octahedron: return octahedron_distance(n.size, p);
    default: break;
  }
  if ((n.kind == SdfKind::Round || n.kind == SdfKind::Onion) && has_closed_form(n)) {
    const auto c = closed_form_distance(n.children[0], p);
    if (c) return n.kind == SdfKind::Round ? *c - n.radius : std::abs(*c) - n.thickness;
  }
  if ((n.kind == SdfKind::Union || n.kind == SdfKind::Intersection) && n.children.size() == 1) {
    const auto c = closed_form_distance(n.children[0], p);
    if (c) return *c;
  }
  *ok = false;
  return 0;
}

}  // namespace

double ellipsoid_distance(const Vec3d& radii, const Vec3d& p) {
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return radii[a] > radii[b]; });
  const double e0 = radii[order[0]], e1 = radii[order[1]], e2 = radii[order[2]];
  const double y0 = std::abs(p[order[0]]), y1 = std::abs(p[order[1]]), y2 = std::abs(p[order[2]]);
  const double d = ellipsoid_distance_sorted(e0, e1, e2, y0, y1, y2);
  const double k = (y0 / e0) * (y0 / e0) + (y1 / e1) * (y1 / e1) + (y2 / e2) * (y2 / e2);
  return k < 1 ? -d : d;
}

namespace {
// The tree's value is the exact distance (so offsets of it are exact too): every primitive but
// the ellipsoid, whose formula is a bound — its zero set is the true ellipsoid, but {f = r} is not
// the true offset surface.
bool exact_formula(const SdfNode& n) {
  if (is_primitive(n.kind)) return n.kind != SdfKind::Ellipsoid;
  if (n.kind == SdfKind::Round || n.kind == SdfKind::Onion) return exact_formula(n.children[0]);
  if ((n.kind == SdfKind::Union || n.kind == SdfKind::Intersection) && n.children.size() == 1)
    return exact_formula(n.children[0]);
  return false;
}
}  // namespace

bool has_closed_form(const SdfNode& n) {
  if (is_primitive(n.kind)) return true;
  if (n.kind == SdfKind::Round || n.kind == SdfKind::Onion) return exact_formula(n.children[0]);
  if ((n.kind == SdfKind::Union || n.kind == SdfKind::Intersection) && n.children.size() == 1)
    return has_closed_form(n.children[0]);
  return false;
}

std::optional<double> closed_form_distance(const SdfNode& n, const Vec3d& p) {
  const Transform& t = n.transform;
  const Vec3d local = t.identity() ? p : Vec3d(t.rotation().transpose() * (p - t.translate) / t.scale);
  bool ok = false;
  const double d = local_truth(n, local, &ok);
  if (!ok) return std::nullopt;
  return d * t.scale;
}

}  // namespace softmarch::conform
