// softmarch/reference/delaunay/delaunay.cpp — incremental Delaunay tetrahedralization, the
// reference: Bowyer–Watson insertion (Bowyer 1981; Watson 1981) with walking point location, as the
// seed did after Lin & Liu 2009; double precision, exact predicates, deliberately simple.
//
// For each point q, in a biased randomized order (fixed seed; see delaunay() below):
//   1. locate: walk from the last tet created towards q, crossing a face whenever q lies strictly
//      beyond it, until q is inside (or on) the current tet, or the walk leaves the convex hull;
//   2. cavity: the tets whose circumsphere contains q ("in conflict"), grown from the located tet
//      across faces (the conflict region of a Delaunay tetrahedralization is connected);
//   3. fan: delete the cavity and connect q to each face of its boundary.
//
// Departures from the seed, each for a failure it had:
//   * Exact predicates (predicates.h): the walk and the cavity use the same orient3d and insphere.
//   * An infinite vertex instead of a finite enclosing tetrahedron. Every convex-hull face carries
//     an "infinite tet" (a, b, c, ∞). q conflicts with it when q lies strictly beyond the face
//     (orient3d(a, b, c, q) > 0 with ∞'s slot), or q lies on the face's plane and conflicts with
//     the finite tet across the face (whose circumsphere meets that plane in the face's
//     circumcircle; this is the rule of Geogram's Delaunay_3d). A finite enclosing tet would lose
//     hull tets whose circumsphere reaches its corners.
//   * The walk is the visibility walk (Devillers, Pion & Teillaud 2002) rather than Lin & Liu's ray
//     from the tet's centre: it needs only orient3d, so it is exact, and it terminates on any
//     Delaunay tetrahedralization (Edelsbrunner 1990: the in-front relation is acyclic). The
//     first face tried rotates with the step count; a cap of 4·#tets + 64 steps turns an
//     impossible loop into a NumericalError instead of a hang.
//   * Degeneracies (5 cospherical points, 4 coplanar points on the hull) are resolved by symbolic
//     perturbation of the lifting map by input index (pred::insphere_sos), so the output is the
//     unique Delaunay tetrahedralization of the perturbed points: the same tet set for the same
//     input whatever the insertion order (the optimized backend inserts in Hilbert order and gets
//     the same tets). Duplicates are merged first (distinct_points), and insertion starts with the
//     first four affinely independent points of the order, so collinear or coplanar runs are fine.
#include "reference/delaunay/delaunay.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "reference/delaunay/predicates.h"

namespace softmarch::ref {
namespace {

constexpr int kInfinite = -1;  // the vertex at infinity

struct Tet {
  std::array<int, 4> v;  // input indices, or kInfinite; positively oriented (∞ counts as "beyond")
  std::array<int, 4> n;  // n[i]: the tet across the face opposite v[i]
  bool alive = true;
};

class Triangulation {
 public:
  explicit Triangulation(std::span<const Vec3d> points) : p_(points) {}

  // Builds the first tet and its four infinite neighbours; false when no four of `ids` are
  // affinely independent (then *dimension says what they span).
  bool start(const std::vector<int>& ids, std::array<int, 4>& used, int* dimension);
  void insert(int q);
  DelaunayResult finish(DelaunayResult r) const;
  DelaunayStats stats;

 private:
  const Vec3d& P(int v) const { return p_[v]; }
  int orient(const std::array<int, 4>& v) {
    ++stats.orient_calls;
    const int s = pred::orient3d_filter(P(v[0]), P(v[1]), P(v[2]), P(v[3]));
    if (s != 0) return s;
    ++stats.orient_exact;
    return pred::orient3d_exact(P(v[0]), P(v[1]), P(v[2]), P(v[3]));
  }
  static int infinite_slot(const std::array<int, 4>& v) {
    for (int i = 0; i < 4; ++i)
      if (v[i] == kInfinite) return i;
    return -1;
  }
  static int infinite_slot(const Tet& t) { return infinite_slot(t.v); }
  bool in_conflict(int t, int q);
  int locate(int q);
  int new_tet(const std::array<int, 4>& v) {
    Tet t{v, {-1, -1, -1, -1}, true};
    if (!free_.empty()) {
      const int i = free_.back();
      free_.pop_back();
      tets_[i] = t;
      return i;
    }
    tets_.push_back(t);
    return static_cast<int>(tets_.size()) - 1;
  }

