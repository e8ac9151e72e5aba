// Soft body against soft body, the rule both XPBD solvers use (body_contact.h).
//
// A boundary vertex p of body A is inside body B when it lies in one of B's tets (barycentric
// coordinates all ≥ 0 in a tet of positive volume; inverted tets do not count). It then leaves B
// through B's nearest boundary triangle (a, b, c): q = β_a a + β_b b + β_c c is the closest point
// of the triangle (Ericson, Real-Time Collision Detection, §5.1.5) and n the triangle's outward
// unit normal. The contact is the constraint C = n · (p − q) ≥ 0 with n and β held fixed, of
// compliance 0, projected as every XPBD constraint is: ∇_p C = n, ∇_k C = −β_k n, so
//   Δλ = −C / (w_p + β_a² w_a + β_b² w_b + β_c² w_c),  p += w_p Δλ n,  x_k −= w_k β_k Δλ n.
// Momentum is conserved (Σ m Δx = Δλ n (1 − Σ β_k) = 0). A vertex whose nearest triangle faces away
// (C ≥ 0) is left alone.
//
// Friction, at the position level, the ground's rule (reference/xpbd/xpbd.cpp) on the relative
// motion: over the substep, p's motion against the triangle's point,
// Δ = (p − p_prev) − Σ β_k (x_k − x_k,prev), has the tangential part Δ_t = Δ − (Δ·n) n. Each
// contact (vertex p of A against body B, a Held) keeps over the substep's passes its accumulated
// depth d (the sum of −C over its pushes: its normal multiplier times W) and F, the correction its
// static friction has made to the relative motion. Static, at each push and, for a contact an
// earlier pass of the substep pushed, at each later pass that does not find it inside: F' = F − Δ_t
// kept inside the cone μ_s d, the relative motion changed by F' − F. Kinetic, after the substep's
// last pass: a contact still slipping by s = |Δ_t| has its friction lowered from |F| toward μ_d d
// by at most s. A change c of the relative motion is made with the push's weights: p += w_p c / W,
// x_k −= w_k β_k c / W, W = w_p + Σ β_k² w_k (momentum conserved). The pair's coefficients are the
// means of the two bodies' (μ_s and μ_d each); with both 0 there is no friction. Before (one pass
// a substep, Macklin et al. 2014 §6.1: Δ_t removed when |Δ_t| < μ_s times that pass's push, else
// shortened by μ_d times it) a block on a pinned slab below the static angle slid as with μ_d
// alone at any iteration count; now it holds from 4 (test XpbdBodies.BlockOnASlabSticksFromFour-
// Iterations).
//
// Edge contacts (physics.edge_contacts, on by default). Two bodies can pass through each other
// with no vertex inside either: a boundary edge (u, v) of A crossing a ridge of B (two bars
// crossed, test XpbdBodies.CrossedEdgesDoNotPassThrough), or the slab's top edges poking into a
// bunny's coarse faces between its contact vertices (1.1 mm deep in BunnyDroppedOnASlabRestsOnIt
// before). Such an edge meets B's boundary at the parameters t_1 ≤ … ≤ t_k (segment against
// triangle, Möller & Trumbore 1997); the stretch between two consecutive crossings lies in B or
// outside it, and the rule takes the midpoints of the stretches widest first, the first one m =
// (1 − σ) x_u + σ x_v that lies inside B (the vertex rule's test). m leaves B as a vertex would,
// through B's nearest triangle to m, with the edge's two ends as its own side: ∇_u C = (1 − σ) n,
// ∇_v C = σ n, so Δλ = −C/((1 − σ)² w_u + σ² w_v + Σ β_k² w_k) and the push, friction and
// momentum are the vertex contact's with p's weight split between u and v (a vertex contact is
// σ = 0 on the edge (p, p): the same arithmetic, the same bits as before edge contacts). One
// contact an edge; an edge with an end inside B is the vertex rule's, and an edge with an end that
// is a vertex contact of the pair in this substep is left to that contact unless its point m lies
// deeper than deep_edge_ = 2 |g| h², twice what a resting contact falls back in in one substep:
// where a face of A lies on a face of B, B's edges under it pass through A's face by what the
// vertex contacts leave, and made contacts too they took a share of the normal load from the
// vertex contacts, whose cones then let a block on a pinned slab at tan θ 0.4 slide 0.44 m in 1 s
// at 40 substeps × 16 (leaving out the edges at the triangle's corners' vertex contacts too kept
// the bunny on the slab 1.1 mm deep); left out however deep, an edge at a vertex contact went
// 12.7 mm through a ridge in the benchmark's pile of 100 bunnies (1.34 mm with deep_edge_; test
// XpbdBodyContact.EdgeAtAVertexContactIsPushedWhenDeep).
// A solver's pass runs every pair's vertex contacts first, then, the bodies' boxes taken again,
// every pair's edge contacts (each ending with its own part of finish_pass): run pair by pair,
// vertices then edges, the slab's edges found the block still inside it before the block's
// vertices were pushed out, and took load and friction that were the vertices' (the block slid
// 0.39822 m at tan θ 0.7, 10 × 4, below Coulomb's 0.40049).
//
// Where it sits in the loop: after each Gauss–Seidel sweep (after the sweep's collisions), over
// the ordered pairs (A, B) of bodies whose boxes overlap or that hold contacts from an earlier pass
// of the substep, A then B in body order; the positions the velocities are taken from include it,
// so an approach is stopped (restitution 0 along n).
#include "reference/xpbd/body_contact.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace softmarch::ref {

