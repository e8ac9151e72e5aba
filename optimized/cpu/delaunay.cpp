// softmarch/optimized/cpu/delaunay.cpp — incremental Delaunay, built for speed.
//
// The same algorithm as reference/delaunay/delaunay.cpp (read that first: visibility walk,
// Bowyer–Watson cavity, fan; infinite vertex; exact predicates with symbolic perturbation by
// input index), so the result is the same tet set on every input. What differs is cost:
//   * insertion order: BRIO rounds (Amenta, Choi & Rote 2003), each sorted along a Hilbert curve,
//     so consecutive points are close and the walk from the last new tet is a few steps;
//   * storage: two flat arrays of 4 ints per tet, vertices and neighbour links; a link encodes
//     (neighbour << 2 | the shared face's slot in the neighbour), so re-linking after an insertion
//     needs no search, and deleted slots are reused at once;
//   * predicates: the double filters of predicates.h inline, the exact stage only when they fail,
//     and that stage in 128-bit integers when the input lies on a lattice (integer mode, below);
//   * buffers: the cavity stack, its boundary and the edge table that links the new tets are
//     allocated once and reused; conflict marks are one byte per tet, cleared per insertion.
// Sequential. A parallel version (Marot, Pellerin & Remacle 2019; CGAL's Parallel_tag) is future
// work: docs/delaunay.md says what was measured.
#include "optimized/cpu/delaunay.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>

#include <sys/mman.h>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "core/error.h"
#include "reference/delaunay/predicates.h"

namespace softmarch::opt {
namespace {

// Skilling, "Programming the Hilbert curve" (AIP Conf. Proc. 707, 2004): coordinates on a
// 2^bits grid to the transposed Hilbert index, then interleaved into one key.
std::uint64_t hilbert_key(std::uint32_t x[3], int bits) {
  const std::uint32_t m = 1u << (bits - 1);
  for (std::uint32_t q = m; q > 1; q >>= 1) {
    const std::uint32_t p = q - 1;
    for (int i = 0; i < 3; ++i) {
      if (x[i] & q) {
        x[0] ^= p;
      } else {
        const std::uint32_t t = (x[0] ^ x[i]) & p;
        x[0] ^= t;
        x[i] ^= t;
      }
    }
  }
  for (int i = 1; i < 3; ++i) x[i] ^= x[i - 1];
  std::uint32_t t = 0;
  for (std::uint32_t q = m; q > 1; q >>= 1)
    if (x[2] & q) t ^= q - 1;
  for (int i = 0; i < 3; ++i) x[i] ^= t;
  std::uint64_t key = 0;
  for (int b = bits - 1; b >= 0; --b)
    for (int i = 0; i < 3; ++i) key = (key << 1) | ((x[i] >> b) & 1u);
  return key;
}

constexpr int kInfinite = -1;

class Triangulation {
 public:
  Triangulation(std::vector<Vec3d> p, std::vector<int> rank) : p_(std::move(p)), rank_(std::move(rank)) {
    grow(static_cast<std::size_t>(6.8 * static_cast<double>(p_.size())) + 64);  // ≈ 6.7 tets/point, uniform
  }
  ~Triangulation() { release(); }
  Triangulation(const Triangulation&) = delete;
  Triangulation& operator=(const Triangulation&) = delete;
  bool start(int* dimension);
  void insert(int q);
  std::vector<std::array<int, 4>> finish();
  DelaunayStats stats;
  std::vector<int> skipped;  // points passed over while looking for the first tet: inserted after
  int fourth = 0;            // the first tet's last vertex (local index)

