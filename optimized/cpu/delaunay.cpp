// softmarch/optimized/cpu/delaunay.cpp — incremental Delaunay, built for speed.
//
// The same algorithm as reference/delaunay/delaunay.cpp (read that first: visibility walk,
// Bowyer–Watson cavity, fan; infinite vertex; exact predicates with symbolic perturbation by
// input index), so the result is the same tet set on every input. What differs is cost:
//   * insertion order: BRIO rounds (Amenta, Choi & Rote 2003), each sorted along a Hilbert curve,
//     so consecutive points are close and the walk from the last new tet is a few steps;
//   * storage: one flat array of 32-byte tets, 4 vertices and 4 neighbour links; a link encodes
//     (neighbour << 2 | the shared face's slot in the neighbour), so re-linking after an insertion
//     needs no search, and deleted slots are reused at once;
//   * predicates: the double filters of predicates.h inline, the exact stage only when they fail,
//     and that stage in 128-bit integers when the input lies on a lattice (integer mode, below);
//   * buffers: the cavity stack, its boundary and the edge table that links the new tets are
//     allocated once and reused; conflict marks are one byte per tet, cleared per insertion;
//   * threads: large BRIO rounds are inserted by several workers at once, each in its own Hilbert
//     region, without locks (parallel_round says why that is safe); what leaves a region is
//     deferred to a sequential pass;
//   * output: sorted into canonical_tets' form, so it is the same bits for any thread count.
#include "optimized/cpu/delaunay.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>

#include <sys/mman.h>
#include <numeric>
#include <utility>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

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
constexpr int kMaxThreads = 64;       // region labels are bytes
constexpr int kParallelRound = 4096;  // points per worker below which a round runs sequentially
constexpr std::size_t kChunk = 1 << 14;  // fresh slots a worker takes at a time (512 KB)
using Tet4 = std::array<int, 4>;

// A face of the cavity's boundary, and the new tet it becomes.
struct Boundary {
  Tet4 v;       // the new tet: the deleted tet's vertices with q in `slot`
  int slot;
  int outside;  // encoded link to the tet outside the face
};
// Open-addressing table edge -> encoded face of a new tet, valid while the stamp matches.
struct Slot {
  std::uint64_t key = 0;
  int value = 0;
  std::uint32_t stamp = 0;
};

// What one inserting thread owns: its walk hint and random rotation, its statistics and the
// buffers one insertion needs, reused across insertions. In a parallel round also its region
// label, its freed slots, a block of fresh slots reserved for it, and the points it deferred.
struct Worker {
  int hint = 0;
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  DelaunayStats stats;
  std::vector<int> stack, cavity, touched;
  std::vector<Boundary> boundary;
  std::vector<Slot> table;
  std::uint32_t stamp = 0;
  int label = 0;
  std::vector<int> free;
  std::size_t next = 0, end = 0;
  std::vector<int> deferred;
  std::size_t inserted = 0;
};