namespace {

constexpr std::size_t kChunk = 8;  // tets per chunk of the tet filter

double volume6(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  return (b - a).cross(c - a).dot(d - a);
}

}  // namespace

Vec3d closest_barycentric(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

std::vector<std::size_t> morton_order(const std::vector<Vec3d>& points) {
  Aabb box;
  for (const Vec3d& c : points) box.extend(c);
  const Vec3d ext = box.extent();
  auto spread = [](std::uint64_t v) {  // the 10 bits of v at every third position
    v &= 0x3ff;
    v = (v | (v << 16)) & 0x30000ffull;
    v = (v | (v << 8)) & 0x300f00full;
    v = (v | (v << 4)) & 0x30c30c3ull;
    v = (v | (v << 2)) & 0x9249249ull;
    return v;
  };
  std::vector<std::pair<std::uint64_t, std::size_t>> code(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    std::uint64_t m = 0;
    for (int d = 0; d < 3; ++d) {
      const double t = ext[d] > 0 ? std::clamp((points[k][d] - box.lo[d]) / ext[d], 0.0, 1.0) : 0.0;
      m |= spread(static_cast<std::uint64_t>(t * 1023)) << d;
    }
    code[k] = {m, k};
  }
  std::sort(code.begin(), code.end());
  std::vector<std::size_t> order(points.size());
  for (std::size_t k = 0; k < code.size(); ++k) order[k] = code[k].second;
  return order;
}

double BodyContacts::prune_slack(const Vec3d& p) { return 1e-12 * (1 + p.cwiseAbs().maxCoeff()); }

bool BodyContacts::beyond(double lb, double best_d2, double slack) { return lb > std::sqrt(best_d2) + slack; }

bool BodyContacts::in_tet(const Vec3d& p, const std::array<int, 4>& t, const Vec3d* x) {
  const Vec3d &x0 = x[t[0]], &x1 = x[t[1]], &x2 = x[t[2]], &x3 = x[t[3]];
  const double V = volume6(x0, x1, x2, x3);
  if (!(V > 0)) return false;
  return volume6(p, x1, x2, x3) >= 0 && volume6(x0, p, x2, x3) >= 0 && volume6(x0, x1, p, x3) >= 0 &&
         volume6(x0, x1, x2, p) >= 0;
}

double BodyContacts::distance2(const Vec3d& p, const std::array<int, 3>& f, const Vec3d* x, Vec3d* beta) {
  *beta = closest_barycentric(p, x[f[0]], x[f[1]], x[f[2]]);
  const Vec3d q = (*beta)[0] * x[f[0]] + (*beta)[1] * x[f[1]] + (*beta)[2] * x[f[2]];
  return (p - q).squaredNorm();
}

namespace {

// The contact of point p through triangle f at beta (contact() and edge_contact() say whose p):
// its triangle, beta, outward unit normal and C = n·(p − q); false when the triangle is degenerate
// or p is not behind it.
bool through(const Vec3d& p, const std::array<int, 3>& f, const Vec3d& beta, const Vec3d* x, BodyContacts::Found* out) {
  const Vec3d nrm = (x[f[1]] - x[f[0]]).cross(x[f[2]] - x[f[0]]);
  const double len = nrm.norm();
  if (!(len > 0)) return false;
  const Vec3d n = nrm / len;
  const Vec3d q = beta[0] * x[f[0]] + beta[1] * x[f[1]] + beta[2] * x[f[2]];
  const double C = n.dot(p - q);
  if (!(C < 0)) return false;
  out->tri = f;
  out->beta = beta;
  out->n = n;
  out->C = C;
  return true;
}

}  // namespace

bool BodyContacts::contact(int i, const std::array<int, 3>& f, const Vec3d& beta, const Vec3d* x, Found* out) {
  if (!through(x[i], f, beta, x, out)) return false;
  out->p = i;
  out->p2 = -1;
  out->sigma = 0;
  return true;
}

bool BodyContacts::segment_crossing(const Vec3d& p, const Vec3d& q, const std::array<int, 3>& f, const Vec3d* x,
                                    double* t) {
  const Vec3d &a = x[f[0]], &b = x[f[1]], &c = x[f[2]];
  for (int d = 0; d < 3; ++d) {  // the boxes first: a crossing lies in both
    const double lo = std::min({a[d], b[d], c[d]}), hi = std::max({a[d], b[d], c[d]});
    if (std::max(p[d], q[d]) < lo || std::min(p[d], q[d]) > hi) return false;
  }
  const Vec3d e1 = b - a, e2 = c - a, dir = q - p, s = dir.cross(e2);
  const double det = e1.dot(s);
  if (!(det != 0)) return false;  // parallel to the triangle's plane (or NaN): no single crossing
  const Vec3d o = p - a;
  const double u = o.dot(s) / det;
  if (!(u >= 0 && u <= 1)) return false;
  const Vec3d r = o.cross(e1);
  const double v = dir.dot(r) / det;
  if (!(v >= 0 && u + v <= 1)) return false;
  *t = e2.dot(r) / det;
  return *t >= 0 && *t <= 1;
}

bool BodyContacts::segment_may_cross(const Vec3d& p, const Vec3d& q, const Aabb& box, double grow) {
  for (int d = 0; d < 3; ++d) {  // the segment's box first (the cheap test)
    const double margin = grow + 1e-9 * (1 + std::max(std::abs(box.lo[d]), std::abs(box.hi[d])));
    if (std::max(p[d], q[d]) < box.lo[d] - margin || std::min(p[d], q[d]) > box.hi[d] + margin) return false;
  }
  double t0 = 0, t1 = 1;  // the part of the segment inside the slabs so far
  for (int d = 0; d < 3; ++d) {
    const double margin = grow + 1e-9 * (1 + std::max(std::abs(box.lo[d]), std::abs(box.hi[d])));
    const double lo = box.lo[d] - margin, hi = box.hi[d] + margin, dir = q[d] - p[d];
    if (dir == 0) {
      if (p[d] < lo || p[d] > hi) return false;
      continue;
    }
    double a = (lo - p[d]) / dir, b = (hi - p[d]) / dir;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

bool BodyContacts::edge_contact(int u, int v, double sigma, const std::array<int, 3>& f, const Vec3d& beta, const Vec3d* x,
                                Found* out) {
  if (!through((1 - sigma) * x[u] + sigma * x[v], f, beta, x, out)) return false;
  out->p = u;
  out->p2 = v;
  out->sigma = sigma;
  return true;
}

bool BodyContacts::vertex_held(const HeldList* held, int p) {
  if (held == nullptr) return false;
  const auto it = std::lower_bound(held->begin(), held->end(), std::pair{p, -1},
                                   [](const Held& h, const std::pair<int, int>& k) { return std::pair{h.p, h.p2} < k; });
  return it != held->end() && it->p == p && it->p2 < 0;
}

bool BodyContacts::near_vertex_contact(const HeldList* held, int u, int v) {
  return vertex_held(held, u) || vertex_held(held, v);
}

std::vector<double> BodyContacts::edge_candidates(std::vector<double> ts) {
  std::sort(ts.begin(), ts.end());
  std::vector<std::pair<double, std::size_t>> gaps;  // (−gap, j): widest first, then the lower j
  for (std::size_t j = 0; j + 1 < ts.size(); ++j)
    if (ts[j + 1] > ts[j]) gaps.emplace_back(-(ts[j + 1] - ts[j]), j);
  std::sort(gaps.begin(), gaps.end());
  std::vector<double> out;
  for (const auto& [g, j] : gaps) out.push_back(0.5 * (ts[j] + ts[j + 1]));
  return out;
}

BodyContacts::BodyContacts(const SoftBodyWorld& world) {
  const double h = world.physics.dt / world.physics.substeps;
  deep_edge_ = 2 * world.physics.gravity.norm() * h * h;
  const std::vector<SoftBodyRange> ranges = body_ranges(world);
  auto body_of = [&](int i) {
    for (std::size_t b = 0; b < ranges.size(); ++b)
      if (i >= ranges[b].vertex_begin && i < ranges[b].vertex_end) return static_cast<int>(b);
    return -1;
  };
  for (const Attachment& a : world.attachments) {
    const int p = body_of(a.particle), q = body_of(a.corner[0]);
    tied_.push_back({std::min(p, q), std::max(p, q)});
  }
  std::sort(tied_.begin(), tied_.end());
  tied_.erase(std::unique(tied_.begin(), tied_.end()), tied_.end());
  for (const SoftBodyRange& r : ranges) {
    Mesh m;
    m.vertex_begin = r.vertex_begin;
    m.vertex_end = r.vertex_end;
    m.surface = r.surface;
    m.static_friction = r.static_friction;
    m.dynamic_friction = r.dynamic_friction;
    for (const auto& t : r.surface) m.boundary_vertices.insert(m.boundary_vertices.end(), t.begin(), t.end());
    std::sort(m.boundary_vertices.begin(), m.boundary_vertices.end());
    m.boundary_vertices.erase(std::unique(m.boundary_vertices.begin(), m.boundary_vertices.end()), m.boundary_vertices.end());
    for (const auto& t : r.surface)
      for (int k = 0; k < 3; ++k) {
        const int u = t[static_cast<std::size_t>(k)], v = t[static_cast<std::size_t>((k + 1) % 3)];
        m.boundary_edges.push_back({std::min(u, v), std::max(u, v)});
      }
    std::sort(m.boundary_edges.begin(), m.boundary_edges.end());
    m.boundary_edges.erase(std::unique(m.boundary_edges.begin(), m.boundary_edges.end()), m.boundary_edges.end());
    m.tets.assign(world.tets.begin() + r.tet_begin, world.tets.begin() + r.tet_end);
    // Spatially coherent chunks of tets (only the filter's speed depends on the order: which tets
    // contain a vertex does not): the initial centroids in Morton order, cut into chunks of kChunk.
    std::vector<Vec3d> centroids(m.tets.size(), Vec3d::Zero());
    for (std::size_t k = 0; k < m.tets.size(); ++k)
      for (int v : m.tets[k]) centroids[k] += world.x[static_cast<std::size_t>(v)] / 4;
    const std::vector<std::size_t> order = morton_order(centroids);
    std::vector<std::array<int, 4>> sorted(m.tets.size());
    for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = m.tets[order[k]];
    m.tets = std::move(sorted);
    for (std::size_t k = 0; k < m.tets.size(); k += kChunk) {
      m.chunk_start.push_back(static_cast<int>(m.chunk_vertices.size()));
      std::vector<int> vs;
      for (std::size_t j = k; j < std::min(m.tets.size(), k + kChunk); ++j) vs.insert(vs.end(), m.tets[j].begin(), m.tets[j].end());
      std::sort(vs.begin(), vs.end());
      vs.erase(std::unique(vs.begin(), vs.end()), vs.end());
      m.chunk_vertices.insert(m.chunk_vertices.end(), vs.begin(), vs.end());
    }
    m.chunk_start.push_back(static_cast<int>(m.chunk_vertices.size()));
    meshes_.push_back(std::move(m));
  }
}

Aabb BodyContacts::box(int b, const Vec3d* x) const {
  Aabb box;
  const Mesh& m = meshes_[static_cast<std::size_t>(b)];
  for (int i = m.vertex_begin; i < m.vertex_end; ++i) box.extend(x[i]);
  return box;
}

int BodyContacts::resolve(int a, int b, Vec3d* x, const double* inv_mass, char* touched, const Vec3d* x_prev) const {
  return resolve(a, b, box(a, x), box(b, x), x, inv_mass, touched, x_prev);
}

template <class Visit>
void BodyContacts::each_inside(int a, int b, const Aabb& box_a, const Aabb& box_b, const Vec3d* x, Part part,
                               Visit&& visit, const HeldList* held) const {
  const bool vertices = part != Part::Edges, edges = part != Part::Vertices;
  const Mesh& A = meshes_[static_cast<std::size_t>(a)];
  const Mesh& B = meshes_[static_cast<std::size_t>(b)];
  if (B.tets.empty() || B.surface.empty()) return;
  // Only where the two boxes overlap can a vertex of A be inside B: the vertices of A and the
  // tets of B that meet that region, boxes taken at the start of the pair (a tet moved by an
  // earlier push of the same pass is tested against its box from before; the rule is the same
  // for both solvers).
  const Aabb region = Aabb::intersect(box_a, box_b);
  if (region.empty()) return;
  std::vector<int> candidates;
  if (vertices)
    for (int i : A.boundary_vertices)
      if (region.contains(x[i])) candidates.push_back(i);
  if (candidates.empty() && !edges) return;  // (an edge may cross the region with neither end in it)
  // A tet misses the region when, on some axis, its four corners all lie below it or all above it:
  // six bits per corner, and the AND of a tet's four (the test of its box against the region).
  std::vector<unsigned char> side(static_cast<std::size_t>(B.vertex_end - B.vertex_begin));
  for (int v = B.vertex_begin; v < B.vertex_end; ++v) {
    unsigned char m = 0;
    for (int d = 0; d < 3; ++d) {
      if (x[v][d] < region.lo[d]) m |= static_cast<unsigned char>(1u << (2 * d));
      if (x[v][d] > region.hi[d]) m |= static_cast<unsigned char>(2u << (2 * d));
    }
    side[static_cast<std::size_t>(v - B.vertex_begin)] = m;
  }
  std::vector<std::size_t> tets;
  std::vector<Aabb> tet_boxes;
  Vec3d tet_extent = Vec3d::Zero();  // the sum of the tets' box extents, per axis
  for (std::size_t k = 0; k < B.tets.size(); ++k) {
    if (k % kChunk == 0) {  // a chunk whose vertices all miss the region on one side: all its tets do
      const std::size_t c = k / kChunk;
      unsigned char all = 0x3f;
      for (int j = B.chunk_start[c]; j < B.chunk_start[c + 1] && all != 0; ++j)
        all &= side[static_cast<std::size_t>(B.chunk_vertices[static_cast<std::size_t>(j)] - B.vertex_begin)];
      if (all != 0) {
        k += kChunk - 1;
        continue;
      }
    }
    const auto& t = B.tets[k];
    unsigned char all = 0x3f;
    for (int v : t) all &= side[static_cast<std::size_t>(v - B.vertex_begin)];
    if (all != 0) continue;
    Aabb tb;
    for (int v : t) tb.extend(x[v]);
    tets.push_back(k);
    tet_boxes.push_back(tb);
    tet_extent += tb.extent();
  }
  if (tets.empty()) return;
  // A uniform grid over the region, each tet listed in the cells its box meets; a vertex tests
  // the tets of its cell only (which tets contain it does not change: a box that contains the
  // vertex meets its cell). Per axis about one cell per mean tet extent, at most cbrt(tets)
  // (about one tet per cell), so that a tet meets a few cells, not all of them, when the region
  // is thin or its tets large (measured: with cbrt(tets) cells on every axis the grid's making
  // was half of this routine's time in BM_XpbdOptimizedBodyContacts/100).
  const Vec3d extent = region.extent();
  const int gmax = std::clamp(static_cast<int>(std::cbrt(static_cast<double>(tets.size()))), 1, 32);
  int g[3];
  for (int d = 0; d < 3; ++d) {
    const double mean = tet_extent[d] / static_cast<double>(tets.size());
    g[d] = mean > 0 ? std::clamp(static_cast<int>(std::min(extent[d] / mean, 64.0)), 1, gmax) : 1;
  }
  // The cell of coordinate v on axis d: (v − lo) scaled to [0, g), clamped before the conversion
  // (a tet box far outside a thin region would overflow int). Monotone in v, so a box that
  // contains a point covers the point's cell.
  double scale[3];
  for (int d = 0; d < 3; ++d) scale[d] = extent[d] > 0 ? g[d] / extent[d] : 0.0;
  auto cell_of = [&](double v, int d) {
    const double t = std::clamp((v - region.lo[d]) * scale[d], 0.0, static_cast<double>(g[d] - 1));
    return static_cast<int>(t);
  };
  // Two passes over the tets' cell ranges (taken once): count per cell, then fill.
  std::vector<std::array<int, 6>> range(tets.size());
  std::vector<int> start(static_cast<std::size_t>(g[0] * g[1] * g[2]) + 1, 0), members;
  for (std::size_t k = 0; k < tets.size(); ++k) {
    auto& r = range[k];
    for (int d = 0; d < 3; ++d) {
      r[static_cast<std::size_t>(d)] = cell_of(tet_boxes[k].lo[d], d);
      r[static_cast<std::size_t>(d + 3)] = cell_of(tet_boxes[k].hi[d], d);
    }
    for (int cz = r[2]; cz <= r[5]; ++cz)
      for (int cy = r[1]; cy <= r[4]; ++cy)
        for (int cx = r[0]; cx <= r[3]; ++cx) ++start[static_cast<std::size_t>((cz * g[1] + cy) * g[0] + cx) + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  members.resize(static_cast<std::size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (std::size_t k = 0; k < tets.size(); ++k) {
    const auto& r = range[k];
    for (int cz = r[2]; cz <= r[5]; ++cz)
      for (int cy = r[1]; cy <= r[4]; ++cy)
        for (int cx = r[0]; cx <= r[3]; ++cx)
          members[static_cast<std::size_t>(fill[static_cast<std::size_t>((cz * g[1] + cy) * g[0] + cx)]++)] = static_cast<int>(k);
  }
  // Whether p is inside B: in a tet of B whose box, taken at the pair's start, holds p.
  auto inside = [&](const Vec3d& p) {
    const auto c = static_cast<std::size_t>((cell_of(p[2], 2) * g[1] + cell_of(p[1], 1)) * g[0] + cell_of(p[0], 0));
    for (int m = start[c]; m < start[c + 1]; ++m) {
      const auto k = static_cast<std::size_t>(members[static_cast<std::size_t>(m)]);
      if (tet_boxes[k].contains(p) && in_tet(p, B.tets[tets[k]], x)) return true;
    }
    return false;
  };
  std::vector<Aabb> tri_boxes;  // B's boundary triangles' boxes, made before the pair's first push
  double moved = 0;             // the most any vertex of B has moved since
  double tri_extent = 0;  // the largest |coordinate| of those boxes
  auto make_tri_boxes = [&] {
    if (!tri_boxes.empty()) return;
    for (const auto& f : B.surface) {
      Aabb tb;
      for (int v : f) tb.extend(x[v]);
      tri_boxes.push_back(tb);
      tri_extent = std::max({tri_extent, tb.lo.cwiseAbs().maxCoeff(), tb.hi.cwiseAbs().maxCoeff()});
    }
  };
  // B's nearest boundary triangle to p (below), its barycentric coordinates in *beta.
  auto nearest = [&](const Vec3d& p, Vec3d* beta_out) {
    // The nearest boundary triangle of B (the first of the nearest, in triangle order). A triangle
    // is skipped when its box, taken before this pair's first push and grown by how far the pushes
    // since have moved B's vertices at most (`moved`), is farther than the best so far by more than
    // the rounding of the distances (beyond()): exact, so the choice is the lowest-indexed triangle
    // of the least computed |p − q|², whatever order a search visits them in. (Skipped when merely
    // no nearer, a triangle sharing the nearest point with the best, where the computed distances
    // differ by rounding, could be skipped by one search and taken by another: found by
    // XpbdBodyContact.FastSearchPushesTheSameBits.)
    make_tri_boxes();
    double best = kInf;
    std::size_t best_t = 0;
    *beta_out = Vec3d::Zero();
    const double slack = prune_slack(p);
    for (std::size_t k = 0; k < B.surface.size(); ++k) {
      const Aabb& tb = tri_boxes[k];
      const double lb = std::max(0.0, (p - p.cwiseMax(tb.lo).cwiseMin(tb.hi)).norm() - moved);
      if (beyond(lb, best, slack)) continue;
      Vec3d beta;
      const double d2 = distance2(p, B.surface[k], x, &beta);
      if (d2 < best) {
        best = d2;
        best_t = k;
        *beta_out = beta;
      }
    }
    return best_t;
  };
  for (int i : candidates) {
    const Vec3d p = x[i];
    if (!inside(p)) continue;
    Vec3d beta;
    const std::size_t t = nearest(p, &beta);
    Found found;
    if (!contact(i, B.surface[t], beta, x, &found)) continue;
    const double step = visit(static_cast<const Found&>(found));
    moved += step * (1 + 1e-12) + 1e-15;  // rounded up: the bound must not be short
  }
  if (!edges) return;
  // Edge contacts: each boundary edge (u, v) of A (one with an end a vertex contact of the pair in
  // this substep, `held`, near_vertex_contact, only where m lies deeper than deep_edge_), whose box
  // meets the region at the positions now,
  // with neither end inside B (in the region and in a tet of B: the vertex rule's), crossed by B's
  // boundary triangles at the sorted parameters ts (two or more): the first of edge_candidates(ts)
  // whose point m lies in the region and inside B is pushed out through B's nearest triangle to m,
  // as a vertex would be.
  std::vector<double> ts;
  for (const auto& e : A.boundary_edges) {
    const bool at_vertex_contact = near_vertex_contact(held, e[0], e[1]);
    const Vec3d &p = x[e[0]], &q = x[e[1]];
    Aabb eb;
    eb.extend(p);
    eb.extend(q);
    if (Aabb::intersect(eb, region).empty()) continue;
    if ((region.contains(p) && inside(p)) || (region.contains(q) && inside(q))) continue;
    ts.clear();
    make_tri_boxes();
    // A triangle's box now lies in its box at the pair's start grown by `moved`; the boxes' test
    // with segment_may_cross's largest margin first (it only skips what that test would).
    const double margin = moved + 1e-9 * (1 + tri_extent);
    for (std::size_t k = 0; k < B.surface.size(); ++k) {
      const Aabb& tb = tri_boxes[k];
      if (tb.lo.x() - margin > eb.hi.x() || tb.hi.x() + margin < eb.lo.x() || tb.lo.y() - margin > eb.hi.y() ||
          tb.hi.y() + margin < eb.lo.y() || tb.lo.z() - margin > eb.hi.z() || tb.hi.z() + margin < eb.lo.z())
        continue;
      double t;
      if (segment_may_cross(p, q, tb, moved) && segment_crossing(p, q, B.surface[k], x, &t)) ts.push_back(t);
    }
    if (ts.size() < 2) continue;
    for (double sigma : edge_candidates(ts)) {
      const Vec3d m = (1 - sigma) * p + sigma * q;
      if (!region.contains(m) || !inside(m)) continue;
      Vec3d beta;
      const std::size_t t = nearest(m, &beta);
      Found found;
      if (edge_contact(e[0], e[1], sigma, B.surface[t], beta, x, &found) &&
          !left_to_vertex_contact(at_vertex_contact, found)) {
        const double step = visit(static_cast<const Found&>(found));
        moved += step * (1 + 1e-12) + 1e-15;
      }
      break;  // one contact point an edge
    }
  }
}

std::vector<BodyContacts::Found> BodyContacts::find(int a, int b, const Aabb& box_a, const Aabb& box_b,
                                                    const Vec3d* x) const {
  std::vector<Found> out;
  each_inside(a, b, box_a, box_b, x, Part::Vertices, [&](const Found& f) {
    out.push_back(f);
    return 0.0;
  });
  return out;
}

BodyContacts::Overlap BodyContacts::overlap(const Vec3d* x) const {
  Overlap o;
  std::vector<Aabb> boxes;
  for (int b = 0; b < bodies(); ++b) boxes.push_back(box(b, x));
  for (int a = 0; a < bodies(); ++a)
    for (int b = 0; b < bodies(); ++b) {
      const std::size_t ia = static_cast<std::size_t>(a), ib = static_cast<std::size_t>(b);
      if (a == b || tied(a, b) || Aabb::intersect(boxes[ia], boxes[ib]).empty()) continue;
      each_inside(a, b, boxes[ia], boxes[ib], x, Part::Both, [&](const Found& f) {
        if (f.p2 >= 0) {
          ++o.edges;
          o.max_edge_depth = std::max(o.max_edge_depth, -f.C);
          return 0.0;
        }
        ++o.vertices;
        if (-f.C > o.max_depth) {
          o.max_depth = -f.C;
          o.body = a;
          o.other = b;
        }
        return 0.0;
      });
    }
  return o;
}

std::array<double, 2> BodyContacts::friction(int a, int b) const {
  const Mesh& A = meshes_[static_cast<std::size_t>(a)];
  const Mesh& B = meshes_[static_cast<std::size_t>(b)];
  return {0.5 * (A.static_friction + B.static_friction), 0.5 * (A.dynamic_friction + B.dynamic_friction)};
}

double BodyContacts::apply_friction(const Found& f, double depth, double mu_s, double mu_d, Vec3d* x, const Vec3d* x_prev,
                                    const double* inv_mass) {
  const int i = f.p;
  double denom = inv_mass[i];
  for (int k = 0; k < 3; ++k) denom += f.beta[k] * f.beta[k] * inv_mass[f.tri[static_cast<std::size_t>(k)]];
  if (!(denom > 0)) return 0.0;
  Vec3d rel = x[i] - x_prev[i];
  for (int k = 0; k < 3; ++k) {
    const int j = f.tri[static_cast<std::size_t>(k)];
    rel -= f.beta[k] * (x[j] - x_prev[j]);
  }
  const Vec3d rel_t = rel - rel.dot(f.n) * f.n;
  const double slip = rel_t.norm();
  if (!(slip > 0)) return 0.0;
  const double keep = slip < mu_s * depth ? 0.0 : std::max(0.0, slip - mu_d * depth) / slip;
  const Vec3d s_over_w = (1 - keep) * rel_t / denom;
  x[i] -= inv_mass[i] * s_over_w;
  double moved = 0;
  for (int k = 0; k < 3; ++k) {
    const int j = f.tri[static_cast<std::size_t>(k)];
    x[j] += inv_mass[j] * f.beta[k] * s_over_w;
    moved = std::max(moved, inv_mass[j] * std::abs(f.beta[k]) * s_over_w.norm());
  }
  return moved;
}

namespace {

// The weights of a contact's own side: 1 on p for a vertex, 1 − σ on p and σ on p2 for an edge.
double own_weight(const BodyContacts::Held& h) { return h.p2 < 0 ? 1.0 : 1 - h.sigma; }

// The relative motion over the substep of a held contact's own point (its vertex, or its edge's
// point) against its triangle's point, and the weight W = Σ own weights² w + Σ β_k² w_k of moving it.
Vec3d relative_motion(const BodyContacts::Held& h, const Vec3d* x, const Vec3d* x_prev) {
  Vec3d rel = own_weight(h) * (x[h.p] - x_prev[h.p]);
  if (h.p2 >= 0) rel += h.sigma * (x[h.p2] - x_prev[h.p2]);
  for (int k = 0; k < 3; ++k) {
    const int j = h.tri[static_cast<std::size_t>(k)];
    rel -= h.beta[k] * (x[j] - x_prev[j]);
  }
  return rel;
}

double weight(const BodyContacts::Held& h, const double* inv_mass) {
  const double a0 = own_weight(h);
  double W = a0 * a0 * inv_mass[h.p];
  if (h.p2 >= 0) W += h.sigma * h.sigma * inv_mass[h.p2];
  for (int k = 0; k < 3; ++k) W += h.beta[k] * h.beta[k] * inv_mass[h.tri[static_cast<std::size_t>(k)]];
  return W;
}

// Changes the relative motion by c with the push's weights: p += w_p c / W (an edge's p and p2
// with their weights 1 − σ and σ too), x_k −= w_k β_k c / W (momentum is conserved). Returns the
// most it moved a triangle vertex.
double move_relative(const BodyContacts::Held& h, const Vec3d& c, double W, Vec3d* x, const double* inv_mass) {
  const Vec3d c_over_w = c / W;
  x[h.p] += inv_mass[h.p] * own_weight(h) * c_over_w;
  if (h.p2 >= 0) x[h.p2] += inv_mass[h.p2] * h.sigma * c_over_w;
  double moved = 0;
  for (int k = 0; k < 3; ++k) {
    const int j = h.tri[static_cast<std::size_t>(k)];
    x[j] -= inv_mass[j] * h.beta[k] * c_over_w;
    moved = std::max(moved, inv_mass[j] * std::abs(h.beta[k]) * c_over_w.norm());
  }
  return moved;
}

// Static friction of a held contact: its correction so far plus the one that cancels the relative
// tangential motion, kept within the cone μ_s depth. Returns whether it moved a particle; *most,
// the most it moved a triangle vertex (0 when it moved none: a pinned triangle moves only p).
bool static_friction(BodyContacts::Held& h, double mu_s, Vec3d* x, const Vec3d* x_prev, const double* inv_mass,
                     double* most) {
  *most = 0;
  const double W = weight(h, inv_mass);
  if (!(W > 0)) return false;
  const Vec3d rel = relative_motion(h, x, x_prev);
  const Vec3d wanted = h.friction - (rel - rel.dot(h.n) * h.n);
  const double len = wanted.norm(), cone = mu_s * h.depth;
  const Vec3d next = len <= cone ? wanted : wanted * (cone / len);
  const Vec3d c = next - h.friction;
  h.friction = next;
  if (c == Vec3d::Zero()) return false;
  *most = move_relative(h, c, W, x, inv_mass);
  return true;
}

// Kinetic friction of a held contact after the substep's passes: a contact still slipping by s
// has its friction lowered from |F| toward μ_d depth by at most s (xpbd.cpp derives the rule for
// the ground). Returns whether it moved anything.
bool kinetic_friction(BodyContacts::Held& h, double mu_d, Vec3d* x, const Vec3d* x_prev, const double* inv_mass) {
  const double W = weight(h, inv_mass);
  if (!(W > 0)) return false;
  const Vec3d rel = relative_motion(h, x, x_prev);
  const Vec3d slip = rel - rel.dot(h.n) * h.n;
  const double s = slip.norm(), f = h.friction.norm(), kinetic = mu_d * h.depth;
  Vec3d c = Vec3d::Zero();  // the change of the relative motion
  if (f > kinetic) c = -h.friction / f * std::min(f - kinetic, s);
  else if (s > 0) c = -slip / s * std::min(kinetic - f, s);
  if (c == Vec3d::Zero()) return false;
  move_relative(h, c, W, x, inv_mass);
  return true;
}

}  // namespace

bool BodyContacts::push(const Found& found, bool with_friction, double mu_s, Vec3d* x, const Vec3d* x_prev,
                        const double* inv_mass, char* touched, double* most, HeldList* held) {
  const int i = found.p, i2 = found.p2;
  const auto& f = found.tri;
  const Vec3d& n = found.n;
  const Vec3d& best_beta = found.beta;
  const double C = found.C;
  // The own side's weights: 1 for a vertex (the products below are then exact: a vertex's push has
  // the bits it had before edge contacts), 1 − σ and σ for an edge's two ends.
  const double a0 = i2 < 0 ? 1.0 : 1 - found.sigma, a1 = found.sigma;
  double denom = a0 * a0 * inv_mass[i];
  if (i2 >= 0) denom += a1 * a1 * inv_mass[i2];
  for (int k = 0; k < 3; ++k) denom += best_beta[k] * best_beta[k] * inv_mass[f[static_cast<std::size_t>(k)]];
  if (!(denom > 0)) return false;
  const double dlambda = -C / denom;
  x[i] += inv_mass[i] * a0 * dlambda * n;
  if (i2 >= 0) {
    x[i2] += inv_mass[i2] * a1 * dlambda * n;
    touched[i2] = 1;
  }
  double moves[3];  // how far each of the triangle's vertices moves (push, then friction)
  for (int k = 0; k < 3; ++k) {
    const int j = f[static_cast<std::size_t>(k)];
    x[j] -= inv_mass[j] * best_beta[k] * dlambda * n;
    moves[k] = std::abs(inv_mass[j] * best_beta[k] * dlambda);
    touched[j] = 1;
  }
  *most = std::max({moves[0], moves[1], moves[2]});
  touched[i] = 1;
  // The contact's state over the substep: this push's geometry, its depth added.
  // Held contacts sorted by (p, p2): a vertex's (p2 = −1) before the edges from it.
  const std::pair<int, int> key{i, i2};
  auto it = std::lower_bound(held->begin(), held->end(), key,
                             [](const Held& h, const std::pair<int, int>& k) { return std::pair{h.p, h.p2} < k; });
  if (it == held->end() || it->p != i || it->p2 != i2)
    it = held->insert(it, Held{i, i2, 0.0, {}, Vec3d::Zero(), Vec3d::Zero(), 0.0, Vec3d::Zero(), false});
  it->sigma = found.sigma;
  it->tri = f;
  it->beta = best_beta;
  it->n = n;
  it->depth += -C;
  it->hit = true;
  // |a + b| ≤ |a| + |b|: the push's most plus the friction's most bounds every vertex's move
  double friction_most = 0;
  if (with_friction) static_friction(*it, mu_s, x, x_prev, inv_mass, &friction_most);
  *most += friction_most;
  return true;
}

int BodyContacts::finish_pass(HeldList& held, bool with_friction, double mu_s, double mu_d, bool last, Vec3d* x,
                              const Vec3d* x_prev, const double* inv_mass, Part part) {
  auto mine = [part](const Held& h) { return part == Part::Both || (part == Part::Edges) == (h.p2 >= 0); };
  int moved = 0;
  for (Held& h : held) {
    if (!mine(h)) continue;
    double most = 0;
    if (with_friction && !h.hit && h.depth > 0 && static_friction(h, mu_s, x, x_prev, inv_mass, &most)) ++moved;
    h.hit = false;
  }
  if (with_friction && last)
    for (Held& h : held)
      if (mine(h)) moved += kinetic_friction(h, mu_d, x, x_prev, inv_mass) ? 1 : 0;
  return moved;
}

int BodyContacts::resolve(int a, int b, const Aabb& box_a, const Aabb& box_b, Vec3d* x, const double* inv_mass,
                          char* touched, const Vec3d* x_prev, HeldList* held, bool last, Part part) const {
  const auto [mu_s, mu_d] = friction(a, b);
  const bool with_friction = x_prev != nullptr && (mu_s > 0 || mu_d > 0);
  HeldList alone;
  if (held == nullptr) held = &alone;
  int moved = 0;
  each_inside(a, b, box_a, box_b, x, part, [&](const Found& found) {
    double most = 0;
    if (!push(found, with_friction, mu_s, x, x_prev, inv_mass, touched, &most, held)) return 0.0;
    ++moved;
    return most;
  }, held);
  return moved + finish_pass(*held, with_friction, mu_s, mu_d, last, x, x_prev, inv_mass, part);
}

}  // namespace softmarch::ref
