// softmarch/reference/delaunay/predicates.cpp — the exact stage of the predicates.
//
// An expansion is a sum of doubles, non-overlapping and sorted by increasing magnitude, whose
// exact sum is the value (Shewchuk 1997, §2). Its sign is the sign of its largest component. The
// determinants below are the same formulas as the filters in predicates.h, evaluated on exact
// coordinate differences (each a two-component expansion from Two-Diff), so no rounding happens.
#include "reference/delaunay/predicates.h"

#include <algorithm>
#include <boost/container/small_vector.hpp>

namespace softmarch::pred {
namespace {

// --- Error-free transformations (Shewchuk §2.5–2.6) -------------------------------------------

// x + y = a + b exactly, x = fl(a + b).
inline void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bv = x - a, av = x - bv;
  y = (a - av) + (b - bv);
}
// Dekker's split: a = hi + lo, each with at most 26 significant bits.
inline void split(double a, double& hi, double& lo) {
  const double c = 134217729.0 * a;  // 2^27 + 1
  hi = c - (c - a);
  lo = a - hi;
}
// x + y = a · b exactly, x = fl(a · b).
inline void two_product(double a, double b, double& x, double& y) {
  x = a * b;
  double ahi, alo, bhi, blo;
  split(a, ahi, alo);
  split(b, bhi, blo);
  const double err = x - ahi * bhi - alo * bhi - ahi * blo;
  y = alo * blo - err;
}

using Expansion = boost::container::small_vector<double, 16>;

// h = e + f (Shewchuk's fast_expansion_sum_zeroelim, Theorem 13): merge by magnitude, then one
// pass of Two-Sum, dropping zero components.
Expansion sum(const Expansion& e, const Expansion& f) {
  if (e.empty()) return f;
  if (f.empty()) return e;
  Expansion g;
  g.resize(e.size() + f.size());
  std::merge(e.begin(), e.end(), f.begin(), f.end(), g.begin(),
             [](double x, double y) { return std::abs(x) < std::abs(y); });
  Expansion h;
  double q = g[0];
  for (std::size_t i = 1; i < g.size(); ++i) {
    double qn, hh;
    two_sum(q, g[i], qn, hh);  // Two-Sum throughout (Fast-Two-Sum's precondition can fail here)
    if (hh != 0) h.push_back(hh);
    q = qn;
  }
  if (q != 0 || h.empty()) h.push_back(q);
  if (h.size() == 1 && h[0] == 0) h.clear();
  return h;
}

Expansion negate(Expansion e) {
  for (double& x : e) x = -x;
  return e;
}

// h = e · b (scale_expansion_zeroelim, Theorem 19).
Expansion scale(const Expansion& e, double b) {
  Expansion h;
  if (e.empty() || b == 0) return h;
  double q, hh;
  two_product(e[0], b, q, hh);
  if (hh != 0) h.push_back(hh);
  for (std::size_t i = 1; i < e.size(); ++i) {
    double p1, p0, s;
    two_product(e[i], b, p1, p0);
    two_sum(q, p0, s, hh);
    if (hh != 0) h.push_back(hh);
    two_sum(p1, s, q, hh);  // Fast-Two-Sum in the paper; Two-Sum is exact without its precondition
    if (hh != 0) h.push_back(hh);
  }
  if (q != 0) h.push_back(q);
  return h;
}

// h = e · f: the sum of e scaled by each component of f.
Expansion product(const Expansion& e, const Expansion& f) {
  Expansion h;
  for (double b : f) h = sum(h, scale(e, b));
  return h;
}

Expansion diff(double a, double b) {  // a − b exactly
  double x, y;
  two_sum(a, -b, x, y);
  Expansion e;
  if (y != 0) e.push_back(y);
  if (x != 0) e.push_back(x);
  return e;
}

int sign(const Expansion& e) { return e.empty() ? 0 : (e.back() > 0 ? 1 : -1); }

// A point relative to an origin, each coordinate exact.
struct Rel {
  Expansion x, y, z;
  Rel(const Vec3d& p, const Vec3d& o) : x(diff(p.x(), o.x())), y(diff(p.y(), o.y())), z(diff(p.z(), o.z())) {}
};

// 2×2 minor of the (x, y) columns: p.x q.y − q.x p.y.
Expansion minor_xy(const Rel& p, const Rel& q) { return sum(product(p.x, q.y), negate(product(q.x, p.y))); }
Expansion minor_yz(const Rel& p, const Rel& q) { return sum(product(p.y, q.z), negate(product(q.y, p.z))); }
Expansion minor_zx(const Rel& p, const Rel& q) { return sum(product(p.z, q.x), negate(product(q.z, p.x))); }

// det[p; q; r] expanded along z: p.z·(q,r) − q.z·(p,r) + r.z·(p,q), (·,·) the xy minors.
Expansion det3(const Rel& p, const Rel& q, const Rel& r, const Expansion& qr, const Expansion& pr, const Expansion& pq) {
  return sum(sum(product(p.z, qr), negate(product(q.z, pr))), product(r.z, pq));
}

Expansion lift(const Rel& p) { return sum(sum(product(p.x, p.x), product(p.y, p.y)), product(p.z, p.z)); }

}  // namespace

