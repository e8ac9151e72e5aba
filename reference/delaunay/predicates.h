// softmarch/reference/delaunay/predicates.h — exact geometric predicates for Delaunay.
//
// Source: J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust Geometric
// Predicates", Discrete Comput. Geom. 18 (1997). Each predicate evaluates its determinant in
// double precision with an a-priori error bound (Shewchuk's "errbound A", §4.3, for the same order
// of operations); when the value lies inside the bound it is recomputed exactly with expansion
// arithmetic (§2: Two-Sum, Two-Product by Dekker's split, zero-eliminating expansion sums and
// scalings). Departure: Shewchuk's intermediate adaptive stages B and C are skipped — the exact
// stage follows the filter directly — which is simpler and only slower on near-degenerate input.
//
// Exactness needs round-to-nearest doubles without fused multiply-add (CMake builds with
// -ffp-contract=off) and coordinates whose degree-5 products neither overflow nor underflow:
// core/delaunay.h's distinct_points() refuses |x| > 1e30 and 0 < |x| < 1e-30.
//
// Conventions (DESIGN.md): orient3d(a,b,c,d) = det[b−a; c−a; d−a] = ((b−a)×(c−a))·(d−a), so a
// positively oriented tet has orient3d > 0. insphere(a,b,c,d,e) > 0 when e lies strictly inside the
// sphere through a,b,c,d and that tet is positively oriented (the sign flips with the orientation).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>

#include "core/math.h"

