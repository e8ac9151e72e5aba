// The reference's body contacts with a per-body box hierarchy (body_contact.h).
//
// What the rule asks of a search (reference/xpbd/body_contact.cpp), for a pair (A, B) whose boxes
// are given, each step in A's boundary-vertex order:
//   1. the candidates: A's boundary vertices inside the two boxes' overlap, at the pair's start;
//   2. a candidate p is inside B when some tet of B whose box, taken at the pair's start, holds p
//      (closed) has positive volume and p on the inner side of its four faces, at the positions now
//      (the reference's filter, chunks and grid only skip tets whose box cannot hold p);
//   3. its triangle: the lowest-indexed of B's boundary triangles at the least |p − q|², q the
//      closest point (the reference's linear scan takes the first strictly nearer, and prunes
//      only triangles whose lower bound, from their box at the pair's start less how far B's
//      vertices have moved since, is beyond the best so far by more than rounding: beyond());
//   4. the push and its friction, by the reference's own routines (BodyContacts::contact, push).
//
// Here each body keeps a hierarchy of boxes over its tets and one over its triangles (kFan
// children a node; leaves in Morton order of their first centroids), each taken at some earlier
// positions x_built, and for each a shift t (the body's translation since: the midpoint of the
// moves' range per axis) and a bound s on how far (per axis) any vertex is from x_built + t:
// measured at the body's first pair after the sweeps moved it, and after any pair that pushed it.
// Every box shifted by t and grown by s holds the box its contents have at the pair's start, so:
//   - step 2: a tet is tested only if its grown leaf box and every grown box above it hold p; it
//     then counts only if its box at the pair's start (from the pair's starting positions, kept
//     aside before the pair's first push) holds p, as the rule says;
//   - step 3: a node's lower bound, from its grown box, is at most that of any triangle below it;
//     nodes are visited nearest first and pruned by the rule's beyond() (a near-tie may hold a
//     lower index); a triangle gets the rule's bound from its box at the pair's start.
// The same candidates, the same inside tests and the same triangle give the same bits; the test
// XpbdBodyContact.FastSearchPushesTheSameBits checks it against the reference routine.
// Edge contacts (the rule's, after the vertices): the same tests on the same edges in the same
// order, skipping only edges that cannot cross B: edge_candidates lists the edges of A's triangle
// leaves that lie near one of B's leaves (both trees' boxes grown by their s, by how far the
// pushes have moved each side since, and by a reach that lets later pushes move them before the
// list is taken again). An edge's crossings with B's triangles come from the triangle hierarchy
// (its nodes' boxes grown by s and the pushes' bound, tested 8 at a time in float, rounded
// outward, then the rule's own segment_may_cross and segment_crossing at a leaf), and are sorted
// before use, so the order the tree visits them in does not matter. The tet hierarchy is rebuilt
// (x_built the positions now, s = 0) when its s passes a quarter of the mean tet's extent; the
// triangle hierarchy is refit so at a body's first edge contacts of each pass. A body with a
// non-finite position (where a box bound could be NaN and hold nothing) is searched by the
// reference's routine itself.
#include "optimized/cpu/body_contact.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "optimized/cpu/simd.h"

#if SOFTMARCH_SIMD_AVX2
#include <immintrin.h>
#endif

namespace softmarch::opt {

namespace {

constexpr std::size_t kFan = 8;
constexpr double kRebuildFraction = 0.25;  // of the mean tet's largest extent at the start
// The edge candidates' reach, a fraction of rebuild_at: how far later pushes may move either body
// before the list is taken again (resolve; 1/4 and 1/50 were measured too: docs/xpbd.md).
constexpr double kReachFraction = 0.0625;

struct Node {  // no initializers: the search's stacks are left uninitialized
  int level, index;
  double lb;  // the lower bound it was pushed with (the triangle search)
};

bool holds(const Aabb& b, const Vec3d& p) {  // Aabb::contains without slack
  return p.x() >= b.lo.x() && p.y() >= b.lo.y() && p.z() >= b.lo.z() && p.x() <= b.hi.x() && p.y() <= b.hi.y() &&
         p.z() <= b.hi.z();
}

// The rule's lower bound on the distance from p to anything in box b grown by s on every side,
// given that b's contents moved by at most `moved` since it was taken (s = 0: the rule's own).
double lower_bound(const Aabb& b, const Vec3d& p, double moved, double s = 0) {
  const Vec3d lo = b.lo.array() - s, hi = b.hi.array() + s;
  return std::max(0.0, (p - p.cwiseMax(lo).cwiseMin(hi)).norm() - moved);
}

template <std::size_t K>
void build(std::vector<int>& item, std::vector<std::vector<Aabb>>& level, const std::vector<std::array<int, K>>& items,
           const std::vector<Vec3d>& x0) {
  std::vector<Vec3d> centroids(items.size(), Vec3d::Zero());
  for (std::size_t k = 0; k < items.size(); ++k)
    for (int v : items[k]) centroids[k] += x0[static_cast<std::size_t>(v)] / static_cast<double>(K);
  const std::vector<std::size_t> order = ref::morton_order(centroids);
  item.assign(order.begin(), order.end());
  level.clear();
  std::size_t n = items.size();
  level.emplace_back(n);
  while (n > kFan) {
    n = (n + kFan - 1) / kFan;
    level.emplace_back(n);
  }
}

// With AVX2 a box's three lo and three hi bounds are taken as one vector each (load3: the fourth
// lane 0, never stored): the same minima and maxima, of
// finite positions (measure() hands a body with a non-finite one to the reference first).
#if SOFTMARCH_SIMD_AVX2
[[gnu::always_inline]] inline __m256d load3(const double* p) {  // p[0..3), 0
  return _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p)), _mm_load_sd(p + 2), 1);
}
[[gnu::always_inline]] inline void store_box(Aabb& box, __m256d lo, __m256d hi) {
  static_assert(sizeof(Aabb) == 6 * sizeof(double), "an Aabb is lo x, y, z then hi x, y, z");
  double* d = &box.lo[0];
  _mm256_storeu_pd(d, lo);  // lo, and a lane over hi.x, written next
  _mm_storeu_pd(d + 3, _mm256_castpd256_pd128(hi));
  _mm_store_sd(d + 5, _mm256_extractf128_pd(hi, 1));
}
#endif