 private:
  using Tet4 = std::array<int, 4>;
  Tet4& V(int t) { return t_[t].v; }
  Tet4& N(int t) { return t_[t].n; }
  const Vec3d& P(int v) const { return p_[v]; }
  static int inf_slot(const Tet4& v) {
    return v[0] == kInfinite ? 0 : v[1] == kInfinite ? 1 : v[2] == kInfinite ? 2 : v[3] == kInfinite ? 3 : -1;
  }
  int orient(const Tet4& w) {
    ++stats.orient_calls;
    if (const int f = pred::orient3d_semistatic(P(w[0]), P(w[1]), P(w[2]), P(w[3]))) return f;
    const int s = pred::orient3d_filter(P(w[0]), P(w[1]), P(w[2]), P(w[3]));
    if (s != 0) return s;
    ++stats.orient_exact;
    return orient_exact(w[0], w[1], w[2], w[3]);
  }
  int orient_exact(int a, int b, int c, int d) const {
    if (!ip_.empty()) return pred::orient3d_int(ip_[a], ip_[b], ip_[c], ip_[d]);
    return pred::orient3d_exact(P(a), P(b), P(c), P(d));
  }

 public:
  // Integer mode: when every coordinate is an integer times one power of two 2^e and below 2^20
  // in units of 2^e, the exact stage runs on those integers (pred::orient3d_int, insphere_int).
  void use_lattice_if_possible() {
    int e = std::numeric_limits<int>::max();
    double largest = 0;
    for (const Vec3d& p : p_)
      for (int k = 0; k < 3; ++k) {
        const double x = p[k];
        if (x == 0) continue;
        int ex = 0;
        const double m = std::frexp(x, &ex);  // x = m · 2^ex, 0.5 ≤ |m| < 1
        const auto mant = static_cast<std::uint64_t>(std::abs(std::ldexp(m, 53)));
        e = std::min(e, ex - 53 + std::countr_zero(mant));
        largest = std::max(largest, std::abs(x));
      }
    if (e == std::numeric_limits<int>::max()) e = 0;
    if (!(std::ldexp(largest, -e) < 0x1p20)) return;
    ip_.resize(p_.size());
    for (std::size_t i = 0; i < p_.size(); ++i)
      for (int k = 0; k < 3; ++k) ip_[i][k] = static_cast<std::int32_t>(std::ldexp(p_[i][k], -e));
  }
  bool lattice() const { return !ip_.empty(); }

 private:
  bool conflict(int t, int q);
  int locate(int q);
  int alloc() {
    if (!free_.empty()) {
      const int t = free_.back();
      free_.pop_back();
      return t;
    }
    if (size_ == cap_) grow(cap_ + cap_ / 2);
    mark_.push_back(0);
    return static_cast<int>(size_++);
  }
  // The tets live in one anonymous mapping with transparent huge pages requested: a tet visit is
  // a random access into ~200 MB for 10^6 points, and 2 MB pages cut the page faults and TLB
  // misses (measured: docs/delaunay.md). It grows and shrinks by mremap, without copying.
  void grow(std::size_t cap) {
    const std::size_t huge = std::size_t{2} << 20;
    const std::size_t bytes = (cap * sizeof(Tet) + huge - 1) / huge * huge;
    void* q = t_ ? mremap(t_, bytes_, bytes, MREMAP_MAYMOVE)
                 : mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (q == MAP_FAILED) throw std::bad_alloc();
    madvise(q, bytes, MADV_HUGEPAGE);  // advice only: without THP it still works
    t_ = static_cast<Tet*>(q);
    bytes_ = bytes;
    cap_ = bytes / sizeof(Tet);
    mark_.reserve(cap_);
  }
  void release() {
    if (t_) munmap(t_, bytes_);
    t_ = nullptr;
    bytes_ = size_ = cap_ = 0;
  }

