// What each node guarantees: exactness, Lipschitz bound, and a box containing {f ≤ c}.
//
// Exactness. Every primitive but the ellipsoid (a 1-Lipschitz bound) is the exact signed distance. A 1-Lipschitz f with
// the right sign is automatically a lower bound, |f(p)| ≤ dist(p, {f = 0}), since f vanishes at the
// nearest zero. min, max, the quadratic smin (∂/∂a = h, ∂/∂b = 1 − h, so |∇f| ≤ 1), the offset
// f − r and |f| − t preserve 1-Lipschitz, hence children that are exact or bounds give a bound.
// f − r and |f| − t of an exact distance stay exact (offset surfaces of a distance function).
// Rigid motions and uniform scale preserve everything.
//
// Lipschitz. L(min/max/smin of children) = max L(children); offsets keep L; transforms keep L.
// Every primitive is 1-Lipschitz; L > 1 enters through the displacement: |∇(A Π sin(ω x_i))| ≤
// A ω √3 (each partial derivative is at most A ω in magnitude), so L = L_child + A ω √3, and the
// result is neither exact nor a bound (Exactness::None: sphere tracing steps by f / L).
// Displacement bounds: A Π sin ≥ −A, so {f ≤ c} ⊂ {child ≤ c + A}.
//
// Bounds of the sublevel set {f ≤ c}, c ≥ 0. For an exact primitive it is the solid grown by c.
// min ≤ c ⇔ a ≤ c or b ≤ c (merge); max ≤ c ⇒ both (intersect); smin ≥ min − k/4 (so grow c by
// k/4 and merge); smooth max ≥ max (intersect); f − r ≤ c ⇔ f ≤ c + r; |f| − t ≤ c ⇒ f ≤ c + t.
// Ellipsoid: f = (k0 − 1) min(r) ≤ c ⇔ k0 ≤ 1 + c / min(r), k0 = |p / r|.
#include <algorithm>
#include <cmath>

#include "reference/sdf/sdf.h"

namespace softmarch::ref {

Exactness exactness(const SdfNode& n) {
  if (is_primitive(n.kind)) return n.kind == SdfKind::Ellipsoid ? Exactness::Bound : Exactness::Exact;
  Exactness worst = Exactness::Exact;
  for (const SdfNode& c : n.children) worst = std::max(worst, exactness(c));
  if (worst == Exactness::None) return Exactness::None;
  switch (n.kind) {
    case SdfKind::Displace: return n.amplitude > 0 ? Exactness::None : worst;
    case SdfKind::Round:
    case SdfKind::Onion: return worst;
    case SdfKind::Union:
    case SdfKind::Intersection:
      return n.children.size() == 1 ? worst : Exactness::Bound;
    default: return Exactness::Bound;
  }
}

double lipschitz(const SdfNode& n) {
  if (is_primitive(n.kind)) return 1.0;  // the ellipsoid too: see primitives.cpp
  double L = 1.0;
  for (const SdfNode& c : n.children) L = std::max(L, lipschitz(c));
  if (n.kind == SdfKind::Displace) L += n.amplitude * n.frequency * std::sqrt(3.0);
  return L;
}

namespace {

Aabb halfspace_box(const Vec3d& nrm, double offset) {
  // {n·x ≤ offset}: bounded on one side only when n is an axis direction.
  Aabb box = Aabb::everything();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(std::abs(nrm[i]) - 1.0) < 1e-15) {
      if (nrm[i] > 0) box.hi[i] = offset;
      else box.lo[i] = -offset;
    }
  }
  return box;
}

Aabb local_bounds(const SdfNode& n, double c) {
  auto sym = [](const Vec3d& h) { return Aabb{-h, h}; };
  switch (n.kind) {
    case SdfKind::Sphere: return sym(Vec3d::Constant(n.radius + c));
    case SdfKind::Box:
    case SdfKind::RoundBox: return sym(n.half_extents.array() + c);
    case SdfKind::Plane: return halfspace_box(n.normal, n.offset + c);
    case SdfKind::Torus: {
      const double R = n.major_radius + n.minor_radius + c;
      return sym(Vec3d(R, n.minor_radius + c, R));
    }
    case SdfKind::Capsule: {
      const Vec3d r = Vec3d::Constant(n.radius + c);
      return {n.a.cwiseMin(n.b) - r, n.a.cwiseMax(n.b) + r};
    }
    case SdfKind::CappedCylinder: return sym(Vec3d(n.radius + c, n.half_height + c, n.radius + c));
    case SdfKind::CappedCone: {
      const double r = std::max(n.radius_bottom, n.radius_top) + c;
      return sym(Vec3d(r, n.half_height + c, r));
    }
    case SdfKind::Ellipsoid: return sym(n.radii * (1.0 + c / n.radii.minCoeff()));
    case SdfKind::Octahedron: return sym(Vec3d::Constant(n.size + c));
    case SdfKind::Union:
    case SdfKind::SmoothUnion: {
      const double cc = c + (n.kind == SdfKind::SmoothUnion ? n.k / 4 : 0.0);
      Aabb box;
      for (const SdfNode& ch : n.children) box = Aabb::merge(box, bounds(ch, cc));
      return box;
    }
    case SdfKind::Intersection:
    case SdfKind::SmoothIntersection:
    case SdfKind::Mask: {
      Aabb box = Aabb::everything();
      for (const SdfNode& ch : n.children) box = Aabb::intersect(box, bounds(ch, c));
      return box;
    }
    case SdfKind::Subtraction:
    case SdfKind::SmoothSubtraction: return bounds(n.children[0], c);
    case SdfKind::Round: return bounds(n.children[0], c + n.radius);
    case SdfKind::Onion: return bounds(n.children[0], c + n.thickness);
    case SdfKind::Clip: return Aabb::intersect(bounds(n.children[0], c), halfspace_box(n.normal, n.offset + c));
    case SdfKind::Displace: return bounds(n.children[0], c + n.amplitude);
  }
  return Aabb::everything();
}

}  // namespace

Aabb bounds(const SdfNode& n, double c) {
  const Transform& t = n.transform;
  if (t.identity()) return local_bounds(n, c);
  const Aabb local = local_bounds(n, c / t.scale);
  if (local.empty()) return local;
  const Mat3d R = t.rotation();
  if (!local.bounded()) {
    // An unbounded box stays axis-aligned only under a signed permutation of the axes.
    const bool permutation = ((R.cwiseAbs().array() - R.cwiseAbs().array().round()).abs() < 1e-12).all();
    if (!permutation) return Aabb::everything();
    Aabb out;
    for (int i = 0; i < 3; ++i) {
      int j = 0;
      R.row(i).cwiseAbs().maxCoeff(&j);
      const double s = R(i, j) > 0 ? 1.0 : -1.0;
      const double a = s * t.scale * local.lo[j], b = s * t.scale * local.hi[j];
      out.lo[i] = std::min(a, b) + t.translate[i];
      out.hi[i] = std::max(a, b) + t.translate[i];
    }
    return out;
  }
  Aabb out;
  for (int k = 0; k < 8; ++k) {
    const Vec3d corner((k & 1) ? local.hi.x() : local.lo.x(), (k & 2) ? local.hi.y() : local.lo.y(),
                       (k & 4) ? local.hi.z() : local.lo.z());
    out.extend(t.translate + R * (t.scale * corner));
  }
  return out;
}

SdfFieldInfo analyze(const SdfNode& n) {
  SdfFieldInfo info;
  info.exactness = exactness(n);
  info.lipschitz = lipschitz(n);
  info.bounds = bounds(n, 0.0);
  return info;
}

}  // namespace softmarch::ref