template <std::size_t K>
void refit(const std::vector<int>& item, std::vector<std::vector<Aabb>>& level, const std::vector<std::array<int, K>>& items,
           const Vec3d* x) {
  std::vector<Aabb>& leaves = level[0];
#if SOFTMARCH_SIMD_AVX2
  static_assert(sizeof(Vec3d) == 3 * sizeof(double), "a Vec3d is x, y, z");
  for (std::size_t s = 0; s < leaves.size(); ++s) {
    const auto& it = items[static_cast<std::size_t>(item[s])];
    __m256d lo = load3(x[it[0]].data()), hi = lo;
    for (std::size_t c = 1; c < K; ++c) {
      const __m256d v = load3(x[it[c]].data());
      lo = _mm256_min_pd(lo, v);
      hi = _mm256_max_pd(hi, v);
    }
    store_box(leaves[s], lo, hi);
  }
  for (std::size_t l = 1; l < level.size(); ++l) {
    const std::vector<Aabb>& below = level[l - 1];
    for (std::size_t j = 0; j < level[l].size(); ++j) {
      const std::size_t first = j * kFan, end = std::min(below.size(), (j + 1) * kFan);
      __m256d lo = load3(&below[first].lo[0]), hi = load3(&below[first].hi[0]);
      for (std::size_t c = first + 1; c < end; ++c) {
        lo = _mm256_min_pd(lo, load3(&below[c].lo[0]));
        hi = _mm256_max_pd(hi, load3(&below[c].hi[0]));
      }
      store_box(level[l][j], lo, hi);
    }
  }
#else
  for (std::size_t s = 0; s < leaves.size(); ++s) {
    Aabb box;
    for (int v : items[static_cast<std::size_t>(item[s])]) box.extend(x[v]);
    leaves[s] = box;
  }
  for (std::size_t l = 1; l < level.size(); ++l) {
    const std::vector<Aabb>& below = level[l - 1];
    for (std::size_t j = 0; j < level[l].size(); ++j) {
      Aabb box;
      for (std::size_t c = j * kFan; c < std::min(below.size(), (j + 1) * kFan); ++c) box = Aabb::merge(box, below[c]);
      level[l][j] = box;
    }
  }
#endif
}

// The float copy of a tree's boxes (Tree::cull), lo rounded down and hi up, so that a float box
// holds every point its double box holds; beyond float's range, ±infinity (a cast there would be
// undefined) or the largest float on the safe side.
constexpr double kFloatMax = std::numeric_limits<float>::max();
float to_float(double v) {  // round to nearest, saturating to ±infinity
  const float inf = std::numeric_limits<float>::infinity();
  return v > kFloatMax ? inf : v < -kFloatMax ? -inf : static_cast<float>(v);
}
// down / up: v rounded to the float at or below / at or above it, without branches on the data:
// the contact frame's coordinates are rarely floats, so a branch here went either way at random
// (make_cull took 16% of the body-contact benchmark's samples with one, 4% before the frame). The
// next float of a finite f toward −infinity is u − 1 above 0, u + 1 below and −denorm_min at ±0
// (u its bits); toward +infinity the mirror. A v beyond float's range gives the largest float on
// the safe side.
float down(double v) {
  if (v > kFloatMax) return std::numeric_limits<float>::max();
  const float f = to_float(v);
  const auto u = std::bit_cast<std::uint32_t>(f);
  const std::uint32_t s = u >> 31, zero = (u & 0x7fffffffu) == 0;
  const std::uint32_t next = zero ? 0x80000001u : u - 1 + 2 * s;
  return std::bit_cast<float>(static_cast<double>(f) > v ? next : u);  // f finite: v ≥ −kFloatMax here
}
float up(double v) {
  if (v < -kFloatMax) return -std::numeric_limits<float>::max();
  const float f = to_float(v);
  const auto u = std::bit_cast<std::uint32_t>(f);
  const std::uint32_t s = u >> 31, zero = (u & 0x7fffffffu) == 0;
  const std::uint32_t next = zero ? 0x00000001u : u + 1 - 2 * s;
  return std::bit_cast<float>(static_cast<double>(f) < v ? next : u);
}

// Box b grown by g on every side, in float, rounded outward, as lanes.
void outward(const Aabb& b, double g, simd::F8 (&lo)[3], simd::F8 (&hi)[3]) {
  for (int d = 0; d < 3; ++d) {
    lo[d] = simd::F8(down(b.lo[d] - g));
    hi[d] = simd::F8(up(b.hi[d] + g));
  }
}

}  // namespace

namespace detail {

bool float_interval_of_sum(double lo, double hi, double o, float* flo, float* fhi) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(o)) return false;
  const double m = 1e-6 * (1 + std::abs(lo) + std::abs(hi) + std::abs(o));
  const double l = lo - o - m, h = hi - o + m;
  const float inf = std::numeric_limits<float>::infinity(), fmax = std::numeric_limits<float>::max();
  *flo = l < -kFloatMax ? -inf : l > kFloatMax ? fmax : static_cast<float>(l);
  *fhi = h > kFloatMax ? inf : h < -kFloatMax ? -fmax : static_cast<float>(h);
  return true;
}

void cull_group_scalar(const Aabb* boxes, std::size_t n, float* g) {
  const float inf = std::numeric_limits<float>::infinity();
  for (std::size_t j = 0; j < kFan; ++j)
    for (std::size_t d = 0; d < 3; ++d) {
      const bool real = j < n;
      g[d * kFan + j] = real ? down(boxes[j].lo[static_cast<int>(d)]) : inf;
      g[(d + 3) * kFan + j] = real ? up(boxes[j].hi[static_cast<int>(d)]) : -inf;
    }
}