// Asks for transparent huge pages on the whole pages inside [p, p + bytes). Advice only. Page
// faults are costly in a virtual machine: 4 KB faults over the ~100 MB result took 0.26 s here.
void huge_pages(void* p, std::size_t bytes) {
  const std::size_t huge = std::size_t{2} << 20;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (a + huge - 1) / huge * huge, hi = (a + bytes) / huge * huge;
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

class Triangulation {
 public:
  Triangulation(std::vector<Vec3d> p, std::vector<int> rank) : p_(std::move(p)), rank_(std::move(rank)) {
    grow(static_cast<std::size_t>(6.8 * static_cast<double>(p_.size())) + 64);  // ≈ 6.7 tets/point, uniform
  }
  ~Triangulation() { release(); }
  Triangulation(const Triangulation&) = delete;
  Triangulation& operator=(const Triangulation&) = delete;
  bool start(int* dimension);
  void insert(int q) { insert<false>(seq_, q); }
  void parallel_round(int begin, int end, int threads, const std::vector<std::uint64_t>& key);
  std::vector<Tet4> finish(std::size_t ids, int threads);
  DelaunayStats stats() const;
  std::vector<int> skipped;  // points passed over while looking for the first tet: inserted after
  int fourth = 0;            // the first tet's last vertex (local index)

 private:
  Tet4& V(int t) { return t_[t].v; }
  Tet4& N(int t) { return t_[t].n; }
  const Vec3d& P(int v) const { return p_[v]; }
  static int inf_slot(const Tet4& v) {
    return v[0] == kInfinite ? 0 : v[1] == kInfinite ? 1 : v[2] == kInfinite ? 2 : v[3] == kInfinite ? 3 : -1;
  }
  int orient(DelaunayStats& st, const Tet4& w) {
    ++st.orient_calls;
    if (const int f = pred::orient3d_semistatic(P(w[0]), P(w[1]), P(w[2]), P(w[3]))) return f;
    const int s = pred::orient3d_filter(P(w[0]), P(w[1]), P(w[2]), P(w[3]));
    if (s != 0) return s;
    ++st.orient_exact;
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
  bool conflict(DelaunayStats& st, int t, int q);
  // In a parallel round a worker may touch only the tets whose four vertices carry its label
  // (see parallel_round); sequentially every tet is its own.
  template <bool Par>
  bool owned(const Worker& w, int t) {
    if constexpr (!Par) return true;
    const Tet4& v = V(t);
    for (int x : v)
      if (x < 0 || label_[static_cast<std::size_t>(x)] != w.label) return false;
    return true;
  }
  template <bool Par>
  int locate(Worker& w, int q);
  template <bool Par>
  bool insert(Worker& w, int q);
  int alloc() {
    if (!free_.empty()) {
      const int t = free_.back();
      free_.pop_back();
      return t;
    }
    if (size_ == cap_) grow(cap_ + cap_ / 2);
    return static_cast<int>(size_++);
  }
  static int alloc(Worker& w) {
    if (!w.free.empty()) {
      const int t = w.free.back();
      w.free.pop_back();
      return t;
    }
    return static_cast<int>(w.next++);
  }
  // Parallel round: makes sure the worker has `need` slots, taking blocks of fresh ones from the
  // shared counter; false when the block would pass the capacity (the point is then deferred).
  bool reserve(Worker& w, std::size_t need) {
    while (w.free.size() + (w.end - w.next) < need) {
      const std::size_t at = bump_.fetch_add(kChunk, std::memory_order_relaxed);
      if (at + kChunk > cap_) return false;
      for (std::size_t s = w.end; s-- > w.next;) w.free.push_back(static_cast<int>(s));
      w.next = at;
      w.end = at + kChunk;
    }
    return true;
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
    mark_.resize(cap_, 0);
  }
  void release() {
    if (t_) munmap(t_, bytes_);
    t_ = nullptr;
    bytes_ = size_ = cap_ = 0;
  }

  std::vector<Vec3d> p_;   // points in insertion order
  std::vector<pred::IntPoint> ip_;  // the same as integers, in integer mode (else empty)
  std::vector<int> rank_;  // their input indices: the perturbation ranks and the output ids
  std::vector<std::uint8_t> label_;  // each point's region in the current parallel round
  // A tet: its vertices (kInfinite for ∞), positively oriented, and n[i] = (neighbour << 2) |
  // slot, the tet across the face opposite v[i]. 32 bytes: two per cache line, one miss per visit.
  struct Tet {
    Tet4 v;
    Tet4 n;
  };
  Tet* t_ = nullptr;
  std::size_t size_ = 0, cap_ = 0, bytes_ = 0;
  std::vector<std::uint8_t> mark_;  // 1 in a cavity being grown, 2 tested and outside; else 0
  std::vector<int> free_;
  std::atomic<std::size_t> bump_{0};  // parallel round: the next fresh slot
  Worker seq_;
  std::vector<Worker> par_;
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
  if (orient(seq_.stats, v) < 0) std::swap(v[2], v[3]);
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
  seq_.hint = t0;
  return true;
}

bool Triangulation::conflict(DelaunayStats& st, int t, int q) {
  const Tet4& v = V(t);
  const int j = inf_slot(v);
  if (j < 0) {
    ++st.insphere_calls;
    if (const int f = pred::insphere_semistatic(P(v[0]), P(v[1]), P(v[2]), P(v[3]), P(q))) return f > 0;
    const int s = pred::insphere_filter(P(v[0]), P(v[1]), P(v[2]), P(v[3]), P(q));
    if (s != 0) return s > 0;
    ++st.insphere_exact;
    const int id[5] = {v[0], v[1], v[2], v[3], q};
    const int e = !ip_.empty() ? pred::insphere_int(ip_[id[0]], ip_[id[1]], ip_[id[2]], ip_[id[3]], ip_[id[4]])
                               : pred::insphere_exact(P(id[0]), P(id[1]), P(id[2]), P(id[3]), P(id[4]));
    if (e != 0) return e > 0;
    ++st.insphere_ties;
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
  const int o = orient(st, w);
  if (o != 0) return o > 0;
  return conflict(st, N(t)[j] >> 2, q);
}

// The visibility walk from the worker's hint. In a parallel round it gives up (−1) on reaching a
// tet the worker does not own, an infinite one included.
template <bool Par>
int Triangulation::locate(Worker& w, int q) {
  int t = w.hint, skip = -1;
  const std::uint64_t cap = 4 * size_ + 64;
  for (std::uint64_t step = 0; step < cap; ++step) {
    ++w.stats.walk_steps;
    const Tet4 v = V(t);
    if (inf_slot(v) >= 0) return t;
    for (int i = 0; i < 4; ++i) __builtin_prefetch(&t_[N(t)[i] >> 2]);
    w.rng ^= w.rng << 13;
    w.rng ^= w.rng >> 7;
    w.rng ^= w.rng << 17;
    const int rot = static_cast<int>(w.rng & 3);
    int next = -1;
    for (int k = 0; k < 4; ++k) {
      const int i = (k + rot) & 3;
      if (i == skip) continue;
      Tet4 x = v;
      x[i] = q;
      if (orient(w.stats, x) < 0) {
        next = N(t)[i];
        break;
      }
    }
    if (next < 0) return t;
    t = next >> 2;
    skip = next & 3;
    if (!owned<Par>(w, t)) return -1;
  }
  throw NumericalError("delaunay (optimized): point location did not end after " + std::to_string(cap) + " steps");
}

// Inserts local point q: walk, cavity, fan. Sequentially it always succeeds. In a parallel round it
// returns false, having changed nothing, when the walk or the cavity would touch a tet the worker
// does not own or its reserved slots would run out; the point is then inserted sequentially.
template <bool Par>
bool Triangulation::insert(Worker& w, int q) {
  const int t0 = locate<Par>(w, q);
  if (t0 < 0) return false;
  if (!conflict(w.stats, t0, q))
    throw NumericalError("delaunay (optimized): the tet containing point " + std::to_string(rank_[q]) +
                         " is not in conflict with it");
  w.stack.clear();
  w.cavity.clear();
  w.touched.clear();
  w.boundary.clear();
  mark_[t0] = 1;
  w.stack.push_back(t0);
  while (!w.stack.empty()) {
    const int t = w.stack.back();
    w.stack.pop_back();
    w.cavity.push_back(t);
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
        if (conflict(w.stats, nb, q)) {
          mark_[nb] = 1;
          w.stack.push_back(nb);
          if (!owned<Par>(w, nb)) {  // parallel round: the cavity reaches past the region
            for (int x : w.stack) mark_[x] = 0;
            for (int x : w.cavity) mark_[x] = 0;
            for (int x : w.touched) mark_[x] = 0;
            return false;
          }
          continue;
        }
        mark_[nb] = 2;
        w.touched.push_back(nb);
      }
      Boundary b{V(t), i, enc};
      b.v[i] = q;
      w.boundary.push_back(b);
    }
  }
  for (int t : w.touched) mark_[t] = 0;
  for (int t : w.cavity) mark_[t] = 0;
  if constexpr (Par) {
    const std::size_t need = w.boundary.size() > w.cavity.size() ? w.boundary.size() - w.cavity.size() : 0;
    if (!reserve(w, need)) return false;
  }
  w.stats.cavity_tets += w.cavity.size();

  // The edge table: at least 4× the 3·#boundary half-edges it will hold.
  std::size_t cap = 64;
  while (cap < 12 * w.boundary.size()) cap <<= 1;
  if (w.table.size() < cap) {
    w.table.assign(cap, Slot{});
    w.stamp = 0;
  }
  ++w.stamp;
  const std::size_t mask = cap - 1;

  for (std::size_t k = 0; k < w.boundary.size(); ++k) {
    const Boundary& b = w.boundary[k];
    int t;
    if (k < w.cavity.size()) {
      t = w.cavity[k];  // every field of a deleted tet that is needed was copied into boundary
    } else if constexpr (Par) {
      t = alloc(w);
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
        Slot& e = w.table[h];
        if (e.stamp != w.stamp) {
          e = {key, (t << 2) | s, w.stamp};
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
    if (inf_slot(b.v) < 0) w.hint = t;
  }
  for (std::size_t k = w.boundary.size(); k < w.cavity.size(); ++k) (Par ? w.free : free_).push_back(w.cavity[k]);
  ++w.inserted;
  return true;
}

// One BRIO round, local points [begin, end) sorted along the Hilbert curve, inserted by `threads`
// workers at once. The round is cut into `threads` runs of consecutive points; run k's Hilbert
// keys start at split k, and every point inserted so far gets the label of the key range it falls
// in. Worker k inserts the points of run k that carry label k, and touches only tets whose four
// vertices carry label k ("its" tets). That is safe without locks:
//   * a tet that is someone's has all four vertices in one region; a tet next to one of worker k's
//     tets shares three vertices with it, so it is worker k's or mixed, never another worker's;
//   * mixed tets (and infinite ones) are never deleted in the round, so reading them is safe; of
//     their links only the one across a face whose three vertices carry label k can change, and
//     only worker k changes it;
//   * new tets are made of q and faces of worker k's tets, so they are worker k's.
// A walk or a cavity that reaches a tet not its own gives up, changing nothing, and the point is
// inserted after the round, sequentially. So is a point whose walk has no starting tet of the
// worker's own. What each worker does depends only on the state of its region and of the frozen
// mixed tets, not on the other workers' progress, and the final tet set is the unique one the
// perturbation defines; finish() sorts it, so the output is the same for any thread count.
void Triangulation::parallel_round(int begin, int end, int threads, const std::vector<std::uint64_t>& key) {
  const auto T = static_cast<std::size_t>(threads);
  par_.resize(T);
  std::vector<int> run(T + 1);
  for (std::size_t k = 0; k <= T; ++k)
    run[k] = begin + static_cast<int>(static_cast<std::int64_t>(end - begin) * static_cast<std::int64_t>(k) / threads);
  std::vector<std::uint64_t> split(T - 1);
  for (std::size_t k = 1; k < T; ++k) split[k - 1] = key[static_cast<std::size_t>(run[k])];
  label_.resize(p_.size());
  tbb::parallel_for(tbb::blocked_range<int>(0, end, 1 << 15), [&](const tbb::blocked_range<int>& r) {
    for (int v = r.begin(); v < r.end(); ++v)
      label_[static_cast<std::size_t>(v)] = static_cast<std::uint8_t>(
          std::upper_bound(split.begin(), split.end(), key[static_cast<std::size_t>(v)]) - split.begin());
  });
  // Slots: the free ones are shared out, and fresh ones are taken kChunk at a time from bump_. The
  // capacity allows 8 per point of the round (6.7 per point are kept on average, uniform input);
  // a worker that finds no more defers its points.
  const std::size_t need = 8 * static_cast<std::size_t>(end - begin) + (T + 1) * kChunk;
  if (size_ + need > cap_) grow(std::max(size_ + need, cap_ + cap_ / 2));
  bump_.store(size_, std::memory_order_relaxed);
  std::vector<int> first(T);
  for (std::size_t k = 0; k < T; ++k) {
    Worker& w = par_[k];
    w.label = static_cast<int>(k);
    w.next = w.end = 0;
    const std::size_t share = free_.size() / (T - k);
    w.free.assign(free_.end() - static_cast<std::ptrdiff_t>(share), free_.end());
    free_.resize(free_.size() - share);
    w.inserted = 0;
    w.deferred.clear();
    // A starting tet: the one containing an early point of the run (the 1st, 2nd, 3rd, 5th, 9th,
    // ...) that is the worker's own; the points before that one are deferred.
    first[k] = run[k + 1];
    for (int off = 0; run[k] + off < run[k + 1]; off = off ? 2 * off : 1) {
      const int i = run[k] + off;
      if (label_[static_cast<std::size_t>(i)] != k) continue;
      const int t = locate<false>(seq_, i);
      if (owned<true>(w, t)) {
        w.hint = t;
        first[k] = i;
        break;
      }
    }
    for (int i = run[k]; i < first[k]; ++i) w.deferred.push_back(i);
  }
  // One std::thread per worker but the first, which runs here: each worker must really run
  // concurrently with the others only for speed, and plain threads keep the handover visible to
  // ThreadSanitizer (scripts/tsan-delaunay.sh).
  std::vector<std::exception_ptr> failed(T);
  auto work = [&](std::size_t k) {
    try {
      Worker& w = par_[k];
      for (int i = first[k]; i < run[k + 1]; ++i)
        if (label_[static_cast<std::size_t>(i)] != k || !insert<true>(w, i)) w.deferred.push_back(i);
    } catch (...) {
      failed[k] = std::current_exception();
    }
  };
  {
    std::vector<std::thread> pool;
    for (std::size_t k = 1; k < T; ++k) pool.emplace_back(work, k);
    work(0);
    for (std::thread& t : pool) t.join();
  }
  for (const std::exception_ptr& e : failed)
    if (e) std::rethrow_exception(e);
  // The blocks handed out end at size_ + j·kChunk ≤ cap_; what the workers did not use is free.
  const std::size_t blocks = (bump_.load() - size_) / kChunk, fit = (cap_ - size_) / kChunk;
  size_ += std::min(blocks, fit) * kChunk;
  for (Worker& w : par_) {
    free_.insert(free_.end(), w.free.begin(), w.free.end());
    w.free.clear();
    for (std::size_t s = w.end; s-- > w.next;) free_.push_back(static_cast<int>(s));
    w.next = w.end = 0;
    if (w.inserted > 0) seq_.hint = w.hint;  // a live tet: only its worker could have deleted it
  }
  for (Worker& w : par_) {
    seq_.stats.parallel_points += w.inserted;
    seq_.stats.deferred_points += w.deferred.size();
    for (int i : w.deferred) insert<false>(seq_, i);
  }
}

DelaunayStats Triangulation::stats() const {
  DelaunayStats s = seq_.stats;
  for (const Worker& w : par_) {
    s.orient_calls += w.stats.orient_calls;
    s.orient_exact += w.stats.orient_exact;
    s.insphere_calls += w.stats.insphere_calls;
    s.insphere_exact += w.stats.insphere_exact;
    s.insphere_ties += w.stats.insphere_ties;
    s.walk_steps += w.stats.walk_steps;
    s.cavity_tets += w.stats.cavity_tets;
  }
  s.threads = par_.empty() ? 1 : static_cast<int>(par_.size());
  return s;
}

// The finite tets as input ids in canonical form (canonical_tets: each in canonical_rotation, then
// sorted), so the output does not depend on the order the tets were made in: it is the same bits
// for any thread count. The sort is a radix pass on the first vertex's high bits (≤ 2048
// buckets, in parallel with a histogram per block), then each bucket on its own: a counting pass
// on the low bits and each run of equal first vertices (6.7 tets on average) sorted on the rest.
std::vector<Tet4> Triangulation::finish(std::size_t ids, int threads) {
  std::vector<std::uint8_t> dead(size_, 0);
  for (int t : free_) dead[t] = 1;
  mark_ = {};
  free_ = {};
  // Compact the finite tets into the front of the block (16 bytes each over 32: the write never
  // overtakes the read), shrink the block, then map them to input ids and rotate, in parallel.
  auto* out = reinterpret_cast<Tet4*>(t_);
  std::size_t m = 0;
  for (std::size_t t = 0; t < size_; ++t) {
    if (dead[t] || inf_slot(t_[t].v) >= 0) continue;
    std::memcpy(static_cast<void*>(out + m), &t_[t].v, sizeof(Tet4));
    ++m;
  }
  dead = {};
  const std::size_t keep = (std::max<std::size_t>(m, 1) * sizeof(Tet4) + 4095) / 4096 * 4096;
  if (keep < bytes_ && mremap(t_, bytes_, keep, 0) != MAP_FAILED) bytes_ = keep;  // return the tail
  tbb::task_arena arena(threads);
  std::vector<Tet4> result;
  result.reserve(m);
  huge_pages(result.data(), m * sizeof(Tet4));  // before the first touch: 2 MB faults, not 4 KB ones
  result.resize(m);
  const int bits = std::max(1, static_cast<int>(std::bit_width(ids))), high = std::min(bits, 11), low = bits - high;
  const std::size_t buckets = std::size_t{1} << high;
  auto bucket = [&](const Tet4& w) { return static_cast<std::uint32_t>(w[0]) >> low; };
  const auto P = static_cast<std::size_t>(threads);
  std::vector<std::size_t> hist(P * buckets, 0);
  auto block = [&](std::size_t b) { return std::pair{m * b / P, m * (b + 1) / P}; };
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, P, [&](std::size_t b) {
      const auto [lo, hi] = block(b);
      for (std::size_t k = lo; k < hi; ++k) {
        for (int& x : out[k]) x = rank_[static_cast<std::size_t>(x)];
        canonical_rotation(out[k]);
        ++hist[b * buckets + bucket(out[k])];
      }
    });
  });
  std::vector<std::size_t> bucket_begin(buckets + 1, 0);
  std::size_t sum = 0;
  for (std::size_t c = 0; c < buckets; ++c) {
    bucket_begin[c] = sum;
    for (std::size_t b = 0; b < P; ++b) sum += std::exchange(hist[b * buckets + c], sum);
  }
  bucket_begin[buckets] = sum;
  Tet4* res = result.data();
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, P, [&](std::size_t b) {
      const auto [lo, hi] = block(b);
      std::size_t* at = &hist[b * buckets];
      for (std::size_t k = lo; k < hi; ++k) res[at[bucket(out[k])]++] = out[k];
    });
    tbb::parallel_for(std::size_t{0}, buckets, [&](std::size_t c) {
      const std::size_t lo = bucket_begin[c], hi = bucket_begin[c + 1];
      if (hi - lo < 2) return;
      if (low > 16) {
        std::sort(res + lo, res + hi);
        return;
      }
      std::vector<std::size_t> at((std::size_t{1} << low) + 1, 0);
      const std::uint32_t mask = (1u << low) - 1;
      for (std::size_t k = lo; k < hi; ++k) ++at[(static_cast<std::uint32_t>(res[k][0]) & mask) + 1];
      for (std::size_t j = 1; j < at.size(); ++j) at[j] += at[j - 1];
      for (std::size_t k = lo; k < hi; ++k) out[lo + at[static_cast<std::uint32_t>(res[k][0]) & mask]++] = res[k];
      for (std::size_t k = lo; k < hi;) {
        std::size_t e = k + 1;
        while (e < hi && out[e][0] == out[k][0]) ++e;
        std::sort(out + k, out + e);
        k = e;
      }
      std::memcpy(static_cast<void*>(res + lo), out + lo, (hi - lo) * sizeof(Tet4));
    });
  });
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
struct Brio {
  std::vector<int> ids;
  std::vector<std::uint64_t> keys;  // of ids, in the same order
  std::vector<int> rounds;          // round k is [rounds[k], rounds[k + 1])
};
Brio brio_rounds(std::vector<Keyed> keyed, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::shuffle(keyed.begin(), keyed.end(), rng);
  auto by_key = [](const Keyed& x, const Keyed& y) { return x.key != y.key ? x.key < y.key : x.id < y.id; };
  Brio b;
  std::size_t end = keyed.size();
  b.rounds.push_back(static_cast<int>(end));
  while (end > 0) {
    const std::size_t begin = end > 1000 ? end / 2 : 0;
    tbb::parallel_sort(keyed.begin() + static_cast<std::ptrdiff_t>(begin), keyed.begin() + static_cast<std::ptrdiff_t>(end), by_key);
    end = begin;
    b.rounds.push_back(static_cast<int>(end));
  }
  std::reverse(b.rounds.begin(), b.rounds.end());
  b.ids.resize(keyed.size());
  b.keys.resize(keyed.size());
  for (std::size_t k = 0; k < keyed.size(); ++k) {
    b.ids[k] = keyed[k].id;
    b.keys[k] = keyed[k].key;
  }
  return b;
}

}  // namespace

