// softmarch/core/math.h — the shared numeric vocabulary: Eigen vectors in double (reference) and
// float (optimized), and an axis-aligned box.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <algorithm>
#include <cmath>
#include <limits>

namespace softmarch {

using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;
using Vec4d = Eigen::Vector4d;
using Mat3d = Eigen::Matrix3d;
using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;
using Vec4f = Eigen::Vector4f;
using Mat3f = Eigen::Matrix3f;

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kPi = 3.14159265358979323846;

inline bool all_finite(const Vec3d& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// Axis-aligned box [lo, hi]. Empty when any lo > hi; may be infinite (a plane's half-space).
struct Aabb {
  Vec3d lo{kInf, kInf, kInf};
  Vec3d hi{-kInf, -kInf, -kInf};

  static Aabb everything() { return {Vec3d::Constant(-kInf), Vec3d::Constant(kInf)}; }
  bool empty() const { return (lo.array() > hi.array()).any(); }
  bool bounded() const { return all_finite(lo) && all_finite(hi); }
  bool contains(const Vec3d& p, double slack = 0.0) const {
    return (p.array() >= lo.array() - slack).all() && (p.array() <= hi.array() + slack).all();
  }
  void extend(const Vec3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Aabb expanded(double r) const {
    if (empty()) return *this;
    return {lo.array() - r, hi.array() + r};
  }
  Vec3d center() const { return 0.5 * (lo + hi); }
  Vec3d extent() const { return hi - lo; }
  static Aabb merge(const Aabb& a, const Aabb& b) { return {a.lo.cwiseMin(b.lo), a.hi.cwiseMax(b.hi)}; }
  static Aabb intersect(const Aabb& a, const Aabb& b) { return {a.lo.cwiseMax(b.lo), a.hi.cwiseMin(b.hi)}; }
};

}  // namespace softmarch