// The same with AVX-512's conversions rounded toward −∞ / +∞ (IEEE's directed rounding: the float
// at or below / at or above, what down / up compute), 8 boxes a bound. down and up take ±infinity
// as ±DBL_MAX (down(+inf) is the largest float, up(−inf) its negative), so the lanes are first
// clamped to ±DBL_MAX; x86's min and max return their second operand where either is NaN, which
// keeps a NaN a NaN, as down and up do. The test XpbdBodyContact.CullBoundsOfBothWaysAgree checks the bits.
#if SOFTMARCH_SIMD_AVX2 && defined(__GNUC__) && !defined(__clang__)
bool cull_group_avx512_available() { return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl"); }
[[gnu::target("arch=x86-64-v4")]] void cull_group_avx512(const Aabb* boxes, std::size_t n, float* g) {
  static_assert(sizeof(Aabb) == 6 * sizeof(double), "an Aabb is lo x, y, z then hi x, y, z");
  const auto real = static_cast<__mmask8>(n >= kFan ? 0xffu : (1u << n) - 1u);
  const double* base = &boxes[0].lo[0];
  const __m512i stride = _mm512_setr_epi64(0, 6, 12, 18, 24, 30, 36, 42);
  const __m512d big = _mm512_set1_pd(std::numeric_limits<double>::max()), nbig = _mm512_set1_pd(-std::numeric_limits<double>::max());
  const float inf = std::numeric_limits<float>::infinity();
  for (int d = 0; d < 6; ++d) {
    __m512d v = _mm512_mask_i64gather_pd(_mm512_setzero_pd(), real, _mm512_add_epi64(stride, _mm512_set1_epi64(d)), base, 8);
    // (The masked forms, every lane set: the unmasked ones start from _mm512_undefined_*, which
    // GCC 12 warns is uninitialized.)
    v = _mm512_mask_max_pd(nbig, 0xff, nbig, _mm512_mask_min_pd(big, 0xff, big, v));
    const __m256 pad = _mm256_set1_ps(d < 3 ? inf : -inf);
    const __m256 f = d < 3 ? _mm512_mask_cvt_roundpd_ps(pad, real, v, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC)
                           : _mm512_mask_cvt_roundpd_ps(pad, real, v, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC);
    _mm256_storeu_ps(g + static_cast<std::size_t>(d) * kFan, f);
  }
}
#else
bool cull_group_avx512_available() { return false; }
void cull_group_avx512(const Aabb* boxes, std::size_t n, float* g) { cull_group_scalar(boxes, n, g); }
#endif

}  // namespace detail

namespace {

void make_cull(const std::vector<std::vector<Aabb>>& level, std::vector<float>& cull, std::vector<std::size_t>& cull_group) {
  static const bool avx512 = detail::cull_group_avx512_available();
  cull_group.assign(level.size(), 0);
  std::size_t groups = 0;
  for (std::size_t l = 0; l < level.size(); ++l) {
    cull_group[l] = groups;
    groups += (level[l].size() + kFan - 1) / kFan;
  }
  cull.resize(groups * 6 * kFan);
  for (std::size_t l = 0; l < level.size(); ++l)
    for (std::size_t j = 0; j < level[l].size(); j += kFan) {
      float* g = &cull[(cull_group[l] + j / kFan) * 6 * kFan];
      const std::size_t n = std::min(kFan, level[l].size() - j);
      if (avx512) detail::cull_group_avx512(&level[l][j], n, g);
      else detail::cull_group_scalar(&level[l][j], n, g);
    }
}

// Visits the leaves of a tree's float boxes (cull, cull_group, its level count) that meet the box
// [lo, hi] (lanes: x, y, z), each node's children 8 at a time, depth first; leaf(slot) returns
// true to stop (and then so does this). With stop > 0 it visits the nodes of level `stop` instead
// (node j of level 1 holds the leaves kFan j .. kFan j + kFan − 1).
template <class Leaf>
bool visit_cull(const std::vector<float>& cull, const std::vector<std::size_t>& cull_group, std::size_t levels,
                const simd::F8 (&lo)[3], const simd::F8 (&hi)[3], Leaf&& leaf, int stop = 0) {
  struct Group {  // the children kFan·g .. kFan·g + kFan − 1 of level l + 1, which are nodes of level l
    int level, group;
    const float* c;  // their float boxes
  };
  std::array<Group, 16 * kFan> stack;  // at most kFan a level: 16 levels is 8^16 items
  std::size_t sp = 0;
  auto boxes_of = [&](int level, std::size_t group) {
    return &cull[(cull_group[static_cast<std::size_t>(level)] + group) * 6 * kFan];
  };
  stack[sp++] = {static_cast<int>(levels) - 1, 0, boxes_of(static_cast<int>(levels) - 1, 0)};
  while (sp > 0) {
    const Group g = stack[--sp];
    const std::size_t at = static_cast<std::size_t>(g.group) * kFan;
    const float* c = g.c;
    const simd::M8 m = (simd::F8::load(c) <= hi[0]) && (simd::F8::load(c + kFan) <= hi[1]) &&
                       (simd::F8::load(c + 2 * kFan) <= hi[2]) && (simd::F8::load(c + 3 * kFan) >= lo[0]) &&
                       (simd::F8::load(c + 4 * kFan) >= lo[1]) && (simd::F8::load(c + 5 * kFan) >= lo[2]);
    for (int bits = simd::bits(m); bits != 0; bits &= bits - 1) {
      const std::size_t j = at + static_cast<std::size_t>(__builtin_ctz(static_cast<unsigned>(bits)));
      if (g.level > stop) {
        // The children's boxes are fetched while the groups pushed after them are tested: the
        // traversal waited on these loads (perf: the compares on them and the pop).
        const float* cj = boxes_of(g.level - 1, j);
        __builtin_prefetch(cj);
        __builtin_prefetch(cj + 16);
        __builtin_prefetch(cj + 32);
        stack[sp++] = {g.level - 1, static_cast<int>(j), cj};
      } else if (leaf(j)) {
        return true;
      }
    }
  }
  return false;
}

}  // namespace

