// Evaluation of an SDF tree: a post-order walk. Transforms map the query into the node's frame,
//   p_local = Rᵀ (p − t) / s,   f(p) = s · f_local(p_local),   ∇f(p) = R ∇f_local(p_local),
// which keeps distances exact because the scale s is uniform.
#include <algorithm>
#include <cmath>

#include "reference/sdf/primitives.h"
#include "reference/sdf/sdf.h"

namespace softmarch::ref {
namespace {

Vec3d to_local(const Transform& t, const Vec3d& p) {
  if (t.identity()) return p;
  return t.rotation().transpose() * (p - t.translate) / t.scale;
}

// Analytic gradients of the primitives, where they are cheap; false means "use differences".
bool primitive_gradient(const SdfNode& n, const Vec3d& p, Vec3d* g) {
  switch (n.kind) {
    case SdfKind::Sphere: {
      const double l = p.norm();
      *g = l > 0 ? Vec3d(p / l) : Vec3d::UnitY();
      return true;
    }
    case SdfKind::Plane: *g = n.normal; return true;
    case SdfKind::Box:
    case SdfKind::RoundBox: {
      const double r = n.kind == SdfKind::RoundBox ? n.radius : 0.0;
      const Vec3d q = p.cwiseAbs() - n.half_extents + Vec3d::Constant(r);
      const Vec3d s(p.x() < 0 ? -1 : 1, p.y() < 0 ? -1 : 1, p.z() < 0 ? -1 : 1);
      const Vec3d qp = q.cwiseMax(0.0);
      if (qp.norm() > 0) {
        *g = qp.normalized().cwiseProduct(s);
      } else {  // inside: the nearest face's normal
        int i = 0;
        q.maxCoeff(&i);
        *g = Vec3d::Zero();
        (*g)[i] = s[i];
      }
      return true;
    }
    case SdfKind::Torus: {
      const double rho = std::hypot(p.x(), p.z());
      const Vec2d q(rho - n.major_radius, p.y());
      const double l = q.norm();
      if (l == 0 || rho == 0) return false;
      *g = Vec3d(q.x() * p.x() / rho, q.y(), q.x() * p.z() / rho) / l;
      return true;
    }
    case SdfKind::Capsule: {
      const Vec3d pa = p - n.a, ba = n.b - n.a;
      const double bb = ba.dot(ba);
      const double h = bb > 0 ? std::clamp(pa.dot(ba) / bb, 0.0, 1.0) : 0.0;
      const Vec3d d = pa - h * ba;
      if (d.norm() == 0) return false;
      *g = d.normalized();
      return true;
    }
    case SdfKind::CappedCylinder: {
      const double rho = std::hypot(p.x(), p.z());
      if (rho == 0) return false;
      const Vec2d d = Vec2d(rho, std::abs(p.y())) - Vec2d(n.radius, n.half_height);
      const Vec2d dp = d.cwiseMax(0.0);
      Vec2d g2;
      if (dp.norm() > 0) g2 = dp.normalized();
      else g2 = d.x() > d.y() ? Vec2d(1, 0) : Vec2d(0, 1);
      *g = Vec3d(g2.x() * p.x() / rho, g2.y() * (p.y() < 0 ? -1 : 1), g2.x() * p.z() / rho);
      return true;
    }
    default: return false;
  }
}

template <bool kGrad>
SdfSample eval(const SdfNode& n, const Vec3d& p_world, double fd_step) {
  const Vec3d p = to_local(n.transform, p_world);
  SdfSample out;
  if (is_primitive(n.kind)) {
    out.distance = primitive_distance(n, p);
    if constexpr (kGrad) {
      if (!primitive_gradient(n, p, &out.gradient)) {
        for (int i = 0; i < 3; ++i) {
          Vec3d e = Vec3d::Zero();
          e[i] = fd_step;
          out.gradient[i] = (primitive_distance(n, p + e) - primitive_distance(n, p - e)) / (2 * fd_step);
        }
      }
    }
  } else {
    switch (n.kind) {
      case SdfKind::Union:
      case SdfKind::Intersection: {
        const bool uni = n.kind == SdfKind::Union;
        out = eval<kGrad>(n.children[0], p, fd_step);
        for (std::size_t i = 1; i < n.children.size(); ++i) {
          SdfSample c = eval<kGrad>(n.children[i], p, fd_step);
          if (uni ? c.distance < out.distance : c.distance > out.distance) out = c;
        }
        break;
      }
      case SdfKind::Subtraction: {  // max(a, −b) with b the union of the other children
        out = eval<kGrad>(n.children[0], p, fd_step);
        for (std::size_t i = 1; i < n.children.size(); ++i) {
          SdfSample c = eval<kGrad>(n.children[i], p, fd_step);
          if (-c.distance > out.distance) {
            out.distance = -c.distance;
            if constexpr (kGrad) out.gradient = -c.gradient;
            // the colour stays the first child's: a subtraction carves, it does not paint
          }
        }
        break;
      }
      case SdfKind::SmoothUnion:
      case SdfKind::SmoothSubtraction:
      case SdfKind::SmoothIntersection: {
        // smooth union: smin(a, b); smooth intersection: −smin(−a, −b); smooth subtraction of b
        // from a: −smin(−a, b) = smooth max(a, −b).
        const SdfSample A = eval<kGrad>(n.children[0], p, fd_step);
        const SdfSample B = eval<kGrad>(n.children[1], p, fd_step);
        const double sa = n.kind == SdfKind::SmoothUnion ? 1.0 : -1.0;
        const double sb = n.kind == SdfKind::SmoothIntersection ? -1.0 : 1.0;
        double h = 0;
        out.distance = sa * smin(sa * A.distance, sb * B.distance, n.k, &h);
        if constexpr (kGrad) out.gradient = h * A.gradient + (1 - h) * (sa * sb) * B.gradient;
        out.color = n.kind == SdfKind::SmoothSubtraction ? A.color : Vec3d(h * A.color + (1 - h) * B.color);
        break;
      }
      case SdfKind::Round:
        out = eval<kGrad>(n.children[0], p, fd_step);
        out.distance -= n.radius;
        break;
      case SdfKind::Onion:
        out = eval<kGrad>(n.children[0], p, fd_step);
        if constexpr (kGrad) {
          if (out.distance < 0) out.gradient = -out.gradient;
        }
        out.distance = std::abs(out.distance) - n.thickness;
        break;
      case SdfKind::Mask: {
        out = eval<kGrad>(n.children[0], p, fd_step);
        const SdfSample m = eval<kGrad>(n.children[1], p, fd_step);
        if (m.distance > out.distance) {
          out.distance = m.distance;
          if constexpr (kGrad) out.gradient = m.gradient;
        }
        break;
      }
      case SdfKind::Displace: {
        // f = a + A sin(ωx) sin(ωy) sin(ωz); ∇f = ∇a + A ω (cos sin sin, sin cos sin, sin sin cos).
        out = eval<kGrad>(n.children[0], p, fd_step);
        const double w = n.frequency;
        const double sx = std::sin(w * p.x()), sy = std::sin(w * p.y()), sz = std::sin(w * p.z());
        out.distance += n.amplitude * sx * sy * sz;
        if constexpr (kGrad)
          out.gradient += n.amplitude * w *
                          Vec3d(std::cos(w * p.x()) * sy * sz, sx * std::cos(w * p.y()) * sz, sx * sy * std::cos(w * p.z()));
        break;
      }
      case SdfKind::Clip: {
        out = eval<kGrad>(n.children[0], p, fd_step);
        const double c = n.normal.dot(p) - n.offset;
        if (c > out.distance) {
          out.distance = c;
          if constexpr (kGrad) out.gradient = n.normal;
        }
        break;
      }
      default: break;
    }
  }
  if (!n.transform.identity()) {
    out.distance *= n.transform.scale;
    if constexpr (kGrad) out.gradient = n.transform.rotation() * out.gradient;
  }
  if (n.color) out.color = *n.color;
  return out;
}

}  // namespace

double distance(const SdfNode& n, const Vec3d& p) { return eval<false>(n, p, 0).distance; }
SdfSample evaluate(const SdfNode& n, const Vec3d& p) { return eval<false>(n, p, 0); }
SdfSample evaluate_with_gradient(const SdfNode& n, const Vec3d& p, double fd_step) {
  return eval<true>(n, p, fd_step);
}

Vec3d gradient_fd(const SdfNode& n, const Vec3d& p, double h) {
  Vec3d g;
  for (int i = 0; i < 3; ++i) {
    Vec3d e = Vec3d::Zero();
    e[i] = h;
    g[i] = (distance(n, p + e) - distance(n, p - e)) / (2 * h);
  }
  return g;
}

}  // namespace softmarch::ref