  std::vector<Vec3d> p_;   // points in insertion order
  std::vector<pred::IntPoint> ip_;  // the same as integers, in integer mode (else empty)
  std::vector<int> rank_;  // their input indices: the perturbation ranks and the output ids
  // A tet: its vertices (kInfinite for ∞), positively oriented, and n[i] = (neighbour << 2) |
  // slot, the tet across the face opposite v[i]. 32 bytes: two per cache line, one miss per visit.
  struct Tet {
    Tet4 v;
    Tet4 n;
  };
  Tet* t_ = nullptr;
  std::size_t size_ = 0, cap_ = 0, bytes_ = 0;
  std::vector<std::uint8_t> mark_;  // 1 in the current cavity, 2 tested and outside; else 0
  std::vector<int> free_;
  int hint_ = 0;
  std::uint64_t walk_rng_ = 0x9E3779B97F4A7C15ull;

  struct Boundary {
    Tet4 v;     // the new tet: the deleted tet's vertices with q in `slot`
    int slot;
    int outside;  // encoded link to the tet outside the face
  };
  std::vector<int> stack_, cavity_, touched_;
  std::vector<Boundary> boundary_;
  std::vector<int> made_;
  // Open-addressing table edge -> encoded face of a new tet, valid while stamp_ matches.
  struct Slot {
    std::uint64_t key = 0;
    int value = 0;
    std::uint32_t stamp = 0;
  };
  std::vector<Slot> table_;
  std::uint32_t stamp_ = 0;
};

bool Triangulation::start(int* dimension) {
  const int n = static_cast<int>(p_.size());
  *dimension = n == 0 ? -1 : 0;
  if (n < 2) return false;
  *dimension = 1;
  int k = 2;
  while (k < n && pred::collinear(P(0), P(1), P(k))) ++k;
  if (k == n) return false;
  *dimension = 2;
  const int c = k;
  while (k < n && pred::orient3d(P(0), P(1), P(c), P(k)) == 0) ++k;
  if (k == n) return false;
  *dimension = 3;
  const int d = k;
  fourth = d;
  for (int i = 2; i < d; ++i)
    if (i != c) skipped.push_back(i);
  Tet4 v = {0, 1, c, d};
  if (orient(v) < 0) std::swap(v[2], v[3]);
  const int t0 = alloc();
  V(t0) = v;
  int inf[4];
  for (int i = 0; i < 4; ++i) {
    Tet4 w = v;
    w[i] = kInfinite;
    std::swap(w[(i + 1) & 3], w[(i + 2) & 3]);
    inf[i] = alloc();
    V(inf[i]) = w;
    N(t0)[i] = (inf[i] << 2) | i;
    N(inf[i])[i] = (t0 << 2) | i;
  }
  for (int s = 0; s < 4; ++s)
    for (int t = s + 1; t < 4; ++t)
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          auto face = [&](int tet, int skip) {
            std::array<int, 3> f{};
            int m = 0;
            for (int x = 0; x < 4; ++x)
              if (x != skip) f[m++] = V(tet)[x];
            std::sort(f.begin(), f.end());
            return f;
          };
          if (face(inf[s], i) == face(inf[t], j)) {
            N(inf[s])[i] = (inf[t] << 2) | j;
            N(inf[t])[j] = (inf[s] << 2) | i;
          }
        }
  hint_ = t0;
  return true;
}

bool Triangulation::conflict(int t, int q) {
  const Tet4& v = V(t);
  const int j = inf_slot(v);
  if (j < 0) {
    ++stats.insphere_calls;
    if (const int f = pred::insphere_semistatic(P(v[0]), P(v[1]), P(v[2]), P(v[3]), P(q))) return f > 0;
    const int s = pred::insphere_filter(P(v[0]), P(v[1]), P(v[2]), P(v[3]), P(q));
    if (s != 0) return s > 0;
    ++stats.insphere_exact;
    const int id[5] = {v[0], v[1], v[2], v[3], q};
    const int e = !ip_.empty() ? pred::insphere_int(ip_[id[0]], ip_[id[1]], ip_[id[2]], ip_[id[3]], ip_[id[4]])
                               : pred::insphere_exact(P(id[0]), P(id[1]), P(id[2]), P(id[3]), P(id[4]));
    if (e != 0) return e > 0;
    ++stats.insphere_ties;
    const std::int64_t rank[5] = {rank_[id[0]], rank_[id[1]], rank_[id[2]], rank_[id[3]], rank_[id[4]]};
    return pred::resolve_tie(rank, [&](int skip) {
             int w[4], k = 0;
             for (int m = 0; m < 5; ++m)
               if (m != skip) w[k++] = id[m];
             if (const int f = pred::orient3d_filter(P(w[0]), P(w[1]), P(w[2]), P(w[3]))) return f;
             return orient_exact(w[0], w[1], w[2], w[3]);
           }) > 0;
  }
  Tet4 w = v;
  w[j] = q;
  const int o = orient(w);
  if (o != 0) return o > 0;
  return conflict(N(t)[j] >> 2, q);
}

int Triangulation::locate(int q) {
  int t = hint_, skip = -1;
  const std::uint64_t cap = 4 * size_ + 64;
  for (std::uint64_t step = 0; step < cap; ++step) {
    ++stats.walk_steps;
    const Tet4 v = V(t);
    if (inf_slot(v) >= 0) return t;
    for (int i = 0; i < 4; ++i) __builtin_prefetch(&t_[N(t)[i] >> 2]);
    walk_rng_ ^= walk_rng_ << 13;
    walk_rng_ ^= walk_rng_ >> 7;
    walk_rng_ ^= walk_rng_ << 17;
    const int rot = static_cast<int>(walk_rng_ & 3);
    int next = -1;
    for (int k = 0; k < 4; ++k) {
      const int i = (k + rot) & 3;
      if (i == skip) continue;
      Tet4 w = v;
      w[i] = q;
      if (orient(w) < 0) {
        next = N(t)[i];
        break;
      }
    }
    if (next < 0) return t;
    t = next >> 2;
    skip = next & 3;
  }
  throw NumericalError("delaunay (optimized): point location did not end after " + std::to_string(cap) + " steps");
}

void Triangulation::insert(int q) {
  const int t0 = locate(q);
  if (!conflict(t0, q))
    throw NumericalError("delaunay (optimized): the tet containing point " + std::to_string(rank_[q]) +
                         " is not in conflict with it");
  stack_.clear();
  cavity_.clear();
  touched_.clear();
  boundary_.clear();
  mark_[t0] = 1;
  stack_.push_back(t0);
  while (!stack_.empty()) {
    const int t = stack_.back();
    stack_.pop_back();
    cavity_.push_back(t);
    // The four neighbours are random accesses into a large array: start all four loads now so
    // their cache misses overlap instead of following one another.
    for (int i = 0; i < 4; ++i) {
      __builtin_prefetch(&t_[N(t)[i] >> 2]);
      __builtin_prefetch(&mark_[static_cast<std::size_t>(N(t)[i] >> 2)]);
    }
    for (int i = 0; i < 4; ++i) {
      const int enc = N(t)[i];
      const int nb = enc >> 2;
      if (mark_[nb] == 1) continue;
      if (mark_[nb] == 0) {
        if (conflict(nb, q)) {
          mark_[nb] = 1;
          stack_.push_back(nb);
          continue;
        }
        mark_[nb] = 2;
        touched_.push_back(nb);
      }
      Boundary b{V(t), i, enc};
      b.v[i] = q;
      boundary_.push_back(b);
    }
  }
  for (int t : touched_) mark_[t] = 0;
  for (int t : cavity_) mark_[t] = 0;
  stats.cavity_tets += cavity_.size();

  // The edge table: at least 4× the 3·#boundary half-edges it will hold.
  std::size_t cap = 64;
  while (cap < 12 * boundary_.size()) cap <<= 1;
  if (table_.size() < cap) {
    table_.assign(cap, Slot{});
    stamp_ = 0;
  }
  ++stamp_;
  const std::size_t mask = cap - 1;

  made_.clear();
  for (std::size_t k = 0; k < boundary_.size(); ++k) {
    const Boundary& b = boundary_[k];
    int t;
    if (k < cavity_.size()) {
      t = cavity_[k];  // every field of a deleted tet that is needed was copied into boundary_
    } else {
      t = alloc();
    }
    V(t) = b.v;
    N(t)[b.slot] = b.outside;
    N(b.outside >> 2)[b.outside & 3] = (t << 2) | b.slot;
    // The other three faces contain q and an edge of the boundary face: the slots other than s and
    // b.slot (a table instead of a search).
    static constexpr std::int8_t kEdge[4][4][2] = {
        {{-1, -1}, {2, 3}, {1, 3}, {1, 2}}, {{2, 3}, {-1, -1}, {0, 3}, {0, 2}},
        {{1, 3}, {0, 3}, {-1, -1}, {0, 1}}, {{1, 2}, {0, 2}, {0, 1}, {-1, -1}}};
    for (int s = 0; s < 4; ++s) {
      if (s == b.slot) continue;
      std::uint32_t e0 = static_cast<std::uint32_t>(b.v[kEdge[b.slot][s][0]]);
      std::uint32_t e1 = static_cast<std::uint32_t>(b.v[kEdge[b.slot][s][1]]);
      if (e0 > e1) std::swap(e0, e1);
      const std::uint64_t key = (static_cast<std::uint64_t>(e0) << 32) | e1;
      std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 40) & mask;
      while (true) {
        Slot& e = table_[h];
        if (e.stamp != stamp_) {
          e = {key, (t << 2) | s, stamp_};
          break;
        }
        if (e.key == key) {
          const int other = e.value;
          N(t)[s] = other;
          N(other >> 2)[other & 3] = (t << 2) | s;
          break;
        }
        h = (h + 1) & mask;
      }
    }
    if (inf_slot(b.v) < 0) hint_ = t;
  }
  for (std::size_t k = boundary_.size(); k < cavity_.size(); ++k) free_.push_back(cavity_[k]);
}