ContactSearch::ContactSearch(const ref::BodyContacts& rule, const std::vector<Vec3d>& x0) : rule_(rule) {
  bodies_.resize(static_cast<std::size_t>(rule.bodies()));
  for (int b = 0; b < rule.bodies(); ++b) {
    Body& B = bodies_[static_cast<std::size_t>(b)];
    build(B.tets.item, B.tets.level, rule.tets(b), x0);
    build(B.tris.item, B.tris.level, rule.surface(b), x0);
    double sum = 0;
    for (const auto& t : rule.tets(b)) {
      Aabb box;
      for (int v : t) box.extend(x0[static_cast<std::size_t>(v)]);
      sum += box.extent().maxCoeff();
    }
    B.rebuild_at = rule.tets(b).empty() ? 0.0 : kRebuildFraction * sum / static_cast<double>(rule.tets(b).size());
    B.tets.x_built.assign(static_cast<std::size_t>(rule.vertex_end(b) - rule.vertex_begin(b)), Vec3d::Zero());
    B.tris.x_built = B.tets.x_built;
    B.start.resize(B.tets.x_built.size());
    const auto& edges = rule.boundary_edges(b);  // the surface's edges, (u < v) ascending
    for (const auto& f : rule.surface(b)) {
      std::array<int, 3> te{};
      for (std::size_t k = 0; k < 3; ++k) {
        const int u = f[k], v = f[(k + 1) % 3];
        const std::array<int, 2> key{std::min(u, v), std::max(u, v)};
        te[k] = static_cast<int>(std::lower_bound(edges.begin(), edges.end(), key) - edges.begin());
      }
      B.tri_edges.push_back(te);
    }
    B.edge_mark.assign(edges.size(), 0);
  }
}

long ContactSearch::rebuilds() const {
  long n = 0;
  for (const Body& B : bodies_) n += B.rebuilds;
  return n;
}

void ContactSearch::rebuild(int b, const Vec3d* x) {
  Body& B = bodies_[static_cast<std::size_t>(b)];
  refit(B.tets.item, B.tets.level, rule_.tets(b), x);
  make_cull(B.tets.level, B.tets.cull, B.tets.cull_group);
  std::copy(x + rule_.vertex_begin(b), x + rule_.vertex_end(b), B.tets.x_built.begin());
  B.tets.slack = 0;
  B.tets.shift = Vec3d::Zero();
  refit_tris(b, x);
  B.built = true;
  ++B.rebuilds;
}

void ContactSearch::refit_tris(int b, const Vec3d* x) {
  Body& B = bodies_[static_cast<std::size_t>(b)];
  refit(B.tris.item, B.tris.level, rule_.surface(b), x);
  make_cull(B.tris.level, B.tris.cull, B.tris.cull_group);
  std::copy(x + rule_.vertex_begin(b), x + rule_.vertex_end(b), B.tris.x_built.begin());
  B.tris.slack = 1e-12 * (1 + B.big);  // the rounding alone (B.big: measured at these positions)
  B.tris.shift = Vec3d::Zero();
  B.tris_stale = false;
}