int orient3d_exact(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const Rel u(b, a), v(c, a), w(d, a);
  return sign(det3(u, v, w, minor_xy(v, w), minor_xy(u, w), minor_xy(u, v)));
}

int insphere_exact(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  const Rel pb(b, a), pc(c, a), pd(d, a), pe(e, a);
  const Expansion bc = minor_xy(pb, pc), bd = minor_xy(pb, pd), be = minor_xy(pb, pe);
  const Expansion cd = minor_xy(pc, pd), ce = minor_xy(pc, pe), de = minor_xy(pd, pe);
  const Expansion cde = det3(pc, pd, pe, de, ce, cd), bde = det3(pb, pd, pe, de, be, bd);
  const Expansion bce = det3(pb, pc, pe, ce, be, bc), bcd = det3(pb, pc, pd, cd, bd, bc);
  // insphere = L_b·cde − L_c·bde + L_d·bce − L_e·bcd (predicates.h).
  const Expansion s = sum(sum(product(lift(pb), cde), negate(product(lift(pc), bde))),
                          sum(product(lift(pd), bce), negate(product(lift(pe), bcd))));
  return sign(s);
}

bool collinear(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Rel u(b, a), v(c, a);
  return sign(minor_xy(u, v)) == 0 && sign(minor_yz(u, v)) == 0 && sign(minor_zx(u, v)) == 0;
}

// Symbolic perturbation. Write the insphere determinant in its homogeneous 5×5 form,
//   D5 = det[ p_i  |p_i|²  1 ]_{i=0..4}   (columns x, y, z, w, 1),
// which equals det(M) for the 4×4 matrix M of rows (p_i − p_0, |p_i − p_0|²) — D5 is invariant
// under translation, and with p_0 at the origin its first row is (0,0,0,0,1). predicates.h's
// insphere is −det(M) = −D5. Raising w_i by δ_i and expanding along the w column,
//   D5(δ) = D5 + Σ_i δ_i (−1)^(i+3) det[ p_j 1 ]_{j≠i} = D5 + Σ_i δ_i (−1)^i orient3d(p_j, j≠i),
// because det[ q_k 1 ]_{k=0..3} = −orient3d(q_0..q_3) (subtract row 0, expand along the ones).
// With δ of decreasing rank infinitely far apart, the sign of the perturbed insphere at D5 = 0 is
// −(−1)^i · orient3d(p_j, j≠i) for the highest-ranked i whose orient3d is non-zero. For i = 4
// (the query) that orient3d is the tet's own orientation, so the loop ends there at the latest.
int insphere_sos(const Vec3d* const p[5], const std::int64_t rank[5], bool* was_tie) {
  const int s = insphere(*p[0], *p[1], *p[2], *p[3], *p[4]);
  if (was_tie) *was_tie = (s == 0);
  if (s != 0) return s;
  return resolve_tie(rank, [&](int i) {
    const Vec3d* q[4];
    int k = 0;
    for (int j = 0; j < 5; ++j)
      if (j != i) q[k++] = p[j];
    return orient3d(*q[0], *q[1], *q[2], *q[3]);
  });
}

}  // namespace softmarch::pred