std::vector<std::array<int, 4>> Triangulation::finish() {
  std::vector<std::uint8_t> dead(size_, 0);
  for (int t : free_) dead[t] = 1;
  mark_ = {};
  free_ = {};
  // Compact the finite tets, as input ids, into the front of the block (16 bytes each over 32:
  // the write never overtakes the read), shrink the block, then copy out.
  auto* out = reinterpret_cast<Tet4*>(t_);
  std::size_t m = 0;
  for (std::size_t t = 0; t < size_; ++t) {
    if (dead[t] || inf_slot(t_[t].v) >= 0) continue;
    Tet4 w = t_[t].v;
    for (int& x : w) x = rank_[x];
    std::memcpy(static_cast<void*>(out + m), &w, sizeof w);
    ++m;
  }
  dead = {};
  const std::size_t keep = (std::max<std::size_t>(m, 1) * sizeof(Tet4) + 4095) / 4096 * 4096;
  if (keep < bytes_ && mremap(t_, bytes_, keep, 0) != MAP_FAILED) bytes_ = keep;  // return the tail
  std::vector<Tet4> result(out, out + m);
  release();
  return result;
}

}  // namespace

namespace {

struct Keyed {
  std::uint64_t key;
  int id;
};

// Hilbert keys of points[ids] on a 2^16 grid over their bounding box, in parallel.
std::vector<Keyed> hilbert_keys(std::span<const Vec3d> points, const std::vector<int>& ids) {
  Aabb box;
  for (int i : ids) box.extend(points[i]);
  const int bits = 16;
  const double cells = static_cast<double>((1u << bits) - 1);
  const Vec3d lo = box.lo, ext = box.hi - box.lo;
  std::vector<Keyed> keyed(ids.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ids.size(), 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const Vec3d& p = points[ids[k]];
      std::uint32_t x[3];
      for (int a = 0; a < 3; ++a) x[a] = ext[a] > 0 ? static_cast<std::uint32_t>((p[a] - lo[a]) / ext[a] * cells) : 0u;
      keyed[k] = {hilbert_key(x, bits), ids[k]};
    }
  });
  return keyed;
}