// For each tree, the moves since its x_built, Δ = x − x_built per vertex: shift = the midpoint of
// their range on each axis (the body's translation, which the boxes follow), s = the largest half
// range over the axes, rounded up: relative 1e-9 for the differences' rounding, and 1e-12 of the
// largest coordinate for that of lo − s, hi + s and the shifted queries (float64 rounds at 1.1e-16
// of it), so that a shifted and grown box is never short. (The float tests widen s again for
// float's rounding.) The tet tree is rebuilt when its s passes rebuild_at; the triangle tree, which
// is cheaper (4.5 µs for the coarse bunny), is also refit at the body's first edge contacts after
// invalidate(), once a pass, and its s is then only what the pass's pushes add (resolve).
// Measured in the pile of 100 bunnies: with s = max |Δ| alone the boxes were grown by 1.6 cm on
// average (half a quarter of a tet's extent), and the edge contacts' tests took 60k crossing
// searches a frame for 506 edges that cross. (Refitting instead whenever s passes 1/64, 1/16 or
// 1/4 of rebuild_at: 26.3–26.6 ms a frame against 25.9–26.1 ms once a pass.)
void ContactSearch::measure(int b, const Vec3d* x) {
  Body& B = bodies_[static_cast<std::size_t>(b)];
  const int v0 = rule_.vertex_begin(b);
  Vec3d lo = Vec3d::Constant(kInf), hi = Vec3d::Constant(-kInf);
  Vec3d lo2 = lo, hi2 = hi;
  double big = 0;
  bool finite = true;
  std::size_t k = 0;
#if SOFTMARCH_SIMD_AVX2
  // 4 vertices (12 doubles, 3 lanes of 4) at a time: lane j of vector q holds coordinate
  // (4q + j) mod 3. Minima and maxima are exact, so any grouping gives the same values (a tie of
  // +0 and −0 may keep the other zero's sign: shift and slack only bound the search's boxes, which
  // find the same contacts for any bound that holds). A NaN makes `finite` false, and then nothing
  // else is used.
  {
    const std::size_t n = B.tets.x_built.size();
    const double* now = x[v0].data();
    const double* a = B.tets.x_built.data()->data();
    const double* c = B.tris.x_built.data()->data();
    __m256d mn[3], mx[3], mn2[3], mx2[3], bigv = _mm256_setzero_pd();
    for (int q = 0; q < 3; ++q) {
      mn[q] = mn2[q] = _mm256_set1_pd(kInf);
      mx[q] = mx2[q] = _mm256_set1_pd(-kInf);
    }
    const __m256d sign = _mm256_set1_pd(-0.0), dmax = _mm256_set1_pd(std::numeric_limits<double>::max());
    __m256d ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    for (; k + 4 <= n; k += 4) {
      for (int q = 0; q < 3; ++q) {
        const std::size_t at = 3 * k + 4 * static_cast<std::size_t>(q);
        const __m256d v = _mm256_loadu_pd(now + at), va = _mm256_loadu_pd(a + at), vc = _mm256_loadu_pd(c + at);
        const __m256d av = _mm256_andnot_pd(sign, v);
        ok = _mm256_and_pd(ok, _mm256_cmp_pd(av, dmax, _CMP_LE_OQ));
        const __m256d d = _mm256_sub_pd(v, va), d2 = _mm256_sub_pd(v, vc);
        mn[q] = _mm256_min_pd(d, mn[q]);
        mx[q] = _mm256_max_pd(d, mx[q]);
        mn2[q] = _mm256_min_pd(d2, mn2[q]);
        mx2[q] = _mm256_max_pd(d2, mx2[q]);
        bigv = _mm256_max_pd(bigv, _mm256_max_pd(av, _mm256_max_pd(_mm256_andnot_pd(sign, va), _mm256_andnot_pd(sign, vc))));
      }
    }
    finite = _mm256_movemask_pd(ok) == 0xf;
    alignas(32) double l[3][4], h[3][4], l2[3][4], h2[3][4], bg[4];
    for (int q = 0; q < 3; ++q) {
      _mm256_store_pd(l[q], mn[q]);
      _mm256_store_pd(h[q], mx[q]);
      _mm256_store_pd(l2[q], mn2[q]);
      _mm256_store_pd(h2[q], mx2[q]);
    }
    _mm256_store_pd(bg, bigv);
    for (int q = 0; q < 3; ++q)
      for (int j = 0; j < 4; ++j) {
        const int axis = (4 * q + j) % 3;
        lo[axis] = std::min(lo[axis], l[q][j]);
        hi[axis] = std::max(hi[axis], h[q][j]);
        lo2[axis] = std::min(lo2[axis], l2[q][j]);
        hi2[axis] = std::max(hi2[axis], h2[q][j]);
      }
    for (double v : bg) big = std::max(big, v);
  }
#endif
  for (; k < B.tets.x_built.size(); ++k) {
    const Vec3d& now = x[v0 + static_cast<int>(k)];
    finite = finite && all_finite(now);
    const Vec3d delta = now - B.tets.x_built[k], delta2 = now - B.tris.x_built[k];
    lo = lo.cwiseMin(delta);
    hi = hi.cwiseMax(delta);
    lo2 = lo2.cwiseMin(delta2);
    hi2 = hi2.cwiseMax(delta2);
    big = std::max({big, now.cwiseAbs().maxCoeff(), B.tets.x_built[k].cwiseAbs().maxCoeff(),
                    B.tris.x_built[k].cwiseAbs().maxCoeff()});
  }
  B.slack_current = true;
  if (!finite) {  // resolve hands the pair to the reference's routine
    B.tets.slack = B.tris.slack = kInf;
    return;
  }
  B.big = big;
  auto spread = [&](Tree& T, const Vec3d& l, const Vec3d& h) {
    double d = 0;
    if (!T.x_built.empty()) {
      T.shift = 0.5 * (l + h);
      d = (0.5 * (h - l)).maxCoeff();
    }
    T.slack = d * (1 + 1e-9) + 1e-12 * (1 + big);
    return d;
  };
  const double d = spread(B.tets, lo, hi);
  spread(B.tris, lo2, hi2);
  if (!B.built || !(d <= B.rebuild_at)) rebuild(b, x);
  B.tets.slack = std::max(B.tets.slack, 1e-12 * (1 + big));  // after a rebuild: the rounding alone
  B.tris.slack = std::max(B.tris.slack, 1e-12 * (1 + big));
}

Vec3d ContactSearch::at_start(const Body& B, int b, int v, const Vec3d* x) const {
  return B.moved_in_pair ? B.start[static_cast<std::size_t>(v - rule_.vertex_begin(b))] : x[v];
}

bool ContactSearch::inside(int b, const Vec3d& p, const Vec3d* x) const {
  const Body& B = bodies_[static_cast<std::size_t>(b)];
  const Tree& T = B.tets;
  const auto& tets = rule_.tets(b);
  // The float test of a box grown by s: lo ≤ p + s and hi ≥ p − s in float, with s rounded up and
  // widened by 1e-6 of the largest coordinate, several float roundings of p, p ± s (2⁻²⁴ each).
  const float sf = up(T.slack + 1e-6 * (1 + B.big));
  const Vec3d ps = p - T.shift;  // the boxes follow the body's translation
  const float px = to_float(ps.x()), py = to_float(ps.y()), pz = to_float(ps.z());
  const simd::F8 hi[3] = {simd::F8(px + sf), simd::F8(py + sf), simd::F8(pz + sf)};
  const simd::F8 lo[3] = {simd::F8(px - sf), simd::F8(py - sf), simd::F8(pz - sf)};
  return visit_cull(T.cull, T.cull_group, T.level.size(), lo, hi, [&](std::size_t j) {
    const auto& t = tets[static_cast<std::size_t>(T.item[j])];
    Aabb box;  // the tet's box at the pair's start: the rule's test
    for (int v : t) box.extend(at_start(B, b, v, x));
    return holds(box, p) && ref::BodyContacts::in_tet(p, t, x);
  });
}