  std::span<const Vec3d> p_;
  std::vector<Tet> tets_;
  std::vector<int> free_;  // slots of deleted tets, reused
  int last_ = 0;           // a finite tet made by the last insertion: where the next walk starts
};

bool Triangulation::start(const std::vector<int>& ids, std::array<int, 4>& used, int* dimension) {
  *dimension = ids.empty() ? -1 : 0;
  if (ids.size() < 2) return false;
  *dimension = 1;
  const int a = ids[0], b = ids[1];
  std::size_t k = 2;
  while (k < ids.size() && pred::collinear(P(a), P(b), P(ids[k]))) ++k;
  if (k == ids.size()) return false;
  *dimension = 2;
  const int c = ids[k];
  while (k < ids.size() && pred::orient3d(P(a), P(b), P(c), P(ids[k])) == 0) ++k;
  if (k == ids.size()) return false;
  *dimension = 3;
  const int d = ids[k];
  used = {a, b, c, d};
  std::array<int, 4> v = {a, b, c, d};
  if (orient(v) < 0) std::swap(v[2], v[3]);
  const int t0 = new_tet(v);
  // Infinite tet i: the face opposite v[i] with ∞ in slot i, and two face vertices swapped so that
  // putting a point beyond the face into ∞'s slot gives a positive orientation.
  for (int i = 0; i < 4; ++i) {
    std::array<int, 4> w = v;
    w[i] = kInfinite;
    std::swap(w[(i + 1) & 3], w[(i + 2) & 3]);
    const int ti = new_tet(w);
    tets_[t0].n[i] = ti;
    tets_[ti].n[i] = t0;
  }
  // The infinite tets share faces (∞ and an edge of the first tet) with each other.
  for (int s = 1; s <= 4; ++s)
    for (int t = s + 1; t <= 4; ++t)
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          auto face = [&](int tet, int skip) {
            std::array<int, 3> f{};
            int m = 0;
            for (int x = 0; x < 4; ++x)
              if (x != skip) f[m++] = tets_[tet].v[x];
            std::sort(f.begin(), f.end());
            return f;
          };
          if (face(s, i) == face(t, j)) {
            tets_[s].n[i] = t;
            tets_[t].n[j] = s;
          }
        }
  last_ = t0;
  return true;
}

// Is q strictly inside the (perturbed) circumsphere of tet t?
bool Triangulation::in_conflict(int t, int q) {
  const Tet& T = tets_[t];
  const int j = infinite_slot(T);
  if (j < 0) {
    const Vec3d* pts[5] = {&P(T.v[0]), &P(T.v[1]), &P(T.v[2]), &P(T.v[3]), &P(q)};
    const std::int64_t rank[5] = {T.v[0], T.v[1], T.v[2], T.v[3], q};
    ++stats.insphere_calls;
    bool tie = false;
    const int s = pred::insphere_filter(*pts[0], *pts[1], *pts[2], *pts[3], *pts[4]);
    if (s != 0) return s > 0;
    ++stats.insphere_exact;
    const int r = pred::insphere_sos(pts, rank, &tie);
    if (tie) ++stats.insphere_ties;
    return r > 0;
  }
  std::array<int, 4> w = T.v;
  w[j] = q;
  const int o = orient(w);
  if (o != 0) return o > 0;
  return in_conflict(T.n[j], q);  // on the hull face's plane: decided by the finite tet behind it
}

int Triangulation::locate(int q) {
  int t = last_, prev = -1;
  const std::uint64_t cap = 4 * tets_.size() + 64;
  for (std::uint64_t step = 0; step < cap; ++step) {
    ++stats.walk_steps;
    const Tet& T = tets_[t];
    if (infinite_slot(T) >= 0) return t;  // entered through a hull face q lies strictly beyond
    int next = -1;
    for (int k = 0; k < 4 && next < 0; ++k) {
      const int i = static_cast<int>((k + step) & 3);
      if (T.n[i] == prev) continue;  // q is on this side of the face we came through
      std::array<int, 4> w = T.v;
      w[i] = q;
      if (orient(w) < 0) next = T.n[i];
    }
    if (next < 0) return t;  // q lies in the closed tet t
    prev = t;
    t = next;
  }
  throw NumericalError("delaunay (reference): point location for point " + std::to_string(q) +
                       " did not end after " + std::to_string(cap) + " steps");
}

void Triangulation::insert(int q) {
  const int t0 = locate(q);
  if (!in_conflict(t0, q))
    throw NumericalError("delaunay (reference): the tet containing point " + std::to_string(q) +
                         " is not in conflict with it");
  // Grow the cavity. state: 1 in conflict, 2 tested and not.
  std::map<int, char> state{{t0, 1}};
  std::vector<int> stack{t0}, cavity;
  struct Face { int tet, slot, outside; };
  std::vector<Face> boundary;
  while (!stack.empty()) {
    const int t = stack.back();
    stack.pop_back();
    cavity.push_back(t);
    for (int i = 0; i < 4; ++i) {
      const int nb = tets_[t].n[i];
      char& s = state[nb];
      if (s == 0) {
        s = in_conflict(nb, q) ? 1 : 2;
        if (s == 1) stack.push_back(nb);
      }
      if (s == 2) boundary.push_back({t, i, nb});
    }
  }
  stats.cavity_tets += cavity.size();
  // Fan: each boundary face with q in the slot of the deleted tet's vertex opposite it. The new
  // tet keeps the deleted tet's orientation because q sees the face from the same side.
  std::vector<std::array<int, 4>> made;
  for (const Face& f : boundary) {
    std::array<int, 4> v = tets_[f.tet].v;
    v[f.slot] = q;
    made.push_back(v);
  }
  for (int t : cavity) tets_[t].alive = false;
  std::map<std::pair<int, int>, std::pair<int, int>> open_edges;  // edge -> (new tet, slot)
  for (std::size_t k = 0; k < boundary.size(); ++k) {
    const Face& f = boundary[k];
    if (infinite_slot(made[k]) < 0 && orient(made[k]) <= 0)
      throw NumericalError("delaunay (reference): inserting point " + std::to_string(q) +
                           " made a tet that is not positively oriented");
    const int t = new_tet(made[k]);
    tets_[t].n[f.slot] = f.outside;
    for (int& back : tets_[f.outside].n)
      if (back == f.tet) back = t;
    // The other three faces contain q and an edge of the boundary face; each is shared with the
    // new tet built on the boundary face across that edge.
    for (int s = 0; s < 4; ++s) {
      if (s == f.slot) continue;
      int e[2], m = 0;
      for (int x = 0; x < 4; ++x)
        if (x != s && x != f.slot) e[m++] = made[k][x];
      const auto key = std::minmax(e[0], e[1]);
      auto it = open_edges.find(key);
      if (it == open_edges.end()) {
        open_edges.emplace(key, std::make_pair(t, s));
      } else {
        tets_[t].n[s] = it->second.first;
        tets_[it->second.first].n[it->second.second] = t;
        open_edges.erase(it);
      }
    }
    if (infinite_slot(tets_[t]) < 0) last_ = t;
  }
  // Only now may the deleted slots be reused: an outside tet's back-pointer to a deleted tet is
  // found by the deleted tet's index, which must not name a new tet meanwhile.
  free_.insert(free_.end(), cavity.begin(), cavity.end());
  if (!open_edges.empty())
    throw NumericalError("delaunay (reference): the cavity of point " + std::to_string(q) + " is not a ball");
}

DelaunayResult Triangulation::finish(DelaunayResult r) const {
  for (const Tet& t : tets_)
    if (t.alive && infinite_slot(t) < 0) r.tets.push_back(t.v);
  r.stats = stats;
  return r;
}

}  // namespace

