// softmarch/optimized/cpu/sdf_interp.h — the SDF program's instructions and their interpreter,
// one source for the CPU (F = simd::F8, eight lanes) and the GPU (F = float, one CUDA thread per
// point), in the manner of pbrt-v4's PBRT_CPU_GPU. Formulas as reference/sdf/primitives.cpp.
#pragma once

#include "core/sdf_node.h"

#if defined(__CUDACC__)
#define SM_HD __host__ __device__
#else
#define SM_HD
#endif

namespace softmarch::opt {

struct Instr {
  int op;            // SdfKind for primitives/operators, or kTransform / kScale / kCopy
  int dst, a, b;     // register indices: distances (dst, a, b) or points (for transforms)
  int point;         // point register the instruction reads
  float p[16];       // parameters
};
inline constexpr int kTransform = 100, kScale = 101, kCopy = 102;

template <class F>
struct Pt {
  F x, y, z;
};

// Scalar lane operations (the vector ones are in simd.h, found by argument-dependent lookup).
SM_HD inline float vmin(float a, float b) { return a < b ? a : b; }
SM_HD inline float vmax(float a, float b) { return a > b ? a : b; }
SM_HD inline float vabs(float a) { return a < 0 ? -a : a; }
SM_HD inline float vsqrt(float a) { return sqrtf(a); }
SM_HD inline float vselect(bool m, float a, float b) { return m ? a : b; }
SM_HD inline bool vor(bool a, bool b) { return a || b; }
template <class F>
SM_HD inline F vclamp(F x, F lo, F hi) { return vmin(vmax(x, lo), hi); }
SM_HD inline float vfloor(float a) { return floorf(a); }
template <class F>
SM_HD inline F vlength(F x, F y) { return vsqrt(x * x + y * y); }
// sin(x) from +, −, × and floor only, so the SIMD lanes, the scalar fallback and the GPU give the
// same bits: k = floor(x/π + 1/2), r = x − kπ (π in two parts, Cody–Waite) in [−π/2, π/2],
// sin x = (−1)^k sin r, and sin r by its Taylor polynomial to r¹³ (error < 6e-10 on the interval,
// below float rounding).
template <class F>
SM_HD inline F vsin(F x) {
  const F k = vfloor(x * F(0.318309886183790672f) + F(0.5f));
  const F r = (x - k * F(3.140625f)) - k * F(9.67653589793e-4f);
  const F half = k * F(0.5f);
  const F parity = k - F(2.0f) * vfloor(half);  // 0 or 1
  const F sign = F(1.0f) - F(2.0f) * parity;
  const F r2 = r * r;
  const F p = F(1.0f) + r2 * (F(-1.0f / 6) + r2 * (F(1.0f / 120) + r2 * (F(-1.0f / 5040) + r2 * (F(1.0f / 362880) +
              r2 * (F(-1.0f / 39916800) + r2 * F(1.0f / 6227020800.0f))))));
  return sign * (r * p);
}
template <class F>
SM_HD inline F vlength(F x, F y, F z) { return vsqrt(x * x + y * y + z * z); }

// Runs `n` instructions over the point registers P (P[0] holds the query) and distance registers D.
template <class F, class M>
SM_HD void interpret(const Instr* code, int n, Pt<F>* P, F* D) {
  const F zero(0.0f), one(1.0f);
  for (int ii = 0; ii < n; ++ii) {
    const Instr& in = code[ii];
    const Pt<F>& p = P[(in.point)];
    F& d = D[(in.op == kTransform || in.dst < 0) ? 0 : in.dst];  // transforms write P, not D
    switch (in.op) {
      case kTransform: {
        const Pt<F>& s = P[(in.a)];
        const F x = s.x - F(in.p[9]), y = s.y - F(in.p[10]), z = s.z - F(in.p[11]);
        const F is(in.p[12]);
        P[in.dst] = Pt<F>{(F(in.p[0]) * x + F(in.p[1]) * y + F(in.p[2]) * z) * is,
                                               (F(in.p[3]) * x + F(in.p[4]) * y + F(in.p[5]) * z) * is,
                                               (F(in.p[6]) * x + F(in.p[7]) * y + F(in.p[8]) * z) * is};
        break;
      }
      case kScale: d = D[(in.a)] * F(in.p[0]); break;
      case kCopy: d = D[(in.a)]; break;
      case static_cast<int>(SdfKind::Sphere): d = vlength(p.x, p.y, p.z) - F(in.p[0]); break;
      case static_cast<int>(SdfKind::Box):
      case static_cast<int>(SdfKind::RoundBox): {
        const F r(in.p[3]);
        const F qx = vabs(p.x) - F(in.p[0]) + r, qy = vabs(p.y) - F(in.p[1]) + r,
                 qz = vabs(p.z) - F(in.p[2]) + r;
        d = vlength(vmax(qx, zero), vmax(qy, zero), vmax(qz, zero)) +
            vmin(vmax(qx, vmax(qy, qz)), zero) - r;
        break;
      }
      case static_cast<int>(SdfKind::Plane):
        d = F(in.p[0]) * p.x + F(in.p[1]) * p.y + F(in.p[2]) * p.z - F(in.p[3]);
        break;
      case static_cast<int>(SdfKind::Torus):
        d = vlength(vlength(p.x, p.z) - F(in.p[0]), p.y) - F(in.p[1]);
        break;
      case static_cast<int>(SdfKind::Capsule): {
        const F pax = p.x - F(in.p[0]), pay = p.y - F(in.p[1]), paz = p.z - F(in.p[2]);
        const F bax(in.p[3]), bay(in.p[4]), baz(in.p[5]);
        const F h = vclamp((pax * bax + pay * bay + paz * baz) * F(in.p[6]), zero, one);
        d = vlength(pax - h * bax, pay - h * bay, paz - h * baz) - F(in.p[7]);
        break;
      }
      case static_cast<int>(SdfKind::CappedCylinder): {
        const F dx = vlength(p.x, p.z) - F(in.p[0]), dy = vabs(p.y) - F(in.p[1]);
        d = vmin(vmax(dx, dy), zero) + vlength(vmax(dx, zero), vmax(dy, zero));
        break;
      }
      case static_cast<int>(SdfKind::CappedCone): {
        const F h(in.p[0]), r1(in.p[1]), r2(in.p[2]);
        const F qx = vlength(p.x, p.z), qy = p.y;
        const F k2x = r2 - r1, k2y = h + h;
        const F cax = qx - vmin(qx, vselect(qy < zero, r1, r2)), cay = vabs(qy) - h;
        const F t = vclamp(((r2 - qx) * k2x + (h - qy) * k2y) * F(in.p[3]), zero, one);
        const F cbx = qx - r2 + k2x * t, cby = qy - h + k2y * t;
        const F s = vselect(cbx < zero && cay < zero, F(-1.0f), one);
        d = s * vsqrt(vmin(cax * cax + cay * cay, cbx * cbx + cby * cby));
        break;
      }
      case static_cast<int>(SdfKind::Ellipsoid): {
        const F k0 = vlength(p.x * F(in.p[0]), p.y * F(in.p[1]), p.z * F(in.p[2]));
        d = (k0 - one) * F(in.p[6]);  // scaled sphere, as reference/sdf/primitives.cpp
        break;
      }
      case static_cast<int>(SdfKind::Octahedron): {
        const F s(in.p[0]);
        const F ax = vabs(p.x), ay = vabs(p.y), az = vabs(p.z);
        const F m = ax + ay + az - s;
        const F three(3.0f);
        const M cx = three * ax < m, cy = three * ay < m, cz = three * az < m;
        // q = p.xyz if cx, else p.yzx if cy, else p.zxy if cz (first match wins)
        const F qx = vselect(cx, ax, vselect(cy, ay, az));
        const F qy = vselect(cx, ay, vselect(cy, az, ax));
        const F qz = vselect(cx, az, vselect(cy, ax, ay));
        const F k = vclamp(F(0.5f) * (qz - qy + s), zero, s);
        const F corner = vlength(qx, qy - s + k, qz - k);
        const F face = m * F(0.57735026918962576f);
        const M any = vor(cx, vor(cy, cz));
        d = vselect(any, corner, face);
        break;
      }
      case static_cast<int>(SdfKind::Union): d = vmin(D[in.a], D[in.b]); break;
      case static_cast<int>(SdfKind::Intersection): d = vmax(D[in.a], D[in.b]); break;
      case static_cast<int>(SdfKind::Subtraction): d = vmax(D[in.a], -D[in.b]); break;
      case static_cast<int>(SdfKind::Mask): d = vmax(D[in.a], D[in.b]); break;
      case static_cast<int>(SdfKind::SmoothUnion):
      case static_cast<int>(SdfKind::SmoothSubtraction):
      case static_cast<int>(SdfKind::SmoothIntersection): {
        const float sa = in.op == static_cast<int>(SdfKind::SmoothUnion) ? 1.0f : -1.0f;
        const float sb = in.op == static_cast<int>(SdfKind::SmoothIntersection) ? -1.0f : 1.0f;
        const F a = F(sa) * D[in.a], b = F(sb) * D[in.b], k(in.p[0]);
        const F h = vclamp(F(0.5f) + F(0.5f) * (b - a) / k, zero, one);
        d = F(sa) * (b + h * (a - b) - k * h * (one - h));
        break;
      }
      case static_cast<int>(SdfKind::Round): d = D[in.a] - F(in.p[0]); break;
      case static_cast<int>(SdfKind::Onion): d = vabs(D[in.a]) - F(in.p[0]); break;
      case static_cast<int>(SdfKind::Displace): {
        const F w(in.p[1]);
        d = D[in.a] + F(in.p[0]) * (vsin(w * p.x) * vsin(w * p.y) * vsin(w * p.z));
        break;
      }
      case static_cast<int>(SdfKind::Clip):
        d = vmax(D[in.a], F(in.p[0]) * p.x + F(in.p[1]) * p.y + F(in.p[2]) * p.z - F(in.p[3]));
        break;
      default: break;
    }
  }
}

}  // namespace softmarch::opt