std::size_t ContactSearch::nearest(int b, const Vec3d& p, const Vec3d* x, double moved, Vec3d* beta) const {
  const Body& B = bodies_[static_cast<std::size_t>(b)];
  const Tree& T = B.tris;
  const auto& surface = rule_.surface(b);
  const double s = T.slack;
  double best = kInf;
  std::size_t best_t = 0;
  *beta = Vec3d::Zero();
  const double slack = ref::BodyContacts::prune_slack(p);
  const Vec3d ps = p - T.shift;  // the nodes' boxes follow the body's translation (the leaves: exact)
  std::array<Node, 16 * kFan> stack;
  std::size_t sp = 0;
  // Pushes nodes [first, end) of `level` that may hold the nearest, the nearest last (taken first).
  auto push_nodes = [&](int level, std::size_t first, std::size_t end) {
    std::array<Node, kFan> kids;
    std::size_t n = 0;
    for (std::size_t c = first; c < end; ++c) {
      const double lb = lower_bound(T.level[static_cast<std::size_t>(level)][c], ps, moved, s);
      if (ref::BodyContacts::beyond(lb, best, slack)) continue;
      std::size_t at = n++;
      for (; at > 0 && kids[at - 1].lb < lb; --at) kids[at] = kids[at - 1];  // descending lb
      kids[at] = {level, static_cast<int>(c), lb};
    }
    for (std::size_t i = 0; i < n; ++i) stack[sp++] = kids[i];
  };
  const int top = static_cast<int>(T.level.size()) - 1;
  push_nodes(top, 0, T.level.back().size());
  while (sp > 0) {
    const Node n = stack[--sp];
    if (ref::BodyContacts::beyond(n.lb, best, slack)) continue;  // near-ties are visited: a lower index may win
    const auto j = static_cast<std::size_t>(n.index);
    if (n.level == 0) {
      const auto k = static_cast<std::size_t>(T.item[j]);
      const auto& f = surface[k];
      Aabb box;  // the triangle's box at the pair's start, and the rule's bound from it
      for (int v : f) box.extend(at_start(B, b, v, x));
      if (ref::BodyContacts::beyond(lower_bound(box, p, moved), best, slack)) continue;
      Vec3d bt;
      const double d2 = ref::BodyContacts::distance2(p, f, x, &bt);
      if (d2 < best || (d2 == best && k < best_t)) {
        best = d2;
        best_t = k;
        *beta = bt;
      }
      continue;
    }
    const std::size_t below = T.level[static_cast<std::size_t>(n.level - 1)].size();
    push_nodes(n.level - 1, j * kFan, std::min(below, (j + 1) * kFan));
  }
  return best_t;
}

void ContactSearch::crossings(int b, const Vec3d& p, const Vec3d& q, const Vec3d* x, double moved,
                              std::vector<double>& ts) const {
  const Body& B = bodies_[static_cast<std::size_t>(b)];
  const Tree& T = B.tris;
  const auto& surface = rule_.surface(b);
  // A node's box, taken at x_built, grown by s, how far its triangles' vertices can have moved
  // since (the slack to the pair's start, the pushes' bound after it), holds their boxes now: a
  // node whose grown box misses the segment's box holds no triangle whose box meets it, which
  // segment_crossing asks first. The nodes are tested in float, as inside() tests the tets' (their
  // boxes rounded outward; the segment's box grown by s and widened by 1e-6 of the largest
  // coordinate, rounded outward); a leaf then by the rule's own segment_may_cross.
  const double s = T.slack + moved;
  const double widen = 1e-6 * (1 + std::max({B.big, p.cwiseAbs().maxCoeff(), q.cwiseAbs().maxCoeff()}));
  const Vec3d ps = p - T.shift, qs = q - T.shift;  // the boxes follow the body's translation
  const Vec3d lo = ps.cwiseMin(qs), hi = ps.cwiseMax(qs);
  const simd::F8 h[3] = {simd::F8(up(hi.x() + s + widen)), simd::F8(up(hi.y() + s + widen)), simd::F8(up(hi.z() + s + widen))};
  const simd::F8 l[3] = {simd::F8(down(lo.x() - s - widen)), simd::F8(down(lo.y() - s - widen)),
                         simd::F8(down(lo.z() - s - widen))};
  // A leaf is then tested as segment_may_cross tests it (the segment against the leaf's box grown
  // by s and its margin, slab by slab), with the divisions by the segment's direction taken once
  // as reciprocals: that test only skips a leaf whose triangle the segment cannot cross (the
  // margin, 1e-9 of the box's coordinates, is about 10⁷ times the reciprocal's added rounding), so
  // the crossings found by segment_crossing are the same.
  const Vec3d dir = qs - ps;
  const Vec3d inv(dir.x() != 0 ? 1 / dir.x() : 0, dir.y() != 0 ? 1 / dir.y() : 0, dir.z() != 0 ? 1 / dir.z() : 0);
  auto may_cross = [&](const Aabb& box) {
    double t0 = 0, t1 = 1;  // the part of the segment inside the slabs so far
    for (int d = 0; d < 3; ++d) {
      const double margin = s + 1e-9 * (1 + std::max(std::abs(box.lo[d]), std::abs(box.hi[d])));
      const double blo = box.lo[d] - margin, bhi = box.hi[d] + margin;
      if (dir[d] == 0) {
        if (ps[d] < blo || ps[d] > bhi) return false;
        continue;
      }
      double ta = (blo - ps[d]) * inv[d], tb = (bhi - ps[d]) * inv[d];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return false;
    }
    return true;
  };
  visit_cull(T.cull, T.cull_group, T.level.size(), l, h, [&](std::size_t j) {
    double t;
    if (may_cross(T.level[0][j]) && ref::BodyContacts::segment_crossing(p, q, surface[static_cast<std::size_t>(T.item[j])], x, &t))
      ts.push_back(t);
    return false;
  });
}