namespace softmarch::pred {

// Exact signs (−1, 0, +1), no filter: used after a filter fails, and by the tests.
int orient3d_exact(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d);
int insphere_exact(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e);
// Exact: are a, b, c on one line? (All three coordinate-plane projections have zero area.)
bool collinear(const Vec3d& a, const Vec3d& b, const Vec3d& c);

inline constexpr double kEpsilon = 0x1p-53;  // half an ulp of 1: the unit roundoff
inline constexpr double kOrientBound = (7.0 + 56.0 * kEpsilon) * kEpsilon;      // o3derrboundA
inline constexpr double kInsphereBound = (16.0 + 224.0 * kEpsilon) * kEpsilon;  // isperrboundA

// The determinants in double, in the order of operations the error bounds below assume, and the
// magnitudes those bounds scale with: the permanent (the same expansion with every term made
// positive) and the largest |coordinate difference| m.
struct Evaluated {
  double det, perm, m;
};

inline Evaluated orient3d_eval(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const double ux = b.x() - a.x(), uy = b.y() - a.y(), uz = b.z() - a.z();
  const double vx = c.x() - a.x(), vy = c.y() - a.y(), vz = c.z() - a.z();
  const double wx = d.x() - a.x(), wy = d.y() - a.y(), wz = d.z() - a.z();
  const double m1a = vy * wz, m1b = vz * wy, m2a = vx * wz, m2b = vz * wx, m3a = vx * wy, m3b = vy * wx;
  const double det = ux * (m1a - m1b) - uy * (m2a - m2b) + uz * (m3a - m3b);
  const double perm = std::abs(ux) * (std::abs(m1a) + std::abs(m1b)) + std::abs(uy) * (std::abs(m2a) + std::abs(m2b)) +
                      std::abs(uz) * (std::abs(m3a) + std::abs(m3b));
  const double m = std::max({std::abs(ux), std::abs(uy), std::abs(uz), std::abs(vx), std::abs(vy), std::abs(vz),
                             std::abs(wx), std::abs(wy), std::abs(wz)});
  return {det, perm, m};
}

inline Evaluated insphere_eval(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  // Rows relative to a: b' c' d' e' and their lifts L = |p'|². With D(x,y,z) = det[x;y;z],
  // insphere = L_b D(c',d',e') − L_c D(b',d',e') + L_d D(b',c',e') − L_e D(b',c',d')
  // (minus the 4×4 determinant of the rows (p', |p'|²), expanded along the lift column).
  const double bx = b.x() - a.x(), by = b.y() - a.y(), bz = b.z() - a.z();
  const double cx = c.x() - a.x(), cy = c.y() - a.y(), cz = c.z() - a.z();
  const double dx = d.x() - a.x(), dy = d.y() - a.y(), dz = d.z() - a.z();
  const double ex = e.x() - a.x(), ey = e.y() - a.y(), ez = e.z() - a.z();
  // 2×2 minors of the (x, y) columns for each pair of rows, and their permanents.
  const double bc = bx * cy - cx * by, bd = bx * dy - dx * by, be = bx * ey - ex * by;
  const double cd = cx * dy - dx * cy, ce = cx * ey - ex * cy, de = dx * ey - ex * dy;
  const double pbc = std::abs(bx * cy) + std::abs(cx * by), pbd = std::abs(bx * dy) + std::abs(dx * by);
  const double pbe = std::abs(bx * ey) + std::abs(ex * by), pcd = std::abs(cx * dy) + std::abs(dx * cy);
  const double pce = std::abs(cx * ey) + std::abs(ex * cy), pde = std::abs(dx * ey) + std::abs(ex * dy);
  // 3×3 determinants by expansion along z: D(p,q,r) = pz·qr − qz·pr + rz·pq.
  const double cde = cz * de - dz * ce + ez * cd, bde = bz * de - dz * be + ez * bd;
  const double bce = bz * ce - cz * be + ez * bc, bcd = bz * cd - cz * bd + dz * bc;
  const double pcde = std::abs(cz) * pde + std::abs(dz) * pce + std::abs(ez) * pcd;
  const double pbde = std::abs(bz) * pde + std::abs(dz) * pbe + std::abs(ez) * pbd;
  const double pbce = std::abs(bz) * pce + std::abs(cz) * pbe + std::abs(ez) * pbc;
  const double pbcd = std::abs(bz) * pcd + std::abs(cz) * pbd + std::abs(dz) * pbc;
  const double lb = bx * bx + by * by + bz * bz, lc = cx * cx + cy * cy + cz * cz;
  const double ld = dx * dx + dy * dy + dz * dz, le = ex * ex + ey * ey + ez * ez;
  const double det = lb * cde - lc * bde + ld * bce - le * bcd;
  const double perm = lb * pcde + lc * pbde + ld * pbce + le * pbcd;
  const double m = std::max({std::abs(bx), std::abs(by), std::abs(bz), std::abs(cx), std::abs(cy), std::abs(cz),
                             std::abs(dx), std::abs(dy), std::abs(dz), std::abs(ex), std::abs(ey), std::abs(ez)});
  return {det, perm, m};
}

inline int sign_beyond(double det, double bound) { return det > bound ? 1 : det < -bound ? -1 : 0; }

// Filter stage: the sign when the double evaluation is certain, 0 when it is not.
inline int orient3d_filter(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const Evaluated v = orient3d_eval(a, b, c, d);
  return sign_beyond(v.det, kOrientBound * v.perm);
}
inline int insphere_filter(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  const Evaluated v = insphere_eval(a, b, c, d, e);
  return sign_beyond(v.det, kInsphereBound * v.perm);
}

// A looser bound from m alone (the optimized backend tries it first, with the permanent filter
// and then the exact stage behind it): every product in the permanent is at most m^k, so
// perm ≤ 6 m³ (orient) and perm ≤ 4 · 3m² · 6m³ = 72 m^5 (insphere); the powers of m take ≤ 4
// roundings, covered by the factor 1 + 8ε. The compiler drops the unused permanent when inlined.
inline int orient3d_semistatic(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const Evaluated v = orient3d_eval(a, b, c, d);
  return sign_beyond(v.det, (6.0 * kOrientBound * (1.0 + 8.0 * kEpsilon)) * (v.m * v.m * v.m));
}
inline int insphere_semistatic(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  const Evaluated v = insphere_eval(a, b, c, d, e);
  const double m2 = v.m * v.m;
  return sign_beyond(v.det, (72.0 * kInsphereBound * (1.0 + 8.0 * kEpsilon)) * (m2 * m2 * v.m));
}

inline int orient3d(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const int s = orient3d_filter(a, b, c, d);
  return s != 0 ? s : orient3d_exact(a, b, c, d);
}
inline int insphere(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  const int s = insphere_filter(a, b, c, d, e);
  return s != 0 ? s : insphere_exact(a, b, c, d, e);
}

// Exact signs for points with integer coordinates |x| < 2^20 (so differences < 2^21): the same
// determinants in 64- and 128-bit integer arithmetic, which cannot overflow at that size
// (orient: 6·2^63 < 2^127; insphere: lifts < 3·2^42 times 3×3 minors < 6·2^63, four terms < 2^112).
// The optimized backend uses them when every input coordinate is such an integer times one power
// of two (integer lattices, voxel grids, quantized input) — an exact fast path, not a filter.
using IntPoint = std::array<std::int32_t, 3>;
__extension__ typedef __int128 Int128;  // GCC/Clang's 128-bit integer (__extension__: no -Wpedantic)
inline int orient3d_int(const IntPoint& a, const IntPoint& b, const IntPoint& c, const IntPoint& d) {
  const std::int64_t ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const std::int64_t vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  const std::int64_t wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
  const Int128 det = static_cast<Int128>(ux) * (vy * wz - vz * wy) - static_cast<Int128>(uy) * (vx * wz - vz * wx) +
                     static_cast<Int128>(uz) * (vx * wy - vy * wx);
  return (det > 0) - (det < 0);
}
inline int insphere_int(const IntPoint& a, const IntPoint& b, const IntPoint& c, const IntPoint& d, const IntPoint& e) {
  const std::int64_t bx = b[0] - a[0], by = b[1] - a[1], bz = b[2] - a[2];
  const std::int64_t cx = c[0] - a[0], cy = c[1] - a[1], cz = c[2] - a[2];
  const std::int64_t dx = d[0] - a[0], dy = d[1] - a[1], dz = d[2] - a[2];
  const std::int64_t ex = e[0] - a[0], ey = e[1] - a[1], ez = e[2] - a[2];
  const std::int64_t bc = bx * cy - cx * by, bd = bx * dy - dx * by, be = bx * ey - ex * by;
  const std::int64_t cd = cx * dy - dx * cy, ce = cx * ey - ex * cy, de = dx * ey - ex * dy;
  using I = Int128;
  const I cde = I(cz) * de - I(dz) * ce + I(ez) * cd, bde = I(bz) * de - I(dz) * be + I(ez) * bd;
  const I bce = I(bz) * ce - I(cz) * be + I(ez) * bc, bcd = I(bz) * cd - I(cz) * bd + I(dz) * bc;
  const I lb = bx * bx + by * by + bz * bz, lc = cx * cx + cy * cy + cz * cz;
  const I ld = dx * dx + dy * dy + dz * dz, le = ex * ex + ey * ey + ez * ez;
  const I det = lb * cde - lc * bde + ld * bce - le * bcd;
  return (det > 0) - (det < 0);
}

// The perturbation's decision once the exact insphere sign is known to be 0 (see insphere_sos):
// orient_without(i) is the exact orient3d of the five points without p[i], in their order.
template <class OrientWithout>
int resolve_tie(const std::int64_t rank[5], OrientWithout&& orient_without) {
  int order[5] = {0, 1, 2, 3, 4};
  for (int i = 1; i < 5; ++i)  // insertion sort by decreasing rank
    for (int j = i; j > 0 && rank[order[j]] > rank[order[j - 1]]; --j) std::swap(order[j], order[j - 1]);
  for (int i : order) {
    const int o = orient_without(i);
    if (o != 0) return (i % 2 == 0) ? -o : o;
  }
  return 0;  // all five points coplanar: only reached when p[0..3] is itself flat
}

// The sign of insphere(p[0..4]) under symbolic perturbation (Edelsbrunner & Mücke 1990, "Simulation
// of Simplicity", applied to the lifting map as in Devillers & Teillaud 2011): point p[i]'s lift
// |p|² is raised by δ_i, δ infinitesimal and larger for larger rank[i] (ranks must be distinct).
// When the exact determinant is 0 the answer is the sign of the first non-zero term of
// D(δ) = Σ_i δ_i (−1)^i orient3d(p[j], j ≠ i) taken in decreasing rank (see predicates.cpp for the
// derivation); it is never 0 when p[0..3] is a non-degenerate tet. *was_tie is set when the
// unperturbed determinant was exactly 0.
int insphere_sos(const Vec3d* const p[5], const std::int64_t rank[5], bool* was_tie = nullptr);

}  // namespace softmarch::pred