std::vector<int> brio_hilbert_order(std::span<const Vec3d> points, std::vector<int> ids, std::uint64_t seed) {
  if (ids.empty()) return ids;
  return brio_rounds(hilbert_keys(points, ids), seed).ids;
}

DelaunayResult delaunay(std::span<const Vec3d> points, const DelaunayOptions& opts) {
  DelaunayResult r;
  r.input_points = points.size();
  Brio brio;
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
    brio = brio_rounds(std::move(keyed), 0x5eedu);
  }
  std::vector<Vec3d> p(brio.ids.size());
  for (std::size_t k = 0; k < brio.ids.size(); ++k) p[k] = points[brio.ids[k]];
  Triangulation tri(std::move(p), std::move(brio.ids));
  tri.use_lattice_if_possible();
  if (!tri.start(&r.dimension)) return r;
  const int threads = std::clamp(opts.threads > 0 ? opts.threads : tbb::this_task_arena::max_concurrency(), 1, kMaxThreads);
  // start() made the first tet of local points 0, 1, c and d (the first point off the line and
  // the first off the plane); those it passed over, all before d, go in first, then the rest,
  // round by round: a round after the first tet and large enough in parallel, otherwise in order.
  for (int s : tri.skipped) tri.insert(s);
  for (std::size_t k = 0; k + 1 < brio.rounds.size(); ++k) {
    const int begin = std::max(brio.rounds[k], tri.fourth + 1), end = brio.rounds[k + 1];
    if (threads > 1 && begin == brio.rounds[k] && end - begin >= kParallelRound * threads) {
      tri.parallel_round(begin, end, threads, brio.keys);
    } else {
      for (int i = begin; i < end; ++i) tri.insert(i);
    }
  }
  r.tets = tri.finish(points.size(), threads);
  r.stats = tri.stats();
  return r;
}

void register_delaunay_backend(Registry& r) {
  r.add(make_delaunay_backend(
      "optimized", BackendRole::Optimized,
      "Bowyer-Watson in BRIO/Hilbert order, parallel by Hilbert regions, flat tets, filtered exact predicates, same perturbation as reference",
      [](std::span<const Vec3d> p, const DelaunayOptions& o) { return delaunay(p, o); }));
}

}  // namespace softmarch::opt