void ContactSearch::edge_candidates(int a, int b, const Aabb& region, double grow_a, double grow_b, int from,
                                    std::vector<int>& out) {
  Body& A = bodies_[static_cast<std::size_t>(a)];
  const Body& B = bodies_[static_cast<std::size_t>(b)];
  const Tree &TA = A.tris, &TB = B.tris;
  out.clear();
  if (TA.level.empty() || TB.level.empty() || TA.level[0].empty() || TB.level[0].empty()) return;
  if (++A.mark == 0) {  // the marks wrapped: clear them
    std::fill(A.edge_mark.begin(), A.edge_mark.end(), 0u);
    A.mark = 1;
  }
  // Now an edge's box lies in its triangle's box at A's x_built grown by grow_a, and a triangle of
  // B in its box at B's x_built grown by grow_b, so an edge that meets a triangle has a leaf of A
  // and a leaf of B that are within grow_a + grow_b of each other. The float tests below use the
  // boxes rounded outward and grow them by 1e-6 of the largest coordinate more (float rounds at
  // 6e-8 of it).
  const double widen = 1e-6 * (1 + std::max({A.big, B.big, region.lo.cwiseAbs().maxCoeff(), region.hi.cwiseAbs().maxCoeff()}));
  const double both = grow_a + grow_b + 2 * widen;
  const float bothf = up(both);
  // Both trees' boxes follow their body's translation: in A's frame (its boxes as taken) the
  // region is shifted by −A.shift and B's boxes by B.shift − A.shift (in float, rounded to nearest:
  // 6e-8 of it, which widen covers).
  const Vec3d ab = TB.shift - TA.shift;
  const float abf[3] = {to_float(ab.x()), to_float(ab.y()), to_float(ab.z())};
  Aabb region_a = region;
  region_a.lo -= TA.shift;
  region_a.hi -= TA.shift;
  simd::F8 rlo[3], rhi[3];  // the region grown by grow_a: A's leaves (and nodes) must meet it
  outward(region_a, grow_a + widen, rlo, rhi);
  // One group of A's leaves (the kFan children of node g of level 1, or the whole level when it is
  // the top): B's leaves near the group's box, each tested against the group's leaves 8 at a time.
  auto group = [&](std::size_t g, const Aabb& box) {
    const float* c = &TA.cull[(TA.cull_group[0] + g) * 6 * kFan];
    const simd::F8 alo[3] = {simd::F8::load(c), simd::F8::load(c + kFan), simd::F8::load(c + 2 * kFan)};
    const simd::F8 ahi[3] = {simd::F8::load(c + 3 * kFan), simd::F8::load(c + 4 * kFan), simd::F8::load(c + 5 * kFan)};
    const int in_region = simd::bits((alo[0] <= rhi[0]) && (alo[1] <= rhi[1]) && (alo[2] <= rhi[2]) &&
                                     (ahi[0] >= rlo[0]) && (ahi[1] >= rlo[1]) && (ahi[2] >= rlo[2]));
    if (in_region == 0) return;
    int hit = 0;
    simd::F8 qlo[3], qhi[3];  // the group's box in B's frame
    Aabb in_b = box;
    in_b.lo -= ab;
    in_b.hi -= ab;
    outward(in_b, both, qlo, qhi);
    visit_cull(TB.cull, TB.cull_group, TB.level.size(), qlo, qhi, [&](std::size_t j) {
      // B's leaf j in float (rounded outward) grown by `both` in float: each sum rounds by at most
      // half an ulp of its result, which `widen` covers
      const float* l = &TB.cull[(TB.cull_group[0] + j / kFan) * 6 * kFan + j % kFan];
      const simd::F8 blo[3] = {simd::F8(l[0] + abf[0] - bothf), simd::F8(l[kFan] + abf[1] - bothf),
                               simd::F8(l[2 * kFan] + abf[2] - bothf)};
      const simd::F8 bhi[3] = {simd::F8(l[3 * kFan] + abf[0] + bothf), simd::F8(l[4 * kFan] + abf[1] + bothf),
                               simd::F8(l[5 * kFan] + abf[2] + bothf)};
      hit |= simd::bits((alo[0] <= bhi[0]) && (alo[1] <= bhi[1]) && (alo[2] <= bhi[2]) && (ahi[0] >= blo[0]) &&
                        (ahi[1] >= blo[1]) && (ahi[2] >= blo[2]));
      return (hit & in_region) == in_region;  // every leaf of the group that can count has a near leaf
    });
    for (int bits = hit & in_region; bits != 0; bits &= bits - 1) {
      const std::size_t slot = g * kFan + static_cast<std::size_t>(__builtin_ctz(static_cast<unsigned>(bits)));
      for (int e : A.tri_edges[static_cast<std::size_t>(TA.item[slot])])
        if (e >= from && A.edge_mark[static_cast<std::size_t>(e)] != A.mark) {
          A.edge_mark[static_cast<std::size_t>(e)] = A.mark;
          out.push_back(e);
        }
    }
  };
  if (TA.level.size() == 1) {  // at most kFan leaves: one group
    Aabb box;
    for (const Aabb& l : TA.level[0]) box = Aabb::merge(box, l);
    group(0, box);
  } else {
    visit_cull(
        TA.cull, TA.cull_group, TA.level.size(), rlo, rhi,
        [&](std::size_t g) {
          group(g, TA.level[1][g]);
          return false;
        },
        1);
  }
  std::sort(out.begin(), out.end());
}