DelaunayResult delaunay(std::span<const Vec3d> points, const DelaunayOptions&) {
  const DistinctPoints d = distinct_points(points);
  DelaunayResult r;
  r.input_points = points.size();
  r.distinct_points = d.first.size();
  // Randomized incremental construction (Clarkson & Shor 1989; Guibas, Knuth & Sharir 1992): in
  // a random order the expected number of tets created is O(n) whatever the input, while input
  // sorted along an axis (a grid listed row by row) made cavities of hundreds of tets per point
  // (measured: 205 on a 30³ grid, against 4.2 shuffled). But in a random order consecutive points
  // are far apart, and the walk from the last tet crossed ~105 tets per point at 10^5 points. So
  // the order is biased (BRIO, Amenta, Choi & Rote 2003): shuffle, cut into rounds that double in
  // size (the last half, the quarter before it, ... down to 1000 points), and sort each round
  // along a Z-order curve on a 1024³ grid over the points' box. The seed is fixed; the result does
  // not depend on it (the perturbed tetrahedralization is unique).
  std::vector<int> order = d.first;
  std::mt19937_64 rng(1);
  std::shuffle(order.begin(), order.end(), rng);
  Aabb box;
  for (int i : order) box.extend(points[static_cast<std::size_t>(i)]);
  auto z_order = [&](int i) {
    std::uint32_t key = 0;
    for (int a = 0; a < 3; ++a) {
      const double ext = box.hi[a] - box.lo[a];
      const auto c = ext > 0 ? static_cast<std::uint32_t>((points[static_cast<std::size_t>(i)][a] - box.lo[a]) / ext * 1023) : 0u;
      for (int b = 0; b < 10; ++b) key |= ((c >> b) & 1u) << (3 * b + a);  // bit b of axis a
    }
    return key;
  };
  std::vector<std::uint32_t> key(points.size());
  for (int i : order) key[static_cast<std::size_t>(i)] = z_order(i);
  for (std::size_t end = order.size(); end > 0;) {
    const std::size_t begin = end > 1000 ? end / 2 : 0;
    std::stable_sort(order.begin() + static_cast<std::ptrdiff_t>(begin), order.begin() + static_cast<std::ptrdiff_t>(end),
                     [&](int a, int b) { return key[static_cast<std::size_t>(a)] < key[static_cast<std::size_t>(b)]; });
    end = begin;
  }
  Triangulation tri(points);
  std::array<int, 4> used{};
  if (!tri.start(order, used, &r.dimension)) return r;
  for (int q : order)
    if (std::find(used.begin(), used.end(), q) == used.end()) tri.insert(q);
  return tri.finish(std::move(r));
}

void register_delaunay_backend(Registry& r) {
  r.add(make_delaunay_backend(
      "reference", BackendRole::Reference,
      "Bowyer-Watson in a fixed biased random order (BRIO, Z-order), visibility walk, exact predicates with symbolic perturbation (double)",
      [](std::span<const Vec3d> p, const DelaunayOptions& o) { return delaunay(p, o); }));
}

}  // namespace softmarch::ref