// BRIO rounds: shuffle, then the last half, the quarter before it, ... down to a first round of
// ≤ 1000 points, each sorted by Hilbert key (ties by index: deterministic for any thread count).
std::vector<int> brio_rounds(std::vector<Keyed> keyed, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::shuffle(keyed.begin(), keyed.end(), rng);
  auto by_key = [](const Keyed& x, const Keyed& y) { return x.key != y.key ? x.key < y.key : x.id < y.id; };
  std::size_t end = keyed.size();
  while (end > 0) {
    const std::size_t begin = end > 1000 ? end / 2 : 0;
    tbb::parallel_sort(keyed.begin() + static_cast<std::ptrdiff_t>(begin), keyed.begin() + static_cast<std::ptrdiff_t>(end), by_key);
    end = begin;
  }
  std::vector<int> ids(keyed.size());
  for (std::size_t k = 0; k < keyed.size(); ++k) ids[k] = keyed[k].id;
  return ids;
}

}  // namespace

std::vector<int> brio_hilbert_order(std::span<const Vec3d> points, std::vector<int> ids, std::uint64_t seed) {
  if (ids.empty()) return ids;
  return brio_rounds(hilbert_keys(points, ids), seed);
}

DelaunayResult delaunay(std::span<const Vec3d> points, const DelaunayOptions&) {
  DelaunayResult r;
  r.input_points = points.size();
  std::vector<int> order;
  {
    // Duplicates, found by one parallel sort on (Hilbert key, x, y, z, index): equal points have
    // equal keys, so they end up adjacent with their first occurrence leading. This replaces
    // distinct_points' lexicographic sort and gives the keys BRIO needs.
    check_coordinates(points);
    std::vector<int> all(points.size());
    std::iota(all.begin(), all.end(), 0);
    std::vector<Keyed> keyed = hilbert_keys(points, all);
    all = {};
    tbb::parallel_sort(keyed.begin(), keyed.end(), [&](const Keyed& x, const Keyed& y) {
      if (x.key != y.key) return x.key < y.key;
      const Vec3d &p = points[x.id], &q = points[y.id];
      if (p.x() != q.x()) return p.x() < q.x();
      if (p.y() != q.y()) return p.y() < q.y();
      if (p.z() != q.z()) return p.z() < q.z();
      return x.id < y.id;
    });
    std::size_t m = 0;
    for (std::size_t k = 0; k < keyed.size(); ++k)
      if (k == 0 || points[keyed[k].id] != points[keyed[m - 1].id]) keyed[m++] = keyed[k];
    keyed.resize(m);
    r.distinct_points = m;
    order = brio_rounds(std::move(keyed), 0x5eedu);
  }
  std::vector<Vec3d> p(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) p[k] = points[order[k]];
  Triangulation tri(std::move(p), std::move(order));
  tri.use_lattice_if_possible();
  if (!tri.start(&r.dimension)) return r;
  // start() made the first tet of local points 0, 1, c and d (the first point off the line and
  // the first off the plane); those it passed over, all before d, go in first, then the rest.
  for (int s : tri.skipped) tri.insert(s);
  for (int k = tri.fourth + 1; k < static_cast<int>(r.distinct_points); ++k) tri.insert(k);
  r.tets = tri.finish();
  r.stats = tri.stats;
  return r;
}

void register_delaunay_backend(Registry& r) {
  r.add(make_delaunay_backend(
      "optimized", BackendRole::Optimized,
      "Bowyer-Watson in BRIO/Hilbert order, flat tets, filtered exact predicates, same perturbation as reference",
      [](std::span<const Vec3d> p, const DelaunayOptions& o) { return delaunay(p, o); }));
}

}  // namespace softmarch::opt