int ContactSearch::resolve(int a, int b, const Aabb& box_a, const Aabb& box_b, Vec3d* x, const double* inv_mass,
                           char* touched, const Vec3d* x_prev, ref::BodyContacts::HeldList* held, bool last,
                           ref::BodyContacts::Part part) {
  using Part = ref::BodyContacts::Part;
  const auto [mu_s, mu_d] = rule_.friction(a, b);
  const bool with_friction = x_prev != nullptr && (mu_s > 0 || mu_d > 0);
  ref::BodyContacts::HeldList alone;
  if (held == nullptr) held = &alone;
  int pushed = 0;
  // The rule's end of the pass: friction for the held contacts (they may exist with no search).
  auto finish = [&] {
    pushed += ref::BodyContacts::finish_pass(*held, with_friction, mu_s, mu_d, last, x, x_prev, inv_mass, part);
    if (pushed > 0) {  // moved by the pushes: measured again (the triangle tree is not refit)
      bodies_[static_cast<std::size_t>(a)].slack_current = false;
      bodies_[static_cast<std::size_t>(b)].slack_current = false;
    }
    return pushed;
  };
  const Aabb region = Aabb::intersect(box_a, box_b);
  if (rule_.tets(b).empty() || rule_.surface(b).empty() || region.empty()) return finish();
  Body& B = bodies_[static_cast<std::size_t>(b)];
  double moved = 0;  // the most any vertex of B has moved since the pair's start (the rule's bound)
  // B measured at the pair's start, before its first push (a push follows a measure); false when
  // B holds a non-finite position, which the reference's own search then takes (by_reference).
  auto measured = [&] {
    if (!B.slack_current) measure(b, x);
    return B.tets.slack != kInf;
  };
  auto by_reference = [&] {
    const int done = pushed + rule_.resolve(a, b, box_a, box_b, x, inv_mass, touched, x_prev, held, last, part);
    B.moved_in_pair = false;
    bodies_[static_cast<std::size_t>(a)].slack_current = false;
    bodies_[static_cast<std::size_t>(b)].slack_current = false;
    return done;
  };
  double moved_a = 0;  // the most any vertex of A has moved (per axis) since A was last measured
  auto push = [&](const ref::BodyContacts::Found& found) {
    if (!B.moved_in_pair) {  // keep the pair's starting positions before anything moves
      std::copy(x + rule_.vertex_begin(b), x + rule_.vertex_end(b), B.start.begin());
      B.moved_in_pair = true;
    }
    const Vec3d own = x[found.p], own2 = found.p2 >= 0 ? x[found.p2] : Vec3d::Zero();
    double step = 0;
    if (ref::BodyContacts::push(found, with_friction, mu_s, x, x_prev, inv_mass, touched, &step, held)) ++pushed;
    else step = 0;
    moved += step * (1 + 1e-12) + 1e-15;  // as the rule rounds it up
    // A's side, measured: only the contact's own vertices move in A (the push and its friction)
    double da = (x[found.p] - own).cwiseAbs().maxCoeff();
    if (found.p2 >= 0) da = std::max(da, (x[found.p2] - own2).cwiseAbs().maxCoeff());
    moved_a += da * (1 + 1e-9) + 1e-15;
  };
  static const std::vector<int> kNoVertices;
  for (int i : part == Part::Edges ? kNoVertices : rule_.boundary_vertices(a)) {
    // A vertex of A moves only by its own push, so it is where it was at the pair's start.
    if (!region.contains(x[i])) continue;
    if (!measured()) return by_reference();
    const Vec3d p = x[i];
    if (!inside(b, p, x)) continue;
    Vec3d beta;
    const std::size_t t = nearest(b, p, x, moved, &beta);
    ref::BodyContacts::Found found;
    if (ref::BodyContacts::contact(i, rule_.surface(b)[t], beta, x, &found)) push(found);
  }
  // The rule's edge contacts, after the vertices (ref::BodyContacts, each_inside): the same edges,
  // the same crossings (sorted, so the tree's order does not matter), the same points and pushes.
  // Only the candidates are visited (edge_candidates: the edges with a leaf near one of B's; the
  // others have no crossing, which the rule skips), taken with the moves so far and `reach` more
  // on each side, and taken again from the next edge on once a push has moved either side past it.
  // A body with a non-finite position has every edge a candidate.
  if (part != Part::Vertices && !rule_.boundary_edges(a).empty()) {
    if (!measured()) return by_reference();  // before any push (a push follows a measure)
    Body& A = bodies_[static_cast<std::size_t>(a)];
    if (!A.slack_current) {
      measure(a, x);
      moved_a = 0;
    }
    // The triangle trees refit at the positions now, once a pass (after invalidate()); their s then
    // bounds the moves from here on, which moved_a and moved (counted from earlier) overstate.
    if (A.tris_stale && A.tets.slack != kInf) refit_tris(a, x);
    if (B.tris_stale) refit_tris(b, x);
    const auto& edges = rule_.boundary_edges(a);
    const bool all = A.tets.slack == kInf;
    const double reach_a = kReachFraction * A.rebuild_at, reach_b = kReachFraction * B.rebuild_at;
    double limit_a = 0, limit_b = 0;
    std::vector<int>& cand = A.candidates;
    std::size_t next = 0;
    int from = 0;
    auto collect = [&] {
      if (from > 0) retaken_.fetch_add(1, std::memory_order_relaxed);
      limit_a = moved_a + reach_a;
      limit_b = moved + reach_b;
      next = 0;
      if (all) {
        cand.resize(edges.size() - static_cast<std::size_t>(from));
        for (std::size_t k = 0; k < cand.size(); ++k) cand[k] = from + static_cast<int>(k);
        limit_a = limit_b = kInf;
      } else {
        edge_candidates(a, b, region, A.tris.slack + limit_a, B.tris.slack + limit_b, from, cand);
      }
    };
    collect();
    std::vector<double> ts;
    while (next < cand.size()) {
      if (moved_a > limit_a || moved > limit_b) {
        collect();
        continue;
      }
      const int k = cand[next++];
      from = k + 1;
      const auto& e = edges[static_cast<std::size_t>(k)];
      const bool at_vertex_contact = ref::BodyContacts::near_vertex_contact(held, e[0], e[1]);
      const Vec3d &p = x[e[0]], &q = x[e[1]];
      Aabb eb;
      eb.extend(p);
      eb.extend(q);
      if (Aabb::intersect(eb, region).empty()) continue;
      ts.clear();
      crossings(b, p, q, x, moved, ts);
      if (ts.size() < 2) continue;
      if ((region.contains(p) && inside(b, p, x)) || (region.contains(q) && inside(b, q, x))) continue;
      for (double sigma : ref::BodyContacts::edge_candidates(ts)) {
        const Vec3d m = (1 - sigma) * p + sigma * q;
        if (!region.contains(m) || !inside(b, m, x)) continue;
        Vec3d beta;
        const std::size_t t = nearest(b, m, x, moved, &beta);
        ref::BodyContacts::Found found;
        if (ref::BodyContacts::edge_contact(e[0], e[1], sigma, rule_.surface(b)[t], beta, x, &found) &&
            !rule_.left_to_vertex_contact(at_vertex_contact, found))
          push(found);
        break;  // one contact point an edge
      }
    }
  }
  B.moved_in_pair = false;
  return finish();
}

}  // namespace softmarch::opt
