// softmarch/optimized/cpu/xpbd.cpp — XPBD in float SoA with coloured constraints (see xpbd.h).
//
// Departures from the reference, all of storage and scheduling, none of physics:
//   - float instead of double; positions, velocities and λ in separate arrays (SoA); each body's
//     positions relative to an origin of its own (Body::ox, a multiple of kOriginGrid near its
//     box's centre, moved when it drifts), so float's rounding is the body's size's wherever it is
//     (the ground, SDF spheres and planes and the compiled parts' transforms taken relative to it;
//     the body pass in double relative to the first body's origin);
//   - each body's edges, then its tets, in colour order (greedy colouring over shared particles);
//     a colour's constraints are independent, so solving them 8 lanes at a time, or split over
//     threads, gives the same bits as one after the other (-ffp-contract=off, IEEE lane ops);
//   - a sweep reads each constraint's particles (gather3) and stores their corrected positions
//     (scatter3: x + Δx, the same addition as adding Δx in place); λ is not cleared at a substep's
//     start: the first sweep takes it as 0 and stores its Δλ;
//   - a distance constraint's |∇C|² = |n|² is taken as 1, which it is (the reference computes it,
//     1 to rounding), so its denominator w_a + w_b + α̃ is a constant of the substep whose
//     reciprocal is stored (EdgeSoA::inv_denom), and n = d · (1/l): one division and no |n|² on the
//     sweep's chain instead of four divisions and a dot product (the one-bunny frame 0.107 → 0.094
//     ms, docs/xpbd.md);
//   - two groups of 8 are solved as one (F16) so that their dependency chains overlap; the
//     sweeps have an AVX-512 build (x86-64-v4: 32 vector registers) taken where the CPU has it,
//     with the same operations (solve_colours);
//   - bodies share no particle and no constraint, so each body's whole frame runs as one task;
//   - SDF contacts: the world is split into its objects (union_objects), each with its bounding box;
//     a body evaluates only the objects whose box meets its own, and only for its particles inside
//     one of those boxes. Spheres and planes have closed forms with their analytic normals, as in
//     the reference; any other object is compiled to a flat float program (sdf_program.h) and its
//     unit normal is the tetrahedron-technique gradient of that object with step 1e-3 m (the
//     reference uses the analytic gradient where it has one). The normal is the gradient of the
//     object that gives the minimum (the union's gradient, as the reference's union takes it);
//   - a body without edges, tets, friction, ground or SDF in reach skips that work entirely;
//   - sleeping (physics.sleep_speed > 0; the reference never sleeps): a body whose particles all
//     moved slower than sleep_speed for sleep_frames frames is no longer stepped, velocities 0,
//     until a body contact touches it; bodies tied by attachments sleep and wake together;
//   - body against body (physics.body_contacts): the reference's rule
//     (reference/xpbd/body_contact.h, in double on the two bodies of each pair, converted from
//     float and back), in the same place and order, its contacts found by per-body box
//     hierarchies (body_contact.h: the same bits as the reference's grid per pair); every pair's
//     vertex contacts, then every pair's edge contacts (physics.edge_contacts), as the reference. A body that
//     cannot meet another in a frame (its box, grown by how far its particles can move in the
//     frame, overlaps no other's) steps
//     its whole frame as one task; the others, grouped into islands (the connected components of
//     those overlaps), step one island a task, substep by substep with the contact pass after each
//     sweep (pairs that share no body in parallel, in rounds that keep the order of those that do:
//     the serial pass's bits).
//   - friction against the ground and the SDF world: the reference's rule (static correction
//     accumulated per contact within its cone, kinetic friction after the sweeps), in float.
#include "optimized/cpu/xpbd.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <optional>

#include "optimized/cpu/body_contact.h"
#include "optimized/cpu/sdf_program.h"
#include "optimized/cpu/simd.h"
#include "reference/sdf/sdf.h"
#include "reference/xpbd/body_contact.h"

namespace softmarch::opt {

namespace {

using simd::F8;
using simd::kLanes;
constexpr float kInfF = std::numeric_limits<float>::infinity();
constexpr std::size_t kPadFrom = 4;
// The room left between two bodies' particles in the per-particle arrays (slots) and in the
// sweeps' q (particles), so that two bodies stepped at once on two cores neither share a cache line
// nor sit close enough for one core's prefetches to take the other's lines: 256 slots (1 KiB of a
// float array) and 64 particles of q (1 KiB), or the body's own size where it is smaller (so the
// room at most doubles a small body's arrays). BM_XpbdOptimized/2, medians of 20 (gaps in slots,
// q particles): 1 line each (16, 4) 0.149 ms; (16, 64) 0.126; (64, 64) 0.121; (128, 64) 0.110;
// (256, 16) 0.117-0.119; (256, 64) 0.103-0.104; (1024, 1024) 0.102; one bunny alone 0.095.
constexpr std::size_t kSlotGap = 256, kQGap = 64;
std::size_t gap_for(std::size_t particles, std::size_t most) { return std::min(most, (particles + 15) / 16 * 16); }
// Body origins are multiples of this (m): a world moved by a multiple of it steps with the same
// bits relative to its bodies' origins (test XpbdTwin.TranslatedWorldStepsTheSameBits).
constexpr double kOriginGrid = 1.0 / 1024;
// A wait for a phase of an island's jobs (step_island): spun for at least kSpinWait; a helper
// whose last job took less than kBlockFrom leaves rather than block.
using Clock = std::chrono::steady_clock;
constexpr Clock::duration kSpinWait = std::chrono::microseconds(30), kBlockFrom = std::chrono::microseconds(200);
constexpr std::size_t kParallelIslandTets = 2048;  // an island's bodies in parallel from this mean size (step_island)

// Bodies joined into islands (union–find; each root the island's first body).
struct Joined {
  std::vector<std::size_t> parent;
  explicit Joined(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), std::size_t{0}); }
  std::size_t root(std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(std::size_t a, std::size_t c) {
    const std::size_t ra = root(a), rc = root(c);
    parent[std::max(ra, rc)] = std::min(ra, rc);
  }
  // The components in the order of their first body, each in body order; a body alone in its own
  // is no island.
  std::vector<std::vector<int>> islands() {
    std::vector<std::vector<int>> components(parent.size());
    for (std::size_t a = 0; a < parent.size(); ++a) components[root(a)].push_back(static_cast<int>(a));
    std::vector<std::vector<int>> out;
    for (auto& c : components)
      if (c.size() >= 2) out.push_back(std::move(c));
    return out;
  }
};
double on_grid(double v) { return std::round(v / kOriginGrid) * kOriginGrid; }

// ---- colouring ------------------------------------------------------------------------------

// Greedy colouring of constraints `which`, whose particles lie in [v_begin, v_end), in index
// order: each takes the smallest colour none of its particles has yet. The greedy colours shrink
// from first to last (the coarse bunny's 43 tet colours: 65 tets down to 2), so they are then
// evened out: a constraint of a colour above the cap (the mean size rounded up to a multiple of 8)
// moves, in index order, to the first colour below the cap that none of its particles has. The
// small colours are each a dependency chain too short to overlap (one group of 8 or a few single
// lanes). Returns the constraint indices sorted by (colour, index) and the start of each colour in
// that list.
template <std::size_t K>
void colour(const std::vector<std::array<int, K>>& cons, const std::vector<int>& which, int v_begin, int v_end,
            std::vector<int>* order, std::vector<int>* starts) {
  const auto n_local = static_cast<std::size_t>(std::max(0, v_end - v_begin));
  auto local = [&](int p) { return static_cast<std::size_t>(p - v_begin); };
  // The colours taken at each particle, as bits, W words a particle. A constraint's particles
  // are in at most K (d − 1) other constraints (d: the most at one particle), so its colour is
  // below K (d − 1) + 1 and W words hold every colour.
  std::vector<int> degree(n_local, 0);
  for (int k : which)
    for (int p : cons[static_cast<std::size_t>(k)]) ++degree[local(p)];
  const int d = degree.empty() ? 0 : *std::max_element(degree.begin(), degree.end());
  const std::size_t W = (K * static_cast<std::size_t>(std::max(d - 1, 0)) + 1 + 63) / 64;
  std::vector<std::uint64_t> used(n_local * W, 0);
  auto word = [&](int p, int colour) -> std::uint64_t& {
    return used[local(p) * W + static_cast<std::size_t>(colour) / 64];
  };
  auto bit = [](int colour) { return std::uint64_t{1} << (static_cast<unsigned>(colour) % 64); };
  std::vector<int> col(which.size());
  int n_colours = 0;
  for (std::size_t k = 0; k < which.size(); ++k) {
    const auto& c = cons[static_cast<std::size_t>(which[k])];
    int pick = -1;
    for (std::size_t wd = 0; pick < 0 && wd < W; ++wd) {  // the smallest colour none of c's particles has
      std::uint64_t taken = 0;
      for (int p : c) taken |= used[local(p) * W + wd];
      if (~taken != 0) pick = static_cast<int>(64 * wd) + __builtin_ctzll(~taken);
    }
    if (pick < 0) throw std::logic_error("optimized xpbd: colouring ran past its bound");
    for (int p : c) word(p, pick) |= bit(pick);
    col[k] = pick;
    n_colours = std::max(n_colours, pick + 1);
  }
  if (n_colours > 1) {
    std::vector<std::size_t> size(static_cast<std::size_t>(n_colours), 0);
    for (int c : col) ++size[static_cast<std::size_t>(c)];
    const std::size_t mean = (which.size() + static_cast<std::size_t>(n_colours) - 1) / static_cast<std::size_t>(n_colours);
    const std::size_t cap = (mean + kLanes - 1) / kLanes * kLanes;
    for (std::size_t k = 0; k < which.size(); ++k) {
      const int from = col[k];
      if (size[static_cast<std::size_t>(from)] <= cap) continue;
      const auto& c = cons[static_cast<std::size_t>(which[k])];
      for (int to = 0; to < n_colours; ++to) {
        if (size[static_cast<std::size_t>(to)] >= cap) continue;
        bool free = true;
        for (int p : c) free = free && (word(p, to) & bit(to)) == 0;
        if (!free) continue;
        for (int p : c) {
          word(p, from) &= ~bit(from);
          word(p, to) |= bit(to);
        }
        col[k] = to;
        --size[static_cast<std::size_t>(from)];
        ++size[static_cast<std::size_t>(to)];
        break;
      }
    }
  }
  std::vector<int> idx(which.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return col[static_cast<std::size_t>(a)] < col[static_cast<std::size_t>(b)]; });
  order->clear();
  starts->assign(static_cast<std::size_t>(n_colours) + 1, 0);
  for (int i : idx) order->push_back(which[static_cast<std::size_t>(i)]);
  for (int c : col) ++(*starts)[static_cast<std::size_t>(c) + 1];
  for (int c = 0; c < n_colours; ++c) (*starts)[static_cast<std::size_t>(c) + 1] += (*starts)[static_cast<std::size_t>(c)];
}

struct BodyOrder {
  int v_begin = 0, v_end = 0;
  std::vector<int> edges, edge_starts;  // active edges (compliance ≥ 0) in colour order
  std::vector<int> tets, tet_starts;    // active tets (Neo-Hookean or volume) in colour order
  double mu_s = 0, mu_d = 0;
};

std::vector<BodyOrder> plan(const SoftBodyWorld& w) {
  const std::vector<SoftBodyRange> ranges = body_ranges(w);
  std::vector<BodyOrder> out;
  for (const auto& r : ranges) {
    BodyOrder b;
    b.v_begin = r.vertex_begin;
    b.v_end = r.vertex_end;
    b.mu_s = r.static_friction;
    b.mu_d = r.dynamic_friction;
    std::vector<int> e, t;
    for (int i = r.edge_begin; i < r.edge_end; ++i)
      if (w.edge_compliance[static_cast<std::size_t>(i)] >= 0) e.push_back(i);
    for (int i = r.tet_begin; i < r.tet_end; ++i)
      if (w.nh_mu[static_cast<std::size_t>(i)] > 0 || w.volume_compliance[static_cast<std::size_t>(i)] >= 0) t.push_back(i);
    colour(w.edges, e, r.vertex_begin, r.vertex_end, &b.edges, &b.edge_starts);
    colour(w.tets, t, r.vertex_begin, r.vertex_end, &b.tets, &b.tet_starts);
    out.push_back(std::move(b));
  }
  return out;
}

// ---- lane helpers: the same source for 1 float and 8 ------------------------------------------

inline float vsel(bool m, float a, float b) { return m ? a : b; }
inline F8 vsel(simd::M8 m, F8 a, F8 b) { return simd::select(m, a, b); }
inline float vsqrt_(float a) { return std::sqrt(a); }
inline F8 vsqrt_(F8 a) { return simd::sqrt(a); }
inline bool vand(bool a, bool b) { return a && b; }
inline simd::M8 vand(simd::M8 a, simd::M8 b) { return a && b; }
inline float vmax_(float a, float b) { return a > b ? a : b; }

// Two groups of 8 lanes solved as one: every operation is done on the first group, then on the
// second, so the two groups' dependency chains (gather, square root, division, scatter) sit side
// by side in the instruction stream and overlap in the core. The lanes' operations are those of
// F8, so the bits are the same.
struct F16 {
  F8 a, b;
  F16() = default;
  F16(float s) : a(s), b(s) {}  // NOLINT: broadcast on purpose
  F16(F8 x, F8 y) : a(x), b(y) {}
};
struct M16 {
  simd::M8 a, b;
};
inline F16 operator+(F16 x, F16 y) { return {x.a + y.a, x.b + y.b}; }
inline F16 operator-(F16 x, F16 y) { return {x.a - y.a, x.b - y.b}; }
inline F16 operator*(F16 x, F16 y) { return {x.a * y.a, x.b * y.b}; }
inline F16 operator/(F16 x, F16 y) { return {x.a / y.a, x.b / y.b}; }
inline F16 operator-(F16 x) { return {-x.a, -x.b}; }
inline M16 operator>(F16 x, F16 y) { return {x.a > y.a, x.b > y.b}; }
inline M16 operator<=(F16 x, F16 y) { return {x.a <= y.a, x.b <= y.b}; }
inline F16 vsel(M16 m, F16 x, F16 y) { return {simd::select(m.a, x.a, y.a), simd::select(m.b, x.b, y.b)}; }
inline F16 vsqrt_(F16 x) { return {simd::sqrt(x.a), simd::sqrt(x.b)}; }
inline M16 vand(M16 x, M16 y) { return {x.a && y.a, x.b && y.b}; }

template <class T>
struct V3 {
  T x, y, z;
};
template <class T>
inline V3<T> operator-(const V3<T>& a, const V3<T>& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T>
inline V3<T> operator+(const V3<T>& a, const V3<T>& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T>
inline V3<T> operator*(const T& s, const V3<T>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <class T>
inline T dot(const V3<T>& a, const V3<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T>
inline V3<T> cross(const V3<T>& a, const V3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Particle storage, float SoA, indexed by slot (OptimizedSimulation::slot_of_: each body's
// particles in world order, with room between bodies, kSlotGap).
struct Particles {
  std::vector<float> x, y, z, px, py, pz, vx, vy, vz, w;
  // The positions during the sweeps, (x, y, z, 0) per particle: each body's in a region of its own
  // (Body::q_start), starting on a cache line and followed by a line of its own for the body's
  // dummy particle, so that two bodies swept at once on two cores share no cache line of it
  // (adjacent bodies did: a body's last particles and the next one's first, and one dummy for
  // all). BM_XpbdOptimized/2, A/B alternated twice, medians of 5: 0.178 / 0.172 → 0.152 / 0.150
  // ms; /4 0.221 / 0.220 → 0.210 / 0.210; /1 and /10 unchanged. The same bits (addresses only).
  // The bodies' regions are now also apart by the room of kQGap.
  std::vector<float> q;
  std::size_t q_align = 0;  // floats from q.data() to the first 64-byte boundary
  float* q_at(std::size_t particle) { return q.data() + q_align + 4 * particle; }
};

// Loads lane values of the particles at q offsets off[0..L) into T (L = 1, 8 or 16). The sweeps
// read and write positions in q, 4 floats per particle (x, y, z, 0), so that 8 particles load as 8
// vector loads and a transpose, and their corrected positions store back the same way
// (simd::gather3, simd::scatter3).
template <class T>
struct Lanes;
template <>
struct Lanes<float> {
  static V3<float> pos(const float* q, const int* i) {
    const float* a = q + i[0];
    return {a[0], a[1], a[2]};
  }
  static float load(const float* a) { return a[0]; }
  static void store(float v, float* a) { a[0] = v; }
  static void set(float* q, const int* i, const V3<float>& v) {
    float* a = q + i[0];
    a[0] = v.x;
    a[1] = v.y;
    a[2] = v.z;
  }
};
template <>
struct Lanes<F8> {
  [[gnu::always_inline]] static V3<F8> pos(const float* q, const int* i) {
    V3<F8> r;
    simd::gather3(q, i, &r.x, &r.y, &r.z);
    return r;
  }
  static F8 load(const float* a) { return F8::load(a); }
  static void store(F8 v, float* a) { v.store(a); }
  static void set(float* q, const int* i, const V3<F8>& v) { simd::scatter3(q, i, v.x, v.y, v.z); }
};
template <>
struct Lanes<F16> {
  [[gnu::always_inline]] static V3<F16> pos(const float* q, const int* i) {
    V3<F16> r;
    simd::gather3(q, i, &r.x.a, &r.y.a, &r.z.a);
    simd::gather3(q, i + kLanes, &r.x.b, &r.y.b, &r.z.b);
    return r;
  }
  static F16 load(const float* a) { return {F8::load(a), F8::load(a + kLanes)}; }
  static void store(F16 v, float* a) {
    v.a.store(a);
    v.b.store(a + kLanes);
  }
  static void set(float* q, const int* i, const V3<F16>& v) {
    simd::scatter3(q, i, v.x.a, v.y.a, v.z.a);
    simd::scatter3(q, i + kLanes, v.x.b, v.y.b, v.z.b);
  }
};

// Constraint data of one body, in colour order, SoA. The particles are given by their offsets in
// the sweeps' positions q (4 × the particle's index: simd::gather3).
struct EdgeSoA {
  std::vector<int> a, b;
  std::vector<float> rest, alpha, lambda;
  std::vector<float> wa, wb;  // the particles' inverse masses, copied per constraint (constant)
  std::vector<int> starts;
  // Inversion recovery (reference/xpbd/xpbd.cpp, step 2b): the α / h² of every edge as built,
  // and whether `alpha` now holds softened values for the edges of inverted tets.
  std::vector<float> alpha_base;
  bool any_softened = false;
  // 1 / (w_a + w_b + α̃) (0 where that is 0): the constraint's denominator, |∇C|² being 1, taken
  // once a substep's α̃ is known (set_denominators) instead of in every sweep.
  std::vector<float> inv_denom;
  // 8 at a time (a lane's 1 / d where d ≤ 0 is selected away: the same bits).
  void set_denominators() {
    inv_denom.resize(alpha.size());
    std::size_t k = 0;
    for (; k + kLanes <= alpha.size(); k += kLanes) {
      const F8 d = (F8::load(&wa[k]) + F8::load(&wb[k])) + F8::load(&alpha[k]);
      simd::select(d > F8(0.0f), F8(1.0f) / d, F8(0.0f)).store(&inv_denom[k]);
    }
    for (; k < alpha.size(); ++k) {
      const float d = wa[k] + wb[k] + alpha[k];
      inv_denom[k] = d > 0.0f ? 1.0f / d : 0.0f;
    }
  }
};
struct TetSoA {
  std::vector<int> i0, i1, i2, i3;
  std::vector<float> w[4];  // the corners' inverse masses, copied per constraint (constant)
  std::vector<float> rest, alpha, lambda, lambda2;  // volume: λ; Neo-Hookean: λ_D, λ_H
  std::vector<float> mu, lam;                       // Neo-Hookean (0: a volume constraint)
  std::vector<float> dm[9];                         // D_m⁻¹, row-major
  std::vector<int> starts;
  // Inversion recovery: 1 where the tet's last volume projection saw V ≤ 0 (0 for Neo-Hookean and
  // padding tets), and the slots in EdgeSoA of its six edges (−1: none).
  std::vector<float> inverted;
  std::vector<std::array<int, 6>> edge_slot;
  bool any_nh = false, any_volume = false;
};

// Distance constraints k .. k+L of one colour (reference solve_distance and project). `first`: the
// substep's first sweep, where λ is 0 (it is not loaded; the store sets it for the next sweeps).
template <class T>
[[gnu::always_inline]] inline void solve_edges(float* p, EdgeSoA& e, std::size_t k, bool first) {
  const int* ia = &e.a[k];
  const int* ib = &e.b[k];
  const V3<T> xa = Lanes<T>::pos(p, ia), xb = Lanes<T>::pos(p, ib);
  const T wa = Lanes<T>::load(&e.wa[k]), wb = Lanes<T>::load(&e.wb[k]);
  const T l0 = Lanes<T>::load(&e.rest[k]);
  const V3<T> d = xa - xb;
  const T l = vsqrt_(dot(d, d));
  const auto has_direction = l > T(1e-12f) * l0;  // coincident particles: skipped
  const T safe_l = vsel(has_direction, l, T(1.0f));
  const T inv_l = T(1.0f) / safe_l;
  const V3<T> n{d.x * inv_l, d.y * inv_l, d.z * inv_l};
  const T C = l - l0;
  const T alpha_tilde = Lanes<T>::load(&e.alpha[k]);  // α / h², precomputed
  const T lambda = first ? T(0.0f) : Lanes<T>::load(&e.lambda[k]);
  const T dl = vsel(has_direction, (-C - alpha_tilde * lambda) * Lanes<T>::load(&e.inv_denom[k]), T(0.0f));
  Lanes<T>::store(lambda + dl, &e.lambda[k]);
  Lanes<T>::set(p, ia, xa + (wa * dl) * n);
  Lanes<T>::set(p, ib, xb + (T(0.0f) - wb * dl) * n);
}

// Tet constraints of one colour: the volume constraint (reference solve_volume) or the
// Neo-Hookean pair solved together (reference solve_neo_hookean).
template <class T>
[[gnu::always_inline]] inline void solve_volume(float* p, TetSoA& t, std::size_t k, bool first) {
  const int* idx[4] = {&t.i0[k], &t.i1[k], &t.i2[k], &t.i3[k]};
  const V3<T> x[4] = {Lanes<T>::pos(p, idx[0]), Lanes<T>::pos(p, idx[1]), Lanes<T>::pos(p, idx[2]),
                      Lanes<T>::pos(p, idx[3])};
  const V3<T>&x0 = x[0], &x1 = x[1], &x2 = x[2], &x3 = x[3];
  V3<T> g[4];
  const T sixth = T(1.0f / 6.0f);
  g[1] = sixth * cross(x2 - x0, x3 - x0);
  g[2] = sixth * cross(x3 - x0, x1 - x0);
  g[3] = sixth * cross(x1 - x0, x2 - x0);
  g[0] = V3<T>{T(0.0f) - (g[1].x + g[2].x + g[3].x), T(0.0f) - (g[1].y + g[2].y + g[3].y),
               T(0.0f) - (g[1].z + g[2].z + g[3].z)};
  const T V = dot(g[3], x3 - x0);  // (1/6) (x1 − x0) × (x2 − x0) · (x3 − x0)
  T w[4], wg[4];
  for (int c = 0; c < 4; ++c) {
    w[c] = Lanes<T>::load(&t.w[c][k]);
    wg[c] = w[c] * dot(g[c], g[c]);
  }
  const T alpha_tilde = Lanes<T>::load(&t.alpha[k]);
  const T denom = ((wg[0] + wg[1]) + (wg[2] + wg[3])) + alpha_tilde;  // as a tree (measured no faster than in a row)
  const auto active = denom > T(0.0f);
  const T lambda = first ? T(0.0f) : Lanes<T>::load(&t.lambda[k]);
  const T C = V - Lanes<T>::load(&t.rest[k]);
  const T dl = vsel(active, (-C - alpha_tilde * lambda) / vsel(active, denom, T(1.0f)), T(0.0f));
  Lanes<T>::store(lambda + dl, &t.lambda[k]);
  Lanes<T>::store(vsel(vand(active, V <= T(0.0f)), T(1.0f), T(0.0f)), &t.inverted[k]);
  for (int c = 0; c < 4; ++c) Lanes<T>::set(p, idx[c], x[c] + (w[c] * dl) * g[c]);
}

template <class T>
[[gnu::always_inline]] inline void solve_neo_hookean(float* p, TetSoA& t, std::size_t k, float inv_h2, bool first) {
  const int* idx[4] = {&t.i0[k], &t.i1[k], &t.i2[k], &t.i3[k]};
  const V3<T> x[4] = {Lanes<T>::pos(p, idx[0]), Lanes<T>::pos(p, idx[1]), Lanes<T>::pos(p, idx[2]),
                      Lanes<T>::pos(p, idx[3])};
  const V3<T> e[3] = {x[1] - x[0], x[2] - x[0], x[3] - x[0]};
  T Dm[9];  // D_m⁻¹ row-major
  for (int r = 0; r < 9; ++r) Dm[r] = Lanes<T>::load(&t.dm[r][k]);
  // F = D_s D_m⁻¹: column j of F = Σ_k e_k Dm(k, j).
  V3<T> f[3];
  for (int j = 0; j < 3; ++j) f[j] = Dm[0 * 3 + j] * e[0] + Dm[1 * 3 + j] * e[1] + Dm[2 * 3 + j] * e[2];
  const T CD = vsqrt_(dot(f[0], f[0]) + dot(f[1], f[1]) + dot(f[2], f[2]));
  const V3<T> cof[3] = {cross(f[1], f[2]), cross(f[2], f[0]), cross(f[0], f[1])};
  const T mu = Lanes<T>::load(&t.mu[k]), lam = Lanes<T>::load(&t.lam[k]), V0 = Lanes<T>::load(&t.rest[k]);
  const T CH = dot(f[0], cof[0]) - (T(1.0f) + mu / lam);
  const auto has_gradient = CD > T(0.0f);
  const T inv_CD = T(1.0f) / vsel(has_gradient, CD, T(1.0f));
  // Position gradients: column j of (∂C/∂F) D_m⁻ᵀ is Σ_i m_i Dm(j, i) for x_{j+1}; x0 gets minus the sum.
  V3<T> gD[4], gH[4];
  for (int j = 0; j < 3; ++j) {
    gD[j + 1] = inv_CD * (Dm[j * 3 + 0] * f[0] + Dm[j * 3 + 1] * f[1] + Dm[j * 3 + 2] * f[2]);
    gH[j + 1] = Dm[j * 3 + 0] * cof[0] + Dm[j * 3 + 1] * cof[1] + Dm[j * 3 + 2] * cof[2];
  }
  const V3<T> zero{T(0.0f), T(0.0f), T(0.0f)};
  gD[0] = zero - (gD[1] + gD[2] + gD[3]);
  gH[0] = zero - (gH[1] + gH[2] + gH[3]);
  const T aD = T(inv_h2) / (mu * V0), aH = T(inv_h2) / (lam * V0);
  T A = aD, B = T(0.0f), D = aH, w[4];
  for (int c = 0; c < 4; ++c) {
    w[c] = Lanes<T>::load(&t.w[c][k]);
    A = A + w[c] * dot(gD[c], gD[c]);
    B = B + w[c] * dot(gD[c], gH[c]);
    D = D + w[c] * dot(gH[c], gH[c]);
  }
  const T lD = first ? T(0.0f) : Lanes<T>::load(&t.lambda[k]), lH = first ? T(0.0f) : Lanes<T>::load(&t.lambda2[k]);
  const T rD = T(0.0f) - CD - aD * lD, rH = T(0.0f) - CH - aH * lH;
  const T det = A * D - B * B;
  const auto active = vand(has_gradient, det > T(0.0f));
  const T safe = vsel(active, det, T(1.0f));
  const T dD = vsel(active, (D * rD - B * rH) / safe, T(0.0f)), dH = vsel(active, (A * rH - B * rD) / safe, T(0.0f));
  Lanes<T>::store(lD + dD, &t.lambda[k]);
  Lanes<T>::store(lH + dH, &t.lambda2[k]);
  for (int c = 0; c < 4; ++c) Lanes<T>::set(p, idx[c], x[c] + (w[c] * dD * gD[c] + w[c] * dH * gH[c]));
}

// Runs `kernel<T>(k)` over [begin, end) of one colour: groups of 8 lanes, then single lanes; a big
// colour (2048 or more) is split over threads in blocks of 512 (the constraints are independent, so the split
// changes no bit).
template <class F16Kernel, class F8Kernel, class F1Kernel>
[[gnu::always_inline]] inline void for_colour(std::size_t begin, std::size_t end, F16Kernel&& k16, F8Kernel&& k8, F1Kernel&& k1) {
  constexpr std::size_t kBlock = 512, kParallel = 2048;
  auto run = [&](std::size_t b, std::size_t e) __attribute__((always_inline)) {
    std::size_t k = b;
    for (; k + 2 * kLanes <= e; k += 2 * kLanes) k16(k);
    for (; k + kLanes <= e; k += kLanes) k8(k);
    for (; k < e; ++k) k1(k);
  };
  if (end - begin < kParallel) {
    run(begin, end);
    return;
  }
  const std::size_t blocks = (end - begin + kBlock - 1) / kBlock;
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t i) {
    run(begin + i * kBlock, std::min(end, begin + (i + 1) * kBlock));
  });
}

// One sweep of a body's constraints over its positions q: the edge colours in order, then the tet
// colours. Compiled twice: as the rest of this file (AVX2), and, with GCC and AVX2, for x86-64-v4
// (AVX-512), whose 32 vector registers hold the two groups of an F16 without spilling; the
// simulation takes the second where the CPU has it (OptimizedXpbdOptions::avx512). Both do the
// same F8 operations, with no FMA (-ffp-contract=off), so they give the same bits (test
// XpbdTwin.SameBitsWithOrWithoutAvx512).
[[gnu::always_inline]] inline void solve_colours_body(float* q, EdgeSoA& edges, TetSoA& tets, float inv_h2, bool first) {
  for (std::size_t c = 0; c + 1 < edges.starts.size(); ++c)
    for_colour(static_cast<std::size_t>(edges.starts[c]), static_cast<std::size_t>(edges.starts[c + 1]),
               [&](std::size_t k) __attribute__((always_inline)) { solve_edges<F16>(q, edges, k, first); },
               [&](std::size_t k) __attribute__((always_inline)) { solve_edges<F8>(q, edges, k, first); },
               [&](std::size_t k) __attribute__((always_inline)) { solve_edges<float>(q, edges, k, first); });
  for (std::size_t c = 0; c + 1 < tets.starts.size(); ++c) {
    const auto tb = static_cast<std::size_t>(tets.starts[c]), te = static_cast<std::size_t>(tets.starts[c + 1]);
    if (tets.any_nh)
      for_colour(tb, te, [&](std::size_t k) __attribute__((always_inline)) { solve_neo_hookean<F16>(q, tets, k, inv_h2, first); },
                 [&](std::size_t k) __attribute__((always_inline)) { solve_neo_hookean<F8>(q, tets, k, inv_h2, first); },
                 [&](std::size_t k) __attribute__((always_inline)) { solve_neo_hookean<float>(q, tets, k, inv_h2, first); });
    else
      for_colour(tb, te, [&](std::size_t k) __attribute__((always_inline)) { solve_volume<F16>(q, tets, k, first); },
                 [&](std::size_t k) __attribute__((always_inline)) { solve_volume<F8>(q, tets, k, first); },
                 [&](std::size_t k) __attribute__((always_inline)) { solve_volume<float>(q, tets, k, first); });
  }
}
void solve_colours(float* q, EdgeSoA& edges, TetSoA& tets, float inv_h2, bool first) {
  solve_colours_body(q, edges, tets, inv_h2, first);
}
#if SOFTMARCH_SIMD_AVX2 && defined(__GNUC__) && !defined(__clang__)
constexpr bool kHaveAvx512Build = true;
[[gnu::target("arch=x86-64-v4")]] void solve_colours_avx512(float* q, EdgeSoA& edges, TetSoA& tets, float inv_h2, bool first) {
  solve_colours_body(q, edges, tets, inv_h2, first);
}
bool cpu_has_avx512() { return __builtin_cpu_supports("x86-64-v4") != 0; }
#else
constexpr bool kHaveAvx512Build = false;
void solve_colours_avx512(float* q, EdgeSoA& edges, TetSoA& tets, float inv_h2, bool first) {
  solve_colours_body(q, edges, tets, inv_h2, first);
}
bool cpu_has_avx512() { return false; }
#endif

// On cache lines of its own: the task that steps a body writes its fields (in_contact, the scratch
// lists) while another reads its neighbour's (measured alone, no change: BM_XpbdOptimized/2 0.151
// / 0.151 ms; kept as it costs nothing).
struct alignas(64) Body {
  int index = 0;  // in the world's bodies
  // Its particles' slots in the per-particle arrays, [v_begin, v_end), and the world index of its
  // first particle less v_begin: world index = slot − shift (OptimizedSimulation::slot_of_).
  int v_begin = 0, v_end = 0, shift = 0;
  std::size_t q_start = 0;  // its region in the sweeps' q, in particles (Particles::q)
  // The body's origin (world, m): its particles' float positions are held relative to it
  // (world = o + x), so their rounding is that of the body's size, not of its distance from the
  // world's origin. A multiple of kOriginGrid, moved by one at a frame's start when the body has
  // drifted from it by more than its own size (recentre).
  double ox = 0, oy = 0, oz = 0;
  float ground = 0;  // the ground's height relative to oy
  int calm_frames = 0;   // frames in a row with every particle slower than physics.sleep_speed
  bool asleep = false;
  float mu_s = 0, mu_d = 0;
  // The body's particles on a moving pin's path (world.pin_motions): set at each predict's end to
  // the path's point, in double, rounded relative to the origin. A body with any never sleeps.
  struct Driven {
    int particle, motion;
    Vec3d x0;  // its position at t = 0
  };
  std::vector<Driven> driven;
  bool attached = false;  // in an attachment (world.attachments), either side: it sleeps and wakes with its tie group
  EdgeSoA edges;
  TetSoA tets;
  // sdf_collisions' scratch, kept so that a sweep allocates nothing: the SDF parts near the
  // body (their boxes and closed forms relative to its origin) and its particles near them.
  struct NearPart {
    int part;
    float lo[3], hi[3];  // the part's culling box, relative to the body's origin, rounded outward
    float a, b, c, r;    // sphere or plane: the closed form's constants relative to the origin
    int code;            // a compiled program: its code relative to the origin, in `codes`
  };
  std::vector<NearPart> near_parts;
  // The parts that have been near the body since its origin last moved, as near_part made them
  // (dropped when the origin moves), and the compiled ones' code relative to the origin
  // (SdfProgram::relative_to; `world`: the code reads world points).
  std::vector<NearPart> local_parts;
  struct RelativeCode {
    int part;
    bool world;
    std::vector<Instr> code;
  };
  std::vector<RelativeCode> codes;
  std::vector<int> near_particles;
  // The particles in contact with the ground or the SDF world in this substep (active_), in the
  // order they first touched: the contact state to clear, and kinetic friction's particles.
  std::vector<int> in_contact;
};

class OptimizedSimulation final : public Simulation {
 public:
  OptimizedSimulation(const SoftBodyWorld& w, const OptimizedXpbdOptions& opts);
  void step_frame() override;
  SimState state() const override;

 private:
  void step_body(Body& b);
  // One substep in two halves: the positions (predict, the sweeps with ground and SDF collisions);
  // then velocities, the contact velocity pass and damping. The positions: begin_substep (predict,
  // λ and contacts cleared), `iterations` sweeps, end_sweeps (kinetic friction); an island runs
  // the body pass after each sweep (step_island).
  void substep_positions(Body& b, int s);
  void begin_substep(Body& b, int s);  // s: the substep's index in the frame
  void sweep(Body& b, bool first);
  void end_sweeps(Body& b);
  void substep_velocities(Body& b);
  static void soften_inverted(Body& b);
  void collisions(Body& b);
  void sdf_collisions(Body& b);
  void contact(Body& b, std::size_t i, float nx, float ny, float nz, float depth, float& own, std::array<float, 3>& F);
  void static_friction(const Body& b, std::size_t i, float nx, float ny, float nz, float own, std::array<float, 3>& F);
  void kinetic_friction(const Body& b);
  // The bodies that may touch another in this frame, grouped into islands: the connected
  // components of the may-meet graph, each ascending, in the order of their first body (none
  // without body contacts; a body that can meet no other is in none).
  // Also sets grown_ to every body's grown box.
  std::vector<std::vector<int>> islands_that_may_meet();
  // While islands step apart (watch_escape_): the grown boxes of this frame, and whether a body's
  // box left its own (a push or a constraint moved it farther than the growth allows), after which
  // the frame is stepped again with every body in lockstep (step_frame).
  std::vector<Aabb> grown_;
  bool watch_escape_ = false;
  std::atomic<bool> escaped_{false};
  // The frame's start, kept while watch_escape_: positions, velocities, and per body what a frame
  // carries to the next (the inversion flags, the softened edges' flag, sleep).
  struct Kept {
    std::vector<float> x, y, z, vx, vy, vz;
    struct PerBody {
      std::vector<float> inverted;
      bool any_softened = false, asleep = false;
      int calm_frames = 0;
    };
    std::vector<PerBody> bodies;
  } kept_;
  void note_escape(const Body& b, const Aabb& box);
  void note_escape(const Body& b);
  // One frame of an island, substep by substep with the body pass after each sweep.
  void step_island(const std::vector<int>& island, bool helped);
  // The islands with the bodies that attachments tie together joined (and any such bodies that are
  // in none joined into one), in the order of their first body.
  void join_attached(std::vector<std::vector<int>>& islands) const;
  // The reference's step 3c on the island's attachments, in the world's order, in double in the
  // contact frame (each attachment's five particles converted from float and rounded back).
  void attachment_pass(const std::vector<int>& island, bool first_sweep);
  struct Tie {  // an attachment (core/xpbd.h), with its particles' bodies and inverse masses
    int p, body_p, body_q;  // p and corner: slots
    std::array<int, 4> corner;
    std::array<double, 4> weight, w_corner;
    double w_p, compliance;
  };
  std::vector<Tie> ties_;
  std::vector<Vec3d> lambda_tie_;
  // The bodies the attachments tie together (the connected components, each ascending, in the order
  // of their first body), and each body's component (−1: tied to none). A group sleeps when all its
  // bodies have been calm for sleep_frames frames and wakes as one: a tie between a sleeping body
  // and a stepped one would move a body the frame does not step.
  std::vector<std::vector<int>> tie_groups_;
  std::vector<int> tie_group_of_;
  // Wakes the tie groups of the listed bodies that a contact woke (after the body pass, so that a
  // pass's parallel pairs touch only their own two bodies).
  void wake_tie_groups(const std::vector<int>& which);
  // The reference's body pass over the listed bodies (ascending), once; `last_pass` after the
  // substep's last sweep (kinetic friction).
  void body_contact_pass(const std::vector<int>& which, bool last_pass);
  // Per body a: the contacts of its vertices with body b over the substep's passes (the rule's
  // held contacts), held_[a][b]. Only the task that steps a's island touches them.
  std::vector<std::map<int, ref::BodyContacts::HeldList>> held_;
  const Physics ph_;
  const float h_;
  Particles p_;
  std::vector<int> slot_of_;  // world particle index -> its slot in p_ and the per-particle arrays below
  std::vector<Body> bodies_;
  // Contacts, per particle.
  std::vector<char> active_, touched_;
  std::vector<float> nx_, ny_, nz_, depth_;
  std::vector<float> ground_depth_, sdf_depth_;  // per contact, accumulated over the sweeps (static friction)
  // The static friction's correction so far in the substep, per contact (the reference's F).
  std::vector<std::array<float, 3>> ground_friction_, sdf_friction_;
  std::vector<float> sdf_nx_, sdf_ny_, sdf_nz_;  // the SDF contact's last normal
  std::vector<char> sdf_hit_;                    // an SDF contact in this sweep
  // The SDF world in parts: its objects (union_objects: the nodes below plain unions,
  // recursively), each its own program with its bounding box, so a body evaluates only the parts
  // near it.
  struct SdfPart {
    enum class Form { Program, Sphere, Plane } form = Form::Program;
    std::unique_ptr<SdfProgram> program;  // Form::Program
    Aabb box;
    // Sphere: centre (a, b, c) and radius r, world units. Plane: the world normal (a, b, c) and
    // offset r, so f = (a, b, c)·x − r. In double: a body takes them relative to its origin.
    double a = 0, b = 0, c = 0, r = 0;
  };
  // Part k of the SDF world near body b: its culling box and closed form (or code) relative to
  // b's origin.
  Body::NearPart near_part(Body& b, int k) const;
  // Distances at 8 particles of b, X, Y, Z relative to its origin (Xw, Yw, Zw: the same in world
  // coordinates, for a compiled program's primitives that have no transform of their own).
  void distance8(const Body& b, const Body::NearPart& np, const float* X, const float* Y, const float* Z, const float* Xw,
                 const float* Yw, const float* Zw, float* out) const;
  // World positions: the body's origin plus its float ones.
  Vec3d world(const Body& b, std::size_t i) const { return Vec3d(b.ox + double{p_.x[i]}, b.oy + double{p_.y[i]}, b.oz + double{p_.z[i]}); }
  // The contact frame: world positions less O_, the first body's first origin. The body pass, its
  // search and the islands' boxes work in it (double), so that a world moved by a multiple of
  // kOriginGrid gives them the same numbers, and the same bits (TranslatedWorldStepsTheSameBits):
  // a body's origin less O_ is exact, and so is its sum with a float position of its size.
  Vec3d O_ = Vec3d::Zero();
  Vec3d offset(const Body& b) const { return Vec3d(b.ox - O_.x(), b.oy - O_.y(), b.oz - O_.z()); }
  Vec3d framed(const Body& b, float x, float y, float z) const {
    return Vec3d((b.ox - O_.x()) + double{x}, (b.oy - O_.y()) + double{y}, (b.oz - O_.z()) + double{z});
  }
  Vec3d framed(const Body& b, std::size_t i) const { return framed(b, p_.x[i], p_.y[i], p_.z[i]); }
  // Sets b's origin to o (multiples of kOriginGrid) and its positions to x − o, x its positions in
  // the world (x_world: double, or null for its float ones moved from the old origin).
  void set_origin(Body& b, const Vec3d& o, const std::vector<Vec3d>* x_world);
  // At a frame's start: a body whose box centre has drifted from its origin by more than its box's
  // largest half-extent takes the centre (rounded to kOriginGrid) as its origin.
  void recentre(Body& b);
  // The box of b's float positions (relative to its origin), 8 particles at a time; min and max
  // are exact, so it is the box one particle at a time would give (a NaN is skipped; *nan, when
  // given, says whether there was one).
  void float_box(const Body& b, float blo[3], float bhi[3], bool* nan = nullptr) const;
  // The box of b's positions in the contact frame, as extending an Aabb by framed(b, i) for each
  // of its particles gives it: framed adds the exact double of a float to the body's offset, and
  // a rounded sum is monotone in its addend, so the box of the framed positions is the framed box
  // of the float positions (float_box; the same numbers, a bound of zero's sign aside, which the
  // pass only compares and subtracts from). Where a position is NaN, the particles one by one.
  Aabb framed_box(const Body& b) const;
  // Whether region (in the contact frame) contains framed(b, ·) of one of the particles (world
  // indices): the particles are first tested in float against the region relative to b's offset,
  // widened by 1e-6 of its coordinates' size (detail::float_interval_of_sum: more than the float
  // and double roundings between the two tests), and those inside then by region.contains itself.
  bool any_vertex_in(const Body& b, const std::vector<int>& particles, const Aabb& region) const;
  // out[i − b.shift] = framed(b, x[i], y[i], z[i]) for the body's slots i (out world-indexed), 4
  // particles at a time with AVX2: the same additions of the same doubles.
  void framed_positions(const Body& b, const float* x, const float* y, const float* z, Vec3d* out) const;
  // After a push: b's float positions from xd_ (rounded to float relative to its offset), and xd_
  // set to their framed values, so that the two stay equal; 4 particles at a time with AVX2 (the
  // same subtraction, rounding and addition).
  void store_framed(const Body& b);
  bool cull_sdf_ = true;
  bool avx512_ = false;  // the sweeps' AVX-512 build (solve_colours_avx512)
  bool lockstep_all_ = false;
  bool reference_contact_search_ = false;
  std::optional<ref::BodyContacts> body_contacts_;  // with two bodies or more
  std::optional<ContactSearch> contact_search_;     // the same contacts, found faster
  std::vector<Vec3d> xd_;                           // double positions for the contact pass
  std::vector<Vec3d> xpd_;                          // and the substep's start positions (friction)
  std::vector<double> wd_;
  std::vector<char> loaded_;  // per body: xd_ and xpd_ hold its positions in this contact pass
  std::vector<SdfPart> sdf_parts_;
  bool has_sdf_ = false;
  float sdf_inv_L_ = 1;
  int contacts_ = 0;
  std::vector<PinMotion> pin_motions_;
  long long frames_done_ = 0;  // the moving pins' time: (frames_done_ · substeps + s + 1) · h
};

Body::NearPart OptimizedSimulation::near_part(Body& b, int k) const {
  for (const Body::NearPart& made : b.local_parts)
    if (made.part == k) return made;
  const SdfPart& part = sdf_parts_[static_cast<std::size_t>(k)];
  Body::NearPart np{};
  np.part = k;
  np.code = -1;
  const double o[3] = {b.ox, b.oy, b.oz};
  for (int j = 0; j < 3; ++j) {  // the box grown by the 2 mm culling slack, rounded outward
    np.lo[j] = std::nextafter(static_cast<float>(part.box.lo[j] - 2e-3 - o[j]), -kInfF);
    np.hi[j] = std::nextafter(static_cast<float>(part.box.hi[j] + 2e-3 - o[j]), kInfF);
  }
  if (part.form == SdfPart::Form::Sphere) {  // |x − c| − r with x and c relative to the origin
    np.a = static_cast<float>(part.a - b.ox);
    np.b = static_cast<float>(part.b - b.oy);
    np.c = static_cast<float>(part.c - b.oz);
    np.r = static_cast<float>(part.r);
  } else if (part.form == SdfPart::Form::Plane) {  // n·(o + x) − r = n·x − (r − n·o)
    np.a = static_cast<float>(part.a);
    np.b = static_cast<float>(part.b);
    np.c = static_cast<float>(part.c);
    np.r = static_cast<float>(part.r - (part.a * b.ox + part.b * b.oy + part.c * b.oz));
  } else {
    Body::RelativeCode rc{k, false, {}};
    rc.code = part.program->relative_to(o, &rc.world);
    np.code = static_cast<int>(b.codes.size());
    b.codes.push_back(std::move(rc));
  }
  b.local_parts.push_back(np);
  return np;
}

void OptimizedSimulation::distance8(const Body& b, const Body::NearPart& np, const float* X, const float* Y, const float* Z,
                                    const float* Xw, const float* Yw, const float* Zw, float* out) const {
  switch (sdf_parts_[static_cast<std::size_t>(np.part)].form) {
    case SdfPart::Form::Program:
      sdf_parts_[static_cast<std::size_t>(np.part)].program->distance8(b.codes[static_cast<std::size_t>(np.code)].code, X, Y, Z, Xw,
                                                                       Yw, Zw, out);
      return;
    case SdfPart::Form::Sphere: {  // 8 lanes of the same float operations (IEEE square root)
      const F8 dx = F8::load(X) - F8(np.a), dy = F8::load(Y) - F8(np.b), dz = F8::load(Z) - F8(np.c);
      (simd::sqrt(dx * dx + dy * dy + dz * dz) - F8(np.r)).store(out);
      return;
    }
    case SdfPart::Form::Plane:
      (F8(np.a) * F8::load(X) + F8(np.b) * F8::load(Y) + F8(np.c) * F8::load(Z) - F8(np.r)).store(out);
      return;
  }
}

// The float twin holds the world in float: every number it takes must be a float (finite, and
// where it divides or is divided by, normal: [1.2e-38, 3.4e38]). A world that is not is refused
// with what and where, rather than stepped with an infinity, a zero or a flushed inverse mass (a
// density of 1e308 kg/m^3 would make every particle pinned). The reference takes it in double.
void check_float_range(const SoftBodyWorld& w) {
  constexpr double kMax = std::numeric_limits<float>::max(), kMin = std::numeric_limits<float>::min();
  auto finite = [&](double v) { return std::isfinite(v) && std::abs(v) <= kMax; };
  auto normal = [&](double v) { return finite(v) && std::abs(v) >= kMin; };
  const std::vector<SoftBodyRange> ranges = body_ranges(w);
  auto body_of = [&](int i, int SoftBodyRange::*begin, int SoftBodyRange::*end) {
    for (std::size_t b = 0; b < ranges.size(); ++b)
      if (i >= ranges[b].*begin && i < ranges[b].*end) return static_cast<int>(b);
    return -1;
  };
  auto refuse = [&](const std::string& what, double v) {
    char num[32];
    std::snprintf(num, sizeof num, "%.3g", v);
    throw std::invalid_argument("optimized xpbd works in float: " + what + " is " + num +
                                ", which a float cannot hold (finite, normal where it divides: 1.2e-38 to 3.4e38); the reference backend takes it in double");
  };
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    const std::string who = "particle " + std::to_string(i) + " of body " +
                            std::to_string(body_of(static_cast<int>(i), &SoftBodyRange::vertex_begin, &SoftBodyRange::vertex_end));
    for (int k = 0; k < 3; ++k) {
      if (!finite(w.x[i][k])) refuse("the position of " + who, w.x[i][k]);
      if (!finite(w.v[i][k])) refuse("the velocity of " + who, w.v[i][k]);
    }
    if (w.inv_mass[i] != 0 && !normal(w.inv_mass[i])) refuse("the inverse mass of " + who, w.inv_mass[i]);
  }
  const double h = w.physics.dt / w.physics.substeps;
  if (!normal(h)) refuse("the substep dt / substeps", h);
  if (!normal(1 / (h * h))) refuse("1 / h^2, h the substep dt / substeps,", 1 / (h * h));
  for (std::size_t e = 0; e < w.edges.size(); ++e) {
    if (w.edge_compliance[e] < 0) continue;
    const std::string who = "edge " + std::to_string(e) + " of body " +
                            std::to_string(body_of(static_cast<int>(e), &SoftBodyRange::edge_begin, &SoftBodyRange::edge_end));
    if (!normal(w.edge_rest[e])) refuse("the rest length of " + who, w.edge_rest[e]);
    if (!finite(w.edge_compliance[e] / (h * h))) refuse("the compliance over h^2 of " + who, w.edge_compliance[e] / (h * h));
  }
  for (std::size_t t = 0; t < w.tets.size(); ++t) {
    const std::string who = "tet " + std::to_string(t) + " of body " +
                            std::to_string(body_of(static_cast<int>(t), &SoftBodyRange::tet_begin, &SoftBodyRange::tet_end));
    if (!normal(w.tet_rest_volume[t])) refuse("the rest volume of " + who, w.tet_rest_volume[t]);
    if (w.volume_compliance[t] > 0 && !finite(w.volume_compliance[t] / (h * h)))
      refuse("the volume compliance over h^2 of " + who, w.volume_compliance[t] / (h * h));
    if (w.nh_mu[t] > 0) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          if (!finite(w.tet_inv_rest[t](r, c))) refuse("the inverse rest shape of " + who, w.tet_inv_rest[t](r, c));
      if (!normal(w.nh_mu[t])) refuse("the Lame parameter mu of " + who, w.nh_mu[t]);
      if (!normal(w.nh_lambda[t])) refuse("the Lame parameter lambda + mu of " + who, w.nh_lambda[t]);
      // The pair's compliances over h^2, 1 / (mu V0 h^2) and 1 / ((lambda + mu) V0 h^2).
      const double a_dev = 1 / (w.nh_mu[t] * w.tet_rest_volume[t] * h * h), a_hyd = 1 / (w.nh_lambda[t] * w.tet_rest_volume[t] * h * h);
      if (!normal(a_dev)) refuse("the deviatoric compliance over h^2 of " + who, a_dev);
      if (!normal(a_hyd)) refuse("the hydrostatic compliance over h^2 of " + who, a_hyd);
    }
  }
  // A keyframed pin goes where its keyframes put it: those points must be floats too.
  for (std::size_t m = 0; m < w.pin_motions.size(); ++m)
    for (std::size_t k = 0; k < w.pin_motions[m].keyframes.size(); ++k)
      for (int c = 0; c < 3; ++c) {
        const double v = w.pin_motions[m].centre[c] + w.pin_motions[m].keyframes[k].translate[c];
        if (!finite(v)) refuse("the centre + translation of keyframe " + std::to_string(k) + " of pin motion " + std::to_string(m), v);
      }
  for (int k = 0; k < 3; ++k)
    if (!finite(w.physics.gravity[k])) refuse("gravity", w.physics.gravity[k]);
  if (w.physics.ground_height && !finite(*w.physics.ground_height)) refuse("the ground height", *w.physics.ground_height);
  if (!finite(w.physics.damping)) refuse("the damping", w.physics.damping);
}

OptimizedSimulation::OptimizedSimulation(const SoftBodyWorld& w, const OptimizedXpbdOptions& opts)
    : ph_((check_float_range(w), w.physics)), h_(static_cast<float>(w.physics.dt / w.physics.substeps)), cull_sdf_(opts.cull_sdf),
      avx512_(opts.avx512 && avx512_sweeps_available()), lockstep_all_(opts.lockstep_all),
      reference_contact_search_(opts.reference_contact_search) {
  const std::size_t n = w.x.size();
  const std::vector<BodyOrder> orders = plan(w);
  // The per-particle arrays' slots: each body's particles in world order, then room (gap_for) before
  // the next body's, then any particle in no body (slot_of_).
  slot_of_.assign(n, -1);
  std::size_t n_slots = 0;
  for (std::size_t k = 0; k < orders.size(); ++k) {
    const BodyOrder& o = orders[k];
    for (int i = o.v_begin; i < o.v_end; ++i) slot_of_[static_cast<std::size_t>(i)] = static_cast<int>(n_slots++);
    n_slots += gap_for(static_cast<std::size_t>(o.v_end - o.v_begin), kSlotGap);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (slot_of_[i] < 0) slot_of_[i] = static_cast<int>(n_slots++);
  for (auto* a : {&p_.x, &p_.y, &p_.z, &p_.px, &p_.py, &p_.pz, &p_.vx, &p_.vy, &p_.vz, &p_.w}) a->assign(n_slots, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(slot_of_[i]);
    p_.x[k] = static_cast<float>(w.x[i].x());
    p_.y[k] = static_cast<float>(w.x[i].y());
    p_.z[k] = static_cast<float>(w.x[i].z());
    p_.vx[k] = static_cast<float>(w.v[i].x());
    p_.vy[k] = static_cast<float>(w.v[i].y());
    p_.vz[k] = static_cast<float>(w.v[i].z());
    p_.w[k] = static_cast<float>(w.inv_mass[i]);
  }
  // The sweeps' q (Particles::q): each body's region from a multiple of 4 particles (64 bytes),
  // its dummy on the line after its particles, the next body after the room gap_for leaves.
  std::vector<std::size_t> q_start(orders.size());
  std::size_t q_end = 0;
  for (std::size_t k = 0; k < orders.size(); ++k) {
    q_start[k] = q_end;
    const auto count = static_cast<std::size_t>(orders[k].v_end - orders[k].v_begin);
    q_end += (count + 3) / 4 * 4 + 4 + (k + 1 < orders.size() ? gap_for(count, kQGap) : 0);
  }
  if (std::max(n_slots, q_end) >= static_cast<std::size_t>(std::numeric_limits<int>::max() / 4))
    throw std::invalid_argument("optimized xpbd: " + std::to_string(n) + " particles: more than its int offsets address");
  p_.q.assign(4 * q_end + 16, 0.0f);
  p_.q_align = (64 - reinterpret_cast<std::uintptr_t>(p_.q.data()) % 64) % 64 / sizeof(float);
  active_.assign(n_slots, 0);
  touched_.assign(n, 0);  // world-indexed (the body pass writes it)
  nx_.assign(n_slots, 0);
  ny_.assign(n_slots, 0);
  nz_.assign(n_slots, 0);
  depth_.assign(n_slots, 0);
  ground_depth_.assign(n_slots, 0);
  sdf_depth_.assign(n_slots, 0);
  ground_friction_.assign(n_slots, {0, 0, 0});
  sdf_friction_.assign(n_slots, {0, 0, 0});
  sdf_nx_.assign(n_slots, 0);
  sdf_ny_.assign(n_slots, 0);
  sdf_nz_.assign(n_slots, 0);
  sdf_hit_.assign(n_slots, 0);
  const double h = w.physics.dt / w.physics.substeps;
  const std::vector<std::array<int, 6>> tet_edges = tet_edge_indices(w);
  // Each active edge's slot in its body's EdgeSoA (−1: inactive). One array for every body: a
  // body writes and reads only its own edges (its tets' edges are its own).
  std::vector<int> slot_of_edge(w.edges.size(), -1);
  for (const BodyOrder& o : orders) {
    Body b;
    b.v_begin = o.v_begin == o.v_end ? 0 : slot_of_[static_cast<std::size_t>(o.v_begin)];
    b.v_end = b.v_begin + (o.v_end - o.v_begin);
    b.shift = b.v_begin - o.v_begin;
    b.q_start = q_start[bodies_.size()];
    b.mu_s = static_cast<float>(o.mu_s);
    b.mu_d = static_cast<float>(o.mu_d);
    // A colour whose last group of 8 would have kPadFrom lanes or more is padded to a full
    // group with constraints on the body's dummy particle (inverse mass 0, at the origin of
    // q, on the line after the body's particles), which move nothing: their lanes cost less than
    // that many single-lane solves. The constraints name their particles by offsets in the
    // body's q region (4 × (particle − v_begin)).
    const int dummy = (o.v_end - o.v_begin + 3) / 4 * 4;
    const int local = o.v_begin;
    auto pad = [](std::size_t count) { return count % kLanes >= kPadFrom ? kLanes - count % kLanes : 0; };
    b.edges.starts.assign(1, 0);
    for (std::size_t c = 0; c + 1 < o.edge_starts.size(); ++c) {
      const auto cb = static_cast<std::size_t>(o.edge_starts[c]), ce = static_cast<std::size_t>(o.edge_starts[c + 1]);
      for (std::size_t k = cb; k < ce; ++k) {
        const auto u = static_cast<std::size_t>(o.edges[k]);
        slot_of_edge[u] = static_cast<int>(b.edges.a.size());
        b.edges.a.push_back(4 * (w.edges[u][0] - local));
        b.edges.b.push_back(4 * (w.edges[u][1] - local));
        b.edges.rest.push_back(static_cast<float>(w.edge_rest[u]));
        b.edges.alpha.push_back(static_cast<float>(w.edge_compliance[u] / (h * h)));
        b.edges.wa.push_back(static_cast<float>(w.inv_mass[static_cast<std::size_t>(w.edges[u][0])]));
        b.edges.wb.push_back(static_cast<float>(w.inv_mass[static_cast<std::size_t>(w.edges[u][1])]));
      }
      for (std::size_t k = pad(ce - cb); k > 0; --k) {  // l = 0: skipped as coincident
        b.edges.a.push_back(4 * dummy);
        b.edges.b.push_back(4 * dummy);
        b.edges.rest.push_back(0.0f);
        b.edges.alpha.push_back(0.0f);
        b.edges.wa.push_back(0.0f);
        b.edges.wb.push_back(0.0f);
      }
      b.edges.starts.push_back(static_cast<int>(b.edges.a.size()));
    }
    b.edges.lambda.assign(b.edges.a.size(), 0.0f);
    b.edges.alpha_base = b.edges.alpha;
    b.edges.set_denominators();
    b.tets.starts.assign(1, 0);
    for (std::size_t c = 0; c + 1 < o.tet_starts.size(); ++c) {
      const auto cb = static_cast<std::size_t>(o.tet_starts[c]), ce = static_cast<std::size_t>(o.tet_starts[c + 1]);
      for (std::size_t k = cb; k < ce; ++k) {
        const auto u = static_cast<std::size_t>(o.tets[k]);
        b.tets.i0.push_back(4 * (w.tets[u][0] - local));
        b.tets.i1.push_back(4 * (w.tets[u][1] - local));
        b.tets.i2.push_back(4 * (w.tets[u][2] - local));
        b.tets.i3.push_back(4 * (w.tets[u][3] - local));
        for (int q = 0; q < 4; ++q) b.tets.w[q].push_back(static_cast<float>(w.inv_mass[static_cast<std::size_t>(w.tets[u][static_cast<std::size_t>(q)])]));
        b.tets.rest.push_back(static_cast<float>(w.tet_rest_volume[u]));
        const bool nh = w.nh_mu[u] > 0;
        std::array<int, 6> slots;
        for (int j = 0; j < 6; ++j) {
          const int e = tet_edges[u][static_cast<std::size_t>(j)];
          slots[static_cast<std::size_t>(j)] = e < 0 ? -1 : slot_of_edge[static_cast<std::size_t>(e)];
        }
        b.tets.edge_slot.push_back(slots);
        const Vec3d& y0 = w.x[static_cast<std::size_t>(w.tets[u][0])];
        const bool inverted = !nh && w.volume_compliance[u] >= 0 &&
                              tet_shape_matrix(y0, w.x[static_cast<std::size_t>(w.tets[u][1])], w.x[static_cast<std::size_t>(w.tets[u][2])],
                                               w.x[static_cast<std::size_t>(w.tets[u][3])])
                                      .determinant() <= 0;
        b.tets.inverted.push_back(inverted ? 1.0f : 0.0f);
        b.tets.any_nh |= nh;
        b.tets.any_volume |= !nh;
        b.tets.alpha.push_back(nh ? 0.0f : static_cast<float>(w.volume_compliance[u] / (h * h)));
        b.tets.mu.push_back(static_cast<float>(w.nh_mu[u]));
        b.tets.lam.push_back(static_cast<float>(w.nh_lambda[u]));
        for (int r = 0; r < 9; ++r) b.tets.dm[r].push_back(static_cast<float>(w.tet_inv_rest[u](r / 3, r % 3)));
      }
      // Volume: the gradients are 0, so the denominator is 0 and the lane inactive. Neo-Hookean:
      // D_m⁻¹ = 0 gives F = 0, C_D = 0, and the lane is inactive the same way.
      for (std::size_t k = pad(ce - cb); k > 0; --k) {
        for (auto* v : {&b.tets.i0, &b.tets.i1, &b.tets.i2, &b.tets.i3}) v->push_back(4 * dummy);
        b.tets.edge_slot.push_back({-1, -1, -1, -1, -1, -1});
        b.tets.inverted.push_back(0.0f);
        for (auto& v : b.tets.w) v.push_back(0.0f);
        b.tets.rest.push_back(1.0f);
        b.tets.alpha.push_back(0.0f);
        b.tets.mu.push_back(1.0f);
        b.tets.lam.push_back(1.0f);
        for (auto& v : b.tets.dm) v.push_back(0.0f);
      }
      b.tets.starts.push_back(static_cast<int>(b.tets.i0.size()));
    }
    b.tets.lambda.assign(b.tets.i0.size(), 0.0f);
    b.tets.lambda2.assign(b.tets.i0.size(), 0.0f);
    if (b.tets.any_nh && b.tets.any_volume)
      throw std::invalid_argument("optimized xpbd: a body mixes Neo-Hookean and volume tets");
    b.index = static_cast<int>(bodies_.size());
    for (std::size_t m = 0; m < w.pin_motions.size(); ++m)
      for (int i : w.pin_motions[m].particles)
        if (i >= o.v_begin && i < o.v_end) b.driven.push_back({i + b.shift, static_cast<int>(m), w.x[static_cast<std::size_t>(i)]});
    bodies_.push_back(std::move(b));
  }
  // Each body's origin: its box's centre rounded to kOriginGrid (a body of no particle keeps 0).
  for (Body& b : bodies_) {
    Aabb box;
    for (int i = b.v_begin; i < b.v_end; ++i) box.extend(w.x[static_cast<std::size_t>(i - b.shift)]);
    set_origin(b, box.empty() ? Vec3d::Zero() : Vec3d(on_grid(box.center().x()), on_grid(box.center().y()), on_grid(box.center().z())),
               &w.x);
  }
  if (!bodies_.empty()) O_ = Vec3d(bodies_[0].ox, bodies_[0].oy, bodies_[0].oz);
  pin_motions_ = w.pin_motions;
  for (const Attachment& a : w.attachments) {
    auto body_of = [&](int i) {
      for (const Body& b : bodies_)
        if (i >= b.v_begin - b.shift && i < b.v_end - b.shift) return b.index;
      throw std::invalid_argument("optimized xpbd: an attachment's particle is in no body");
    };
    Tie t{slot_of_[static_cast<std::size_t>(a.particle)], body_of(a.particle), body_of(a.corner[0]), {}, a.weight, {},
          w.inv_mass[static_cast<std::size_t>(a.particle)], a.compliance};
    for (std::size_t k = 0; k < 4; ++k) {
      if (body_of(a.corner[k]) != t.body_q) throw std::invalid_argument("optimized xpbd: an attachment's tet spans two bodies");
      t.corner[k] = slot_of_[static_cast<std::size_t>(a.corner[k])];
      t.w_corner[k] = w.inv_mass[static_cast<std::size_t>(a.corner[k])];
    }
    if (t.body_p == t.body_q) throw std::invalid_argument("optimized xpbd: an attachment ties a body to itself");
    bodies_[static_cast<std::size_t>(t.body_p)].attached = bodies_[static_cast<std::size_t>(t.body_q)].attached = true;
    ties_.push_back(t);
  }
  lambda_tie_.assign(ties_.size(), Vec3d::Zero());
  tie_group_of_.assign(bodies_.size(), -1);
  if (!ties_.empty()) {
    Joined joined(bodies_.size());
    for (const Tie& t : ties_) joined.join(static_cast<std::size_t>(t.body_p), static_cast<std::size_t>(t.body_q));
    tie_groups_ = joined.islands();
    for (std::size_t g = 0; g < tie_groups_.size(); ++g)
      for (int k : tie_groups_[g]) tie_group_of_[static_cast<std::size_t>(k)] = static_cast<int>(g);
  }
  if (w.physics.body_contacts && bodies_.size() >= 2) {
    body_contacts_.emplace(w);
    if (body_contacts_->bodies() != static_cast<int>(bodies_.size()))
      throw std::logic_error("optimized xpbd: body order differs from the contact meshes'");
    std::vector<Vec3d> x0 = w.x;  // in the contact frame
    for (Vec3d& x : x0) x -= O_;
    contact_search_.emplace(*body_contacts_, x0);
    xd_.resize(n);
    xpd_.resize(n);
    wd_.resize(n);
    loaded_.assign(bodies_.size(), 0);
    held_.resize(bodies_.size());
    for (std::size_t i = 0; i < n; ++i) wd_[i] = static_cast<float>(w.inv_mass[i]);
  }
  if (w.sdf) {
    has_sdf_ = true;
    std::vector<const SdfNode*> parts;
    union_objects(*w.sdf, &parts, /*split_coloured=*/true);
    for (const SdfNode* part : parts) {
      SdfPart sp;
      sp.box = ref::bounds(*part);
      const Transform& t = part->transform;
      if (part->kind == SdfKind::Sphere) {
        // f = s (|R^T (x − t)| / s − r) = |x − t| − s r: the rotation does not matter.
        sp.form = SdfPart::Form::Sphere;
        sp.a = t.translate.x();
        sp.b = t.translate.y();
        sp.c = t.translate.z();
        sp.r = t.scale * part->radius;
      } else if (part->kind == SdfKind::Plane) {
        // f = s (n · R^T (x − t) / s − o) = (R n) · x − ((R n) · t + s o).
        sp.form = SdfPart::Form::Plane;
        const Vec3d nw = t.rotation() * part->normal;
        sp.a = nw.x();
        sp.b = nw.y();
        sp.c = nw.z();
        sp.r = nw.dot(t.translate) + t.scale * part->offset;
      } else {
        sp.program = std::make_unique<SdfProgram>(*part);
      }
      sdf_parts_.push_back(std::move(sp));
    }
    sdf_inv_L_ = static_cast<float>(1.0 / std::max(1.0, ref::lipschitz(*w.sdf)));
  }
}

void OptimizedSimulation::set_origin(Body& b, const Vec3d& o, const std::vector<Vec3d>* x_world) {
  for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i) {
    const Vec3d x = x_world ? (*x_world)[i - static_cast<std::size_t>(b.shift)] : world(b, i);
    p_.x[i] = static_cast<float>(x.x() - o.x());
    p_.y[i] = static_cast<float>(x.y() - o.y());
    p_.z[i] = static_cast<float>(x.z() - o.z());
  }
  b.ox = o.x();
  b.oy = o.y();
  b.oz = o.z();
  b.local_parts.clear();  // made again, relative to the new origin, where needed
  b.codes.clear();
  b.ground = ph_.ground_height ? static_cast<float>(*ph_.ground_height - b.oy) : 0.0f;
}

void OptimizedSimulation::float_box(const Body& b, float blo[3], float bhi[3], bool* nan) const {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  F8 lo8[3] = {F8(kInfF), F8(kInfF), F8(kInfF)}, hi8[3] = {F8(-kInfF), F8(-kInfF), F8(-kInfF)};
  const float* c[3] = {p_.x.data(), p_.y.data(), p_.z.data()};
  simd::M8 ordered = F8(0.0f) == F8(0.0f);
  bool scalar_ordered = true;
  std::size_t i = lo;
  for (; i + kLanes <= hi; i += kLanes)
    for (int k = 0; k < 3; ++k) {
      const F8 v = F8::load(c[k] + i);
      lo8[k] = simd::min(v, lo8[k]);  // v < lo ? v : lo, as std::min(lo, v)
      hi8[k] = simd::max(v, hi8[k]);
      ordered = ordered && (v == v);
    }
  for (int k = 0; k < 3; ++k) {
    alignas(32) float l8[kLanes], h8[kLanes];
    lo8[k].store(l8);
    hi8[k].store(h8);
    blo[k] = kInfF;
    bhi[k] = -kInfF;
    for (int l = 0; l < kLanes; ++l) {
      blo[k] = std::min(blo[k], l8[l]);
      bhi[k] = std::max(bhi[k], h8[l]);
    }
  }
  for (; i < hi; ++i)
    for (int k = 0; k < 3; ++k) {
      blo[k] = std::min(blo[k], c[k][i]);
      bhi[k] = std::max(bhi[k], c[k][i]);
      scalar_ordered = scalar_ordered && c[k][i] == c[k][i];
    }
  if (nan != nullptr) *nan = !(scalar_ordered && simd::bits(ordered) == (1 << kLanes) - 1);
}

Aabb OptimizedSimulation::framed_box(const Body& b) const {
  Aabb box;
  if (b.v_begin == b.v_end) return box;
  float lo[3], hi[3];
  bool nan = false;
  float_box(b, lo, hi, &nan);
  if (nan) {
    for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i) box.extend(framed(b, i));
    return box;
  }
  box.lo = framed(b, lo[0], lo[1], lo[2]);
  box.hi = framed(b, hi[0], hi[1], hi[2]);
  return box;
}

void OptimizedSimulation::store_framed(const Body& b) {
  const Vec3d o = offset(b);
  auto i = static_cast<std::size_t>(b.v_begin);
  const auto end = static_cast<std::size_t>(b.v_end);
  const auto shift = static_cast<std::size_t>(b.shift);
#if SOFTMARCH_SIMD_AVX2
  const __m256d ox = _mm256_set1_pd(o.x()), oy = _mm256_set1_pd(o.y()), oz = _mm256_set1_pd(o.z());
  for (; i + 4 <= end; i += 4) {
    double* d = xd_[i - shift].data();
    const __m256d d0 = _mm256_loadu_pd(d), d1 = _mm256_loadu_pd(d + 4), d2 = _mm256_loadu_pd(d + 8);
    const __m256d t0 = _mm256_permute2f128_pd(d0, d1, 0x30);  // x0 y0 x2 y2
    const __m256d t1 = _mm256_permute2f128_pd(d1, d2, 0x30);  // y1 z1 y3 z3
    const __m256d t2 = _mm256_permute2f128_pd(d0, d2, 0x21);  // z0 x1 z2 x3
    const __m128 fx = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_blend_pd(t0, t2, 0b1010), ox));
    const __m128 fy = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_shuffle_pd(t0, t1, 0b0101), oy));
    const __m128 fz = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_blend_pd(t2, t1, 0b1010), oz));
    _mm_storeu_ps(&p_.x[i], fx);
    _mm_storeu_ps(&p_.y[i], fy);
    _mm_storeu_ps(&p_.z[i], fz);
  }
#endif
  for (; i < end; ++i) {
    const std::size_t j = i - shift;
    p_.x[i] = static_cast<float>(xd_[j].x() - o.x());
    p_.y[i] = static_cast<float>(xd_[j].y() - o.y());
    p_.z[i] = static_cast<float>(xd_[j].z() - o.z());
  }
  framed_positions(b, p_.x.data(), p_.y.data(), p_.z.data(), xd_.data());
}

bool OptimizedSimulation::any_vertex_in(const Body& b, const std::vector<int>& particles, const Aabb& region) const {
  const Vec3d o = offset(b);
  float lo[3], hi[3];
  bool finite = true;
  for (int d = 0; d < 3 && finite; ++d) finite = detail::float_interval_of_sum(region.lo[d], region.hi[d], o[d], &lo[d], &hi[d]);
  for (int u : particles) {
    const std::size_t i = static_cast<std::size_t>(u) + static_cast<std::size_t>(b.shift);
    if (finite && (p_.x[i] < lo[0] || p_.x[i] > hi[0] || p_.y[i] < lo[1] || p_.y[i] > hi[1] || p_.z[i] < lo[2] ||
                   p_.z[i] > hi[2]))
      continue;
    if (region.contains(framed(b, i))) return true;
  }
  return false;
}

void OptimizedSimulation::framed_positions(const Body& b, const float* x, const float* y, const float* z, Vec3d* out) const {
  auto i = static_cast<std::size_t>(b.v_begin);
  const auto end = static_cast<std::size_t>(b.v_end);
  const std::size_t shift = static_cast<std::size_t>(b.shift);
#if SOFTMARCH_SIMD_AVX2
  static_assert(sizeof(Vec3d) == 3 * sizeof(double), "a Vec3d is x, y, z");
  const Vec3d o = offset(b);
  const __m256d ox = _mm256_set1_pd(o.x()), oy = _mm256_set1_pd(o.y()), oz = _mm256_set1_pd(o.z());
  for (; i + 4 <= end; i += 4) {
    const __m256d X = _mm256_add_pd(ox, _mm256_cvtps_pd(_mm_loadu_ps(x + i)));
    const __m256d Y = _mm256_add_pd(oy, _mm256_cvtps_pd(_mm_loadu_ps(y + i)));
    const __m256d Z = _mm256_add_pd(oz, _mm256_cvtps_pd(_mm_loadu_ps(z + i)));
    const __m256d t0 = _mm256_unpacklo_pd(X, Y);         // x0 y0 x2 y2
    const __m256d t1 = _mm256_unpackhi_pd(Y, Z);         // y1 z1 y3 z3
    const __m256d t2 = _mm256_blend_pd(Z, X, 0b1010);    // z0 x1 z2 x3
    double* d = out[i - shift].data();
    _mm256_storeu_pd(d, _mm256_permute2f128_pd(t0, t2, 0x20));      // x0 y0 z0 x1
    _mm256_storeu_pd(d + 4, _mm256_permute2f128_pd(t1, t0, 0x30));  // y1 z1 x2 y2
    _mm256_storeu_pd(d + 8, _mm256_permute2f128_pd(t2, t1, 0x31));  // z2 x3 y3 z3
  }
#endif
  for (; i < end; ++i) out[i - shift] = framed(b, x[i], y[i], z[i]);
}

void OptimizedSimulation::recentre(Body& b) {
  if (b.asleep || b.v_begin == b.v_end) return;
  float lo[3], hi[3];
  float_box(b, lo, hi);
  double drift = 0, half = 0, centre[3];
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (static_cast<double>(lo[k]) + static_cast<double>(hi[k]));
    drift = std::max(drift, std::abs(centre[k]));
    half = std::max(half, 0.5 * (static_cast<double>(hi[k]) - static_cast<double>(lo[k])));
  }
  if (!(drift > std::max(half, kOriginGrid))) return;  // also a NaN: left as it is
  set_origin(b, Vec3d(b.ox + on_grid(centre[0]), b.oy + on_grid(centre[1]), b.oz + on_grid(centre[2])), nullptr);
}

// Static friction, as the reference: the correction so far plus the one that cancels the
// substep's tangential motion, kept within the cone μ_s times this contact's depth `own`.
void OptimizedSimulation::static_friction(const Body& b, std::size_t i, float nx, float ny, float nz, float own,
                                          std::array<float, 3>& F) {
  const float dx = p_.x[i] - p_.px[i], dy = p_.y[i] - p_.py[i], dz = p_.z[i] - p_.pz[i];
  const float dn = dx * nx + dy * ny + dz * nz;
  float wx = F[0] - (dx - dn * nx), wy = F[1] - (dy - dn * ny), wz = F[2] - (dz - dn * nz);
  const float len = std::sqrt(wx * wx + wy * wy + wz * wz), cone = b.mu_s * own;
  if (len > cone) {
    const float scale = cone / len;
    wx *= scale;
    wy *= scale;
    wz *= scale;
  }
  p_.x[i] += wx - F[0];
  p_.y[i] += wy - F[1];
  p_.z[i] += wz - F[2];
  F = {wx, wy, wz};
}

void OptimizedSimulation::contact(Body& b, std::size_t i, float nx, float ny, float nz, float depth, float& own,
                                  std::array<float, 3>& F) {
  p_.x[i] += depth * nx;
  p_.y[i] += depth * ny;
  p_.z[i] += depth * nz;
  if (!active_[i]) b.in_contact.push_back(static_cast<int>(i));
  active_[i] = 1;
  nx_[i] = nx;
  ny_[i] = ny;
  nz_[i] = nz;
  depth_[i] += depth;
  own += depth;
  if (b.mu_s > 0 || b.mu_d > 0) static_friction(b, i, nx, ny, nz, own, F);
}

void OptimizedSimulation::collisions(Body& b) {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  const bool friction = b.mu_s > 0 || b.mu_d > 0;
  // As the reference: a contact that pushed earlier in the substep keeps its friction where the
  // particle is not inside now.
  if (ph_.ground_height) {
    const float g = b.ground;  // relative to the body's origin
    for (std::size_t i = lo; i < hi; ++i) {
      if (p_.w[i] == 0) continue;
      if (p_.y[i] < g) contact(b, i, 0, 1, 0, g - p_.y[i], ground_depth_[i], ground_friction_[i]);
      else if (friction && ground_depth_[i] > 0) static_friction(b, i, 0, 1, 0, ground_depth_[i], ground_friction_[i]);
    }
  }
  if (!has_sdf_) return;
  // sdf_hit_ and sdf_depth_ are set only at contacts (contact()), so only theirs need looking at.
  if (friction)
    for (int c : b.in_contact) sdf_hit_[static_cast<std::size_t>(c)] = 0;
  sdf_collisions(b);
  if (friction)
    for (int c : b.in_contact) {
      const auto i = static_cast<std::size_t>(c);
      if (!sdf_hit_[i] && sdf_depth_[i] > 0) static_friction(b, i, sdf_nx_[i], sdf_ny_[i], sdf_nz_[i], sdf_depth_[i], sdf_friction_[i]);
    }
}

void OptimizedSimulation::sdf_collisions(Body& b) {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  // Cull: the parts whose box meets the body's box, then the particles inside one of those boxes.
  // A culled part has f > 0 at every particle tested, so the minimum over the chosen parts equals
  // the whole union's wherever it is negative, and which part gives it (the first of the least,
  // in world order) is the same: culling changes no bit (tested with cull_sdf off).
  // Positions, the parts' boxes, their closed forms and the compiled parts' transforms are taken
  // relative to the body's origin (near_part).
  std::vector<Body::NearPart>& parts = b.near_parts;
  std::vector<int>& near = b.near_particles;
  parts.clear();
  near.clear();
  if (cull_sdf_) {
    // In float, against each part's box grown by 2 mm and rounded outward, so a particle the
    // double test would keep is kept (an extra one changes nothing: no part is negative outside
    // its box). The body's box and the particles' tests 8 particles at a time: min, max and the
    // comparisons are exact, so they decide as one particle at a time would.
    float blo[3], bhi[3];
    float_box(b, blo, bhi);
    // The parts whose grown box meets the body's (in world coordinates, double), then relative to
    // the origin in float as the particles are tested.
    bool all = false;  // one part's box holds the whole body: every particle is tested
    const double o[3] = {b.ox, b.oy, b.oz};
    for (std::size_t k = 0; k < sdf_parts_.size(); ++k) {
      const Aabb& g = sdf_parts_[k].box;
      bool meets = true;
      for (int j = 0; j < 3; ++j)
        meets = meets && g.lo[j] - 2e-3 <= o[j] + static_cast<double>(bhi[j]) && o[j] + static_cast<double>(blo[j]) <= g.hi[j] + 2e-3;
      if (!meets) continue;
      const Body::NearPart part = near_part(b, static_cast<int>(k));
      bool holds = true;
      for (int j = 0; j < 3; ++j) holds = holds && part.lo[j] <= blo[j] && bhi[j] <= part.hi[j];
      parts.push_back(part);
      all = all || holds;
    }
    if (parts.empty()) return;
    std::size_t i = lo;
    for (; i + kLanes <= hi; i += kLanes) {
      const F8 x = F8::load(&p_.x[i]), y = F8::load(&p_.y[i]), z = F8::load(&p_.z[i]);
      simd::M8 in = F8(all ? 1.0f : 0.0f) > F8(0.0f);
      for (std::size_t k = 0; k < parts.size() && simd::bits(in) != 0xff; ++k) {
        const Body::NearPart& part = parts[k];
        in = in || (((F8(part.lo[0]) <= x) && (x <= F8(part.hi[0]))) && ((F8(part.lo[1]) <= y) && (y <= F8(part.hi[1]))) &&
                    ((F8(part.lo[2]) <= z) && (z <= F8(part.hi[2]))));
      }
      int m = simd::bits(simd::andnot(in, F8::load(&p_.w[i]) == F8(0.0f)));
      for (; m != 0; m &= m - 1) near.push_back(static_cast<int>(i) + __builtin_ctz(static_cast<unsigned>(m)));
    }
    for (; i < hi; ++i) {
      if (p_.w[i] == 0) continue;
      bool in = all;
      const float c[3] = {p_.x[i], p_.y[i], p_.z[i]};
      for (std::size_t k = 0; k < parts.size() && !in; ++k) {
        const Body::NearPart& part = parts[k];
        in = part.lo[0] <= c[0] && c[0] <= part.hi[0] && part.lo[1] <= c[1] && c[1] <= part.hi[1] &&
             part.lo[2] <= c[2] && c[2] <= part.hi[2];
      }
      if (in) near.push_back(static_cast<int>(i));
    }
  } else {
    for (std::size_t k = 0; k < sdf_parts_.size(); ++k) parts.push_back(near_part(b, static_cast<int>(k)));
    for (std::size_t i = lo; i < hi; ++i)
      if (p_.w[i] != 0) near.push_back(static_cast<int>(i));
  }
  auto form = [&](std::size_t k) { return sdf_parts_[static_cast<std::size_t>(parts[k].part)].form; };
  bool world = false;  // some part's code reads world points
  for (const Body::NearPart& np : parts) world = world || (np.code >= 0 && b.codes[static_cast<std::size_t>(np.code)].world);

  alignas(32) float X[kLanes], Y[kLanes], Z[kLanes], d[kLanes], tmp[kLanes], dk[4][kLanes];
  alignas(32) float Xw[kLanes] = {}, Yw[kLanes] = {}, Zw[kLanes] = {};  // read only by a code's primitives without a transform
  int arg[kLanes];
  const float e = 1e-3f;  // tetrahedron-technique step, m
  const float K[4][3] = {{1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {1, 1, 1}};
  for (std::size_t s = 0; s < near.size(); s += kLanes) {
    const std::size_t m = std::min<std::size_t>(kLanes, near.size() - s);
    for (std::size_t l = 0; l < kLanes; ++l) {
      const auto i = static_cast<std::size_t>(near[s + std::min(l, m - 1)]);
      X[l] = p_.x[i];
      Y[l] = p_.y[i];
      Z[l] = p_.z[i];
    }
    if (world)
      for (int l = 0; l < kLanes; ++l) {
        Xw[l] = static_cast<float>(b.ox + double{X[l]});
        Yw[l] = static_cast<float>(b.oy + double{Y[l]});
        Zw[l] = static_cast<float>(b.oz + double{Z[l]});
      }
    distance8(b, parts[0], X, Y, Z, Xw, Yw, Zw, d);
    for (int l = 0; l < kLanes; ++l) arg[l] = 0;
    for (std::size_t k = 1; k < parts.size(); ++k) {
      distance8(b, parts[k], X, Y, Z, Xw, Yw, Zw, tmp);
      for (int l = 0; l < kLanes; ++l)
        if (tmp[l] < d[l]) {
          d[l] = tmp[l];
          arg[l] = static_cast<int>(k);
        }
    }
    bool any = false;
    for (std::size_t l = 0; l < m; ++l) any |= d[l] < 0;
    if (!any) continue;
    // The normal of each penetrating lane from the part that gives its minimum.
    float gx[kLanes] = {}, gy[kLanes] = {}, gz[kLanes] = {};
    for (std::size_t l = 0; l < m; ++l) {
      if (!(d[l] < 0)) continue;
      const Body::NearPart& pa = parts[static_cast<std::size_t>(arg[l])];
      const SdfPart::Form f = form(static_cast<std::size_t>(arg[l]));
      if (f == SdfPart::Form::Sphere) {
        gx[l] = X[l] - pa.a;
        gy[l] = Y[l] - pa.b;
        gz[l] = Z[l] - pa.c;
      } else if (f == SdfPart::Form::Plane) {
        gx[l] = pa.a;
        gy[l] = pa.b;
        gz[l] = pa.c;
      }
    }
    for (std::size_t k = 0; k < parts.size(); ++k) {
      if (form(k) != SdfPart::Form::Program) continue;
      bool used = false;
      for (std::size_t l = 0; l < m; ++l) used |= d[l] < 0 && arg[l] == static_cast<int>(k);
      if (!used) continue;
      for (int q = 0; q < 4; ++q) {
        alignas(32) float qx[kLanes], qy[kLanes], qz[kLanes], qxw[kLanes], qyw[kLanes], qzw[kLanes];
        for (int l = 0; l < kLanes; ++l) {
          qx[l] = X[l] + e * K[q][0];
          qy[l] = Y[l] + e * K[q][1];
          qz[l] = Z[l] + e * K[q][2];
          qxw[l] = Xw[l] + e * K[q][0];
          qyw[l] = Yw[l] + e * K[q][1];
          qzw[l] = Zw[l] + e * K[q][2];
        }
        distance8(b, parts[k], qx, qy, qz, qxw, qyw, qzw, dk[q]);
      }
      for (std::size_t l = 0; l < m; ++l) {
        if (!(d[l] < 0) || arg[l] != static_cast<int>(k)) continue;
        for (int q = 0; q < 4; ++q) {
          gx[l] += K[q][0] * dk[q][l];
          gy[l] += K[q][1] * dk[q][l];
          gz[l] += K[q][2] * dk[q][l];
        }
      }
    }
    for (std::size_t l = 0; l < m; ++l) {
      if (!(d[l] < 0)) continue;
      const float gn = std::sqrt(gx[l] * gx[l] + gy[l] * gy[l] + gz[l] * gz[l]);
      if (gn > 0) {
        const auto i = static_cast<std::size_t>(near[s + l]);
        sdf_hit_[i] = 1;
        sdf_nx_[i] = gx[l] / gn;
        sdf_ny_[i] = gy[l] / gn;
        sdf_nz_[i] = gz[l] / gn;
        contact(b, i, sdf_nx_[i], sdf_ny_[i], sdf_nz_[i], -d[l] * sdf_inv_L_, sdf_depth_[i], sdf_friction_[i]);
      }
    }
  }
}

void OptimizedSimulation::step_body(Body& b) {
  for (int s = 0; s < ph_.substeps; ++s) {
    if (watch_escape_ && escaped_.load(std::memory_order_relaxed)) return;  // the frame is stepped again
    substep_positions(b, s);
    substep_velocities(b);
  }
}

// Step 2b of the reference: the edges of every tet whose last volume projection saw V ≤ 0 get
// α̃ + kInversionSoftening (w_a + w_b); every other edge its α̃ as built. A body with no inverted
// tet now or in the substep before costs one pass over its flags.
void OptimizedSimulation::soften_inverted(Body& b) {
  const std::vector<float>& f = b.tets.inverted;
  std::size_t k = 0;
  simd::M8 any8 = F8(0.0f) > F8(0.0f);
  for (; k + kLanes <= f.size(); k += kLanes) any8 = any8 || (F8::load(&f[k]) > F8(0.0f));
  bool any = simd::any(any8);
  for (; k < f.size(); ++k) any = any || f[k] > 0;
  if (!any && !b.edges.any_softened) return;
  b.edges.alpha = b.edges.alpha_base;
  const auto r = static_cast<float>(kInversionSoftening);
  for (std::size_t t = 0; t < f.size(); ++t)
    if (f[t] > 0)
      for (int s : b.tets.edge_slot[t])
        if (s >= 0) {
          const auto u = static_cast<std::size_t>(s);
          b.edges.alpha[u] = b.edges.alpha_base[u] + r * (b.edges.wa[u] + b.edges.wb[u]);
        }
  b.edges.any_softened = any;
  b.edges.set_denominators();
}

// A body stepping alone: where a body pass would take its box (after each sweep, and after the
// kinetic friction before the last pass), the box must lie in its grown box (note_escape).
void OptimizedSimulation::substep_positions(Body& b, int s) {
  begin_substep(b, s);
  for (int it = 0; it < ph_.iterations; ++it) {
    sweep(b, it == 0);
    if (watch_escape_ && it + 1 < ph_.iterations) note_escape(b);
  }
  end_sweeps(b);
  if (watch_escape_) note_escape(b);
}

// Islands and lone bodies step apart on the promise that no two of them come near in the frame:
// every body's box, wherever a body pass takes it, inside its box grown for the frame
// (islands_that_may_meet), and the grown boxes of different islands disjoint, so no pass of the
// lockstep would pair them. The growth bounds a free particle's travel, not what a push or a
// constraint adds (a body started inside another is pushed out by metres a second), so it is
// checked, and a body that broke it sets escaped_.
void OptimizedSimulation::note_escape(const Body& b, const Aabb& box) {
  if (!watch_escape_) return;
  const Aabb& g = grown_[static_cast<std::size_t>(b.index)];
  // Written so that a NaN coordinate counts as outside.
  const bool inside = box.lo.x() >= g.lo.x() && box.lo.y() >= g.lo.y() && box.lo.z() >= g.lo.z() && box.hi.x() <= g.hi.x() &&
                      box.hi.y() <= g.hi.y() && box.hi.z() <= g.hi.z();
  if (!inside) escaped_.store(true, std::memory_order_relaxed);
}
void OptimizedSimulation::note_escape(const Body& b) {
  // Each particle against the grown box, relative to the body's origin, rounded inward to float: a
  // float x is ≥ the double lo exactly when it is ≥ the least float ≥ lo (and likewise for hi),
  // and a NaN fails it. 8 particles at a time. The box less the body's offset in the contact frame
  // is rounded in double (1e-16 of the coordinates); that can move a bound across a float only
  // where the double lands within that of one, and the growth (1 cm and more) is the test's
  // margin, not its exactness.
  const Aabb& g = grown_[static_cast<std::size_t>(b.index)];
  auto up = [](double v) {
    auto f = static_cast<float>(v);
    return static_cast<double>(f) < v ? std::nextafter(f, kInfF) : f;
  };
  auto down = [](double v) {
    auto f = static_cast<float>(v);
    return static_cast<double>(f) > v ? std::nextafter(f, -kInfF) : f;
  };
  const Vec3d o = offset(b);
  const float lo[3] = {up(g.lo.x() - o.x()), up(g.lo.y() - o.y()), up(g.lo.z() - o.z())},
              hi[3] = {down(g.hi.x() - o.x()), down(g.hi.y() - o.y()), down(g.hi.z() - o.z())};
  const auto from = static_cast<std::size_t>(b.v_begin), to = static_cast<std::size_t>(b.v_end);
  const float* c[3] = {p_.x.data(), p_.y.data(), p_.z.data()};
  bool inside = true;
  std::size_t i = from;
  for (int a = 0; a < 3 && inside; ++a) {
    const F8 l8(lo[a]), h8(hi[a]);
    simd::M8 in = l8 <= l8;  // all set
    for (i = from; i + kLanes <= to; i += kLanes) {
      const F8 v = F8::load(c[a] + i);
      in = in && (v >= l8) && (v <= h8);
    }
    inside = simd::bits(in) == (1 << kLanes) - 1;
    for (; i < to; ++i) inside = inside && c[a][i] >= lo[a] && c[a][i] <= hi[a];
  }
  if (!inside) escaped_.store(true, std::memory_order_relaxed);
}

void OptimizedSimulation::begin_substep(Body& b, int s) {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  const float h = h_;
  const float gx = static_cast<float>(ph_.gravity.x()), gy = static_cast<float>(ph_.gravity.y()),
              gz = static_cast<float>(ph_.gravity.z());
  const bool collide = ph_.ground_height.has_value() || has_sdf_;
  {
    // 1. predict (8 particles at a time, a particle of inverse mass 0 kept where it is; the
    // same operations as the single-particle loop after it)
    const F8 hgx = F8(h * gx), hgy = F8(h * gy), hgz = F8(h * gz), h8 = F8(h);
    std::size_t i = lo;
    for (; i + kLanes <= hi; i += kLanes) {
      const F8 x = F8::load(&p_.x[i]), y = F8::load(&p_.y[i]), z = F8::load(&p_.z[i]);
      x.store(&p_.px[i]);
      y.store(&p_.py[i]);
      z.store(&p_.pz[i]);
      const simd::M8 fixed = F8::load(&p_.w[i]) == F8(0.0f);
      const F8 vx0 = F8::load(&p_.vx[i]), vy0 = F8::load(&p_.vy[i]), vz0 = F8::load(&p_.vz[i]);
      const F8 vx = simd::select(fixed, vx0, vx0 + hgx), vy = simd::select(fixed, vy0, vy0 + hgy),
               vz = simd::select(fixed, vz0, vz0 + hgz);
      vx.store(&p_.vx[i]);
      vy.store(&p_.vy[i]);
      vz.store(&p_.vz[i]);
      simd::select(fixed, x, x + h8 * vx).store(&p_.x[i]);
      simd::select(fixed, y, y + h8 * vy).store(&p_.y[i]);
      simd::select(fixed, z, z + h8 * vz).store(&p_.z[i]);
    }
    for (; i < hi; ++i) {
      p_.px[i] = p_.x[i];
      p_.py[i] = p_.y[i];
      p_.pz[i] = p_.z[i];
      if (p_.w[i] == 0) continue;
      p_.vx[i] += h * gx;
      p_.vy[i] += h * gy;
      p_.vz[i] += h * gz;
      p_.x[i] += h * p_.vx[i];
      p_.y[i] += h * p_.vy[i];
      p_.z[i] += h * p_.vz[i];
    }
    // the moving pins' particles to their path's point at the substep's end (the reference's t)
    if (!b.driven.empty()) {
      const double t = static_cast<double>(frames_done_ * ph_.substeps + s + 1) * (ph_.dt / ph_.substeps);
      for (const Body::Driven& d : b.driven) {
        const Vec3d x = pin_path(pin_motions_[static_cast<std::size_t>(d.motion)], d.x0, t);
        const auto k = static_cast<std::size_t>(d.particle);
        p_.x[k] = static_cast<float>(x.x() - b.ox);
        p_.y[k] = static_cast<float>(x.y() - b.oy);
        p_.z[k] = static_cast<float>(x.z() - b.oz);
      }
    }
    // 2. contacts cleared (λ = 0: the first sweep takes it so, solve_edges)
    // 2b. inversion recovery: soften the edges of the tets that were inverted
    if (b.tets.any_volume) soften_inverted(b);
    // (the contact state is written only at contacts, so only theirs is cleared)
    if (collide) {
      for (int c : b.in_contact) {
        const auto k = static_cast<std::size_t>(c);
        active_[k] = sdf_hit_[k] = 0;
        depth_[k] = ground_depth_[k] = sdf_depth_[k] = 0.0f;
        ground_friction_[k] = sdf_friction_[k] = {0, 0, 0};
      }
      b.in_contact.clear();
    }
  }
}

// 3. one sweep: edge colours, tet colours, collisions
void OptimizedSimulation::sweep(Body& b, bool first) {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  const double hd = ph_.dt / ph_.substeps;
  const float inv_h2 = static_cast<float>(1.0 / (hd * hd));
  float* q = p_.q_at(b.q_start);  // the body's region: particle i at q + 4 (i − lo)
  std::size_t i = lo;
  for (; i + kLanes <= hi; i += kLanes)
    simd::store_xyz0(q + 4 * (i - lo), F8::load(&p_.x[i]), F8::load(&p_.y[i]), F8::load(&p_.z[i]));
  for (; i < hi; ++i) {
    q[4 * (i - lo)] = p_.x[i];
    q[4 * (i - lo) + 1] = p_.y[i];
    q[4 * (i - lo) + 2] = p_.z[i];
  }
  (avx512_ ? solve_colours_avx512 : solve_colours)(q, b.edges, b.tets, inv_h2, first);
  for (i = lo; i + kLanes <= hi; i += kLanes) {
    F8 x, y, z;
    simd::load_xyz(q + 4 * (i - lo), &x, &y, &z);
    x.store(&p_.x[i]);
    y.store(&p_.y[i]);
    z.store(&p_.z[i]);
  }
  for (; i < hi; ++i) {
    p_.x[i] = q[4 * (i - lo)];
    p_.y[i] = q[4 * (i - lo) + 1];
    p_.z[i] = q[4 * (i - lo) + 2];
  }
  if (ph_.ground_height.has_value() || has_sdf_) collisions(b);
}

// 3a. kinetic friction against the ground and the SDF world
void OptimizedSimulation::end_sweeps(Body& b) {
  if ((ph_.ground_height.has_value() || has_sdf_) && (b.mu_s > 0 || b.mu_d > 0)) kinetic_friction(b);
}

// The reference's step 3a: a contact that still slips over the substep has its friction lowered
// toward μ_d times its depth by at most the slip.
void OptimizedSimulation::kinetic_friction(const Body& b) {
  for (int k : b.in_contact) {  // each contact on its own: the order changes no bit
    const auto i = static_cast<std::size_t>(k);
    const float dx = p_.x[i] - p_.px[i], dy = p_.y[i] - p_.py[i], dz = p_.z[i] - p_.pz[i];
    const float dn = dx * nx_[i] + dy * ny_[i] + dz * nz_[i];
    const float sx = dx - dn * nx_[i], sy = dy - dn * ny_[i], sz = dz - dn * nz_[i];
    const float slip = std::sqrt(sx * sx + sy * sy + sz * sz);
    const float fx = ground_friction_[i][0] + sdf_friction_[i][0], fy = ground_friction_[i][1] + sdf_friction_[i][1],
                fz = ground_friction_[i][2] + sdf_friction_[i][2];
    const float f = std::sqrt(fx * fx + fy * fy + fz * fz), kinetic = b.mu_d * depth_[i];
    if (f > kinetic) {
      const float c = std::min(f - kinetic, slip) / f;
      p_.x[i] -= fx * c;
      p_.y[i] -= fy * c;
      p_.z[i] -= fz * c;
    } else if (slip > 0) {
      const float c = std::min(kinetic - f, slip) / slip;
      p_.x[i] -= sx * c;
      p_.y[i] -= sy * c;
      p_.z[i] -= sz * c;
    }
  }
}

void OptimizedSimulation::substep_velocities(Body& b) {
  const auto lo = static_cast<std::size_t>(b.v_begin), hi = static_cast<std::size_t>(b.v_end);
  const float h = h_;
  const bool collide = ph_.ground_height.has_value() || has_sdf_;
  const float damp = ph_.damping > 0 ? std::max(0.0f, 1.0f - static_cast<float>(ph_.damping) * h) : 1.0f;
  {
    // 4. velocities; 5. restitution 0 (friction acted on the positions); 6. damping
    const float inv_h = 1.0f / h;
    std::size_t i = lo;
    if (collide) {
      // 8 particles at a time, as the loops below one at a time: the same operations, a
      // contact's normal velocity removed where it approaches.
      const F8 ih = F8(inv_h), zero = F8(0.0f);
      for (; i + kLanes <= hi; i += kLanes) {
        const F8 vx = (F8::load(&p_.x[i]) - F8::load(&p_.px[i])) * ih, vy = (F8::load(&p_.y[i]) - F8::load(&p_.py[i])) * ih,
                 vz = (F8::load(&p_.z[i]) - F8::load(&p_.pz[i])) * ih;
        int act = 0;
        for (int l = 0; l < kLanes; ++l) act |= (active_[i + static_cast<std::size_t>(l)] != 0 ? 1 : 0) << l;
        if (act == 0) {
          vx.store(&p_.vx[i]);
          vy.store(&p_.vy[i]);
          vz.store(&p_.vz[i]);
          continue;
        }
        for (int l = 0; l < kLanes; ++l)
          if (act >> l & 1) touched_[i + static_cast<std::size_t>(l) - static_cast<std::size_t>(b.shift)] = 1;
        const F8 nx = F8::load(&nx_[i]), ny = F8::load(&ny_[i]), nz = F8::load(&nz_[i]);
        const F8 vn = vx * nx + vy * ny + vz * nz;
        const simd::M8 remove = simd::from_bits(act) && (vn < zero);
        simd::select(remove, vx - vn * nx, vx).store(&p_.vx[i]);
        simd::select(remove, vy - vn * ny, vy).store(&p_.vy[i]);
        simd::select(remove, vz - vn * nz, vz).store(&p_.vz[i]);
      }
    }
    const std::size_t rest = i;
    for (; i < hi; ++i) {
      p_.vx[i] = (p_.x[i] - p_.px[i]) * inv_h;
      p_.vy[i] = (p_.y[i] - p_.py[i]) * inv_h;
      p_.vz[i] = (p_.z[i] - p_.pz[i]) * inv_h;
    }
    if (collide)
      for (i = rest; i < hi; ++i) {
        if (!active_[i]) continue;
        touched_[i - static_cast<std::size_t>(b.shift)] = 1;
        const float vn = p_.vx[i] * nx_[i] + p_.vy[i] * ny_[i] + p_.vz[i] * nz_[i];
        if (vn < 0) {  // restitution 0 (friction acted on the positions, kinetic_friction)
          p_.vx[i] -= vn * nx_[i];
          p_.vy[i] -= vn * ny_[i];
          p_.vz[i] -= vn * nz_[i];
        }
      }
    if (damp != 1.0f)
      for (i = lo; i < hi; ++i) {
        p_.vx[i] *= damp;
        p_.vy[i] *= damp;
        p_.vz[i] *= damp;
      }
  }
}

// The bodies that can touch another in this frame: those whose box, grown by how far its particles
// can move in dt (the fastest speed times dt plus |g| dt², which bounds a free particle's travel,
// plus 1 cm for what the constraints add), overlaps another's, grouped into islands (the
// connected components of that overlap graph, found by union–find). The bodies of different
// islands stay within their grown boxes over the frame, so no pair of the body pass joins two
// islands, and each island can step its frame on its own.
std::vector<std::vector<int>> OptimizedSimulation::islands_that_may_meet() {
  if (!body_contacts_) return {};
  const double dt = ph_.dt, g = ph_.gravity.norm();
  std::vector<Aabb>& boxes = grown_;
  boxes.clear();
  for (const Body& b : bodies_) {
    Aabb box;
    float v2 = 0;
    for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i) {
      box.extend(framed(b, i));
      v2 = std::max(v2, p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i] + p_.vz[i] * p_.vz[i]);
    }
    boxes.push_back(box.expanded(std::sqrt(static_cast<double>(v2)) * dt + g * dt * dt + 1e-2));
  }
  Joined joined(boxes.size());
  for (std::size_t a = 0; a < boxes.size(); ++a)
    for (std::size_t c = a + 1; c < boxes.size(); ++c)
      if (!Aabb::intersect(boxes[a], boxes[c]).empty()) joined.join(a, c);
  return joined.islands();
}

void OptimizedSimulation::join_attached(std::vector<std::vector<int>>& islands) const {
  if (ties_.empty()) return;
  Joined joined(bodies_.size());
  for (const auto& island : islands)
    for (int k : island) joined.join(static_cast<std::size_t>(island[0]), static_cast<std::size_t>(k));
  for (const Tie& t : ties_) joined.join(static_cast<std::size_t>(t.body_p), static_cast<std::size_t>(t.body_q));
  islands = joined.islands();
}

// In double, in the contact frame, so that a body's rounding is its own size's (as the body pass).
void OptimizedSimulation::attachment_pass(const std::vector<int>& island, bool first_sweep) {
  const double h = ph_.dt / ph_.substeps;
  for (std::size_t j = 0; j < ties_.size(); ++j) {
    const Tie& t = ties_[j];
    if (!std::binary_search(island.begin(), island.end(), t.body_p)) continue;  // another island's
    if (first_sweep) lambda_tie_[j] = Vec3d::Zero();
    const Body &P = bodies_[static_cast<std::size_t>(t.body_p)], &Q = bodies_[static_cast<std::size_t>(t.body_q)];
    if (P.asleep || Q.asleep) continue;  // its tie group sleeps (it sleeps and wakes as one)
    double denom = t.w_p;
    for (std::size_t k = 0; k < 4; ++k) denom += t.weight[k] * t.weight[k] * t.w_corner[k];
    const double alpha = t.compliance / (h * h);
    if (denom + alpha <= 0) continue;
    const auto ip = static_cast<std::size_t>(t.p);
    Vec3d xp = framed(P, ip), q = Vec3d::Zero();
    std::array<Vec3d, 4> xc;
    for (std::size_t k = 0; k < 4; ++k) {
      xc[k] = framed(Q, static_cast<std::size_t>(t.corner[k]));
      q += t.weight[k] * xc[k];
    }
    const Vec3d dl = (-(xp - q) - alpha * lambda_tie_[j]) / (denom + alpha);
    lambda_tie_[j] += dl;
    auto put = [&](const Body& b, std::size_t i, const Vec3d& x) {
      const Vec3d o = offset(b);
      p_.x[i] = static_cast<float>(x.x() - o.x());
      p_.y[i] = static_cast<float>(x.y() - o.y());
      p_.z[i] = static_cast<float>(x.z() - o.z());
    };
    if (t.w_p > 0) put(P, ip, xp + t.w_p * dl);
    for (std::size_t k = 0; k < 4; ++k)
      if (t.w_corner[k] > 0) put(Q, static_cast<std::size_t>(t.corner[k]), xc[k] - t.weight[k] * t.w_corner[k] * dl);
  }
}

void OptimizedSimulation::step_island(const std::vector<int>& island, bool helped) {
  // The island's frame as a list of jobs in order: per substep s and sweep it, one job per body
  // (its velocities of the substep before, where it = 0 and s > 0; its held contacts cleared and
  // its predict, where it = 0; the sweep; its kinetic friction after the last sweep where no
  // attachment comes between), then one job for what joins the bodies (the attachment pass and
  // the body pass, and with attachments the kinetic friction after them); then a last job per body
  // (its last velocities). Each job is numbered (a ticket), the jobs of one phase (a body phase,
  // or a joining job alone) touch only their own body, and a job starts only when every job of the
  // phases before it is done. Any number of threads may take tickets: one takes them all in order,
  // which is the serial order, and the jobs of a phase commute, so the bits are those of the
  // serial order for any thread count. Where the frame has fewer tasks than threads (`helped`:
  // one island alone, say two tied bunnies), or the island's bodies are big (kParallelIslandTets
  // tets a body and more), helper tasks take tickets too (up to one a thread or a body), each
  // preferring its own body's jobs; each waits at each phase for the others (a spin, then a
  // helper leaves or blocks: the wait below; a TBB fork–join per phase cost more than it saved
  // below about 2048 tets a body). A thread takes a ticket only once its phase is open, and
  // runs it at once, so every ticket taken finishes and there is no deadlock; a helper that
  // starts late finds its tickets taken and returns.
  std::size_t tets = 0;
  for (int k : island) tets += bodies_[static_cast<std::size_t>(k)].tets.i0.size();
  const bool ties = std::any_of(island.begin(), island.end(), [&](int k) { return bodies_[static_cast<std::size_t>(k)].attached; });
  const auto S = static_cast<std::size_t>(ph_.substeps), K = static_cast<std::size_t>(ph_.iterations), nb = island.size();
  const std::size_t round = nb + 1;  // the tickets of one sweep: nb body jobs, then the joining job
  const std::size_t total = S * K * round + nb;
  auto escaped = [&] { return watch_escape_ && escaped_.load(std::memory_order_relaxed); };  // the frame is stepped again
  auto run = [&](std::size_t t) {
    if (escaped()) return;
    const std::size_t r = t / round, j = t % round;
    if (r == S * K) {  // the last velocities
      Body& b = bodies_[static_cast<std::size_t>(island[j])];
      if (!b.asleep) substep_velocities(b);
      return;
    }
    const auto s = static_cast<int>(r / K), it = static_cast<int>(r % K);
    const bool last = it + 1 == ph_.iterations;
    if (j < nb) {
      const int k = island[j];
      Body& b = bodies_[static_cast<std::size_t>(k)];
      if (it == 0 && body_contacts_) held_[static_cast<std::size_t>(k)].clear();  // the substep's contacts
      if (b.asleep) return;
      if (it == 0) {
        if (s > 0) substep_velocities(b);
        begin_substep(b, s);
      }
      sweep(b, it == 0);
      if (last && !ties) end_sweeps(b);  // before the last pass, as the reference
      return;
    }
    if (ties) {  // the reference's 3c, between the sweeps' collisions and 3a
      attachment_pass(island, it == 0);
      if (last)
        for (int k : island)
          if (Body& b = bodies_[static_cast<std::size_t>(k)]; !b.asleep) end_sweeps(b);
    }
    if (body_contacts_) body_contact_pass(island, last);
  };
  const bool helpers_join = nb >= 2 && (helped || tets >= kParallelIslandTets * nb);
  // Per ticket, whether a thread has taken it; and how many are done.
  std::vector<std::atomic<unsigned char>> taken(helpers_join ? total : 0);
  std::atomic<std::size_t> done{0};
  std::atomic<std::size_t> slots{0};
  auto work = [&] {
    // Each thread takes the jobs of a phase from its own slot's body on (the main task body 0, the
    // first helper body 1, ...), so that a body's data stays in one core's caches from phase to
    // phase; the jobs it finds taken, another thread has.
    const std::size_t slot = slots.fetch_add(1, std::memory_order_relaxed);
    Clock::duration last_job{};
    for (std::size_t begin = 0; begin < total;) {
      const std::size_t r = begin / round;
      const bool body_phase = begin % round == 0;
      const std::size_t end = body_phase ? begin + nb : begin + 1;
      // Every job before the phase is done once `done` reaches its first ticket (no later one
      // finishes sooner). A thread takes a job only once its phase is open and runs it at once,
      // so one descheduled while it waits holds none. The wait is spun for as long as the
      // thread's last job took, and at least kSpinWait; longer (the phase before is long, a body
      // pass, or a thread was descheduled: a machine busy with other work), a helper whose jobs
      // are short leaves the rest of the frame to the others, and otherwise the thread blocks
      // until the next job is done (waking costs less than such a job).
      if (done.load(std::memory_order_acquire) < begin) {
        const auto limit = std::max(kSpinWait, last_job);
        for (auto since = Clock::now();;) {
          const std::size_t d = done.load(std::memory_order_acquire);
          if (d >= begin) break;
          if (Clock::now() - since < limit) continue;
          if (slot != 0 && last_job < kBlockFrom) return;
          done.wait(d, std::memory_order_acquire);
        }
      }
      const std::size_t n = end - begin;
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t t = begin + (slot + i) % n;
        if (!helpers_join) {
          run(t);
        } else {
          if (taken[t].exchange(1, std::memory_order_relaxed) != 0) continue;
          // Isolated: while a job waits on its own parallel work (a big colour, the body pass's
          // rounds), its thread must not take up a helper's task, whose jobs would wait on it.
          const auto t0 = Clock::now();
          tbb::this_task_arena::isolate([&] { run(t); });
          last_job = Clock::now() - t0;
        }
        done.fetch_add(1, std::memory_order_release);
        if (helpers_join) done.notify_all();
      }
      begin = r == S * K ? total : end;
    }
  };
  if (!helpers_join) {
    work();
    return;
  }
  tbb::task_group helpers;
  const auto threads = static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
  for (std::size_t h = 1; h < std::min(nb, threads); ++h) helpers.run(work);
  work();
  helpers.wait();
}

// The reference's pass (its step 3b) on the float state: each ordered pair whose boxes overlap, in
// body order, the pair's particles converted to double, pushed, and rounded back; pairs without a
// common body in parallel (below). A sleeping body
// in a pair that makes a contact is woken; while asleep its previous positions are its positions.
void OptimizedSimulation::body_contact_pass(const std::vector<int>& which, bool last_pass) {
  using Part = ref::BodyContacts::Part;
  const int nb = static_cast<int>(bodies_.size());
  std::vector<Aabb> boxes(bodies_.size());  // of the listed bodies (the others stay empty)
  auto take_boxes = [&] {
    for (int k : which) {
      const Body& b = bodies_[static_cast<std::size_t>(k)];
      const Aabb box = framed_box(b);
      boxes[static_cast<std::size_t>(k)] = box;
      note_escape(b, box);
    }
  };
  for (int k : which) contact_search_->invalidate(k);  // the sweeps moved it
  // A body's double positions are loaded at its first pair of the pass and kept equal to its float
  // ones from then on (a push is rounded to float and back), so later pairs need not load them.
  for (int k : which) loaded_[static_cast<std::size_t>(k)] = 0;
  auto load = [&](int k) {
    if (loaded_[static_cast<std::size_t>(k)]) return;
    const Body& b = bodies_[static_cast<std::size_t>(k)];
    framed_positions(b, p_.x.data(), p_.y.data(), p_.z.data(), xd_.data());     // xd_, xpd_: world-indexed
    framed_positions(b, p_.px.data(), p_.py.data(), p_.pz.data(), xpd_.data());  // the substep's start, for friction
    loaded_[static_cast<std::size_t>(k)] = 1;
  };
  // Its previous positions were set before the push (below), so the push enters its velocity.
  auto wake = [&](Body& b) {
    b.asleep = false;
    b.calm_frames = 0;
  };
  auto process = [&](int a, int c, Part part) {
    const Aabb& box_a = boxes[static_cast<std::size_t>(a)];
    const Aabb& box_c = boxes[static_cast<std::size_t>(c)];
    Body &A = bodies_[static_cast<std::size_t>(a)], &B = bodies_[static_cast<std::size_t>(c)];
    if (A.asleep && B.asleep) return;
    // resolve() pushes only boundary vertices of A inside both boxes (edges: whose boxes meet
    // both), and moves the contacts held from earlier passes: neither, nothing to do.
    auto held = held_[static_cast<std::size_t>(a)].find(c);
    const bool holds = held != held_[static_cast<std::size_t>(a)].end() && !held->second.empty();
    const Aabb region = Aabb::intersect(box_a, box_c);
    bool any = holds || (part == Part::Edges && !region.empty());
    if (!region.empty() && !any) any = any_vertex_in(A, body_contacts_->boundary_vertices(a), region);
    if (!any) return;
    if (!holds) held = held_[static_cast<std::size_t>(a)].try_emplace(c).first;  // only this pair's task touches held_[a]
    // A sleeping body's previous positions are its positions before anything moves it.
    for (Body* s : {&A, &B})
      if (s->asleep)
        for (auto i = static_cast<std::size_t>(s->v_begin); i < static_cast<std::size_t>(s->v_end); ++i) {
          p_.px[i] = p_.x[i];
          p_.py[i] = p_.y[i];
          p_.pz[i] = p_.z[i];
        }
    load(a);
    load(c);
    ref::BodyContacts::HeldList* list = &held->second;
    const int pushed = reference_contact_search_
                           ? body_contacts_->resolve(a, c, box_a, box_c, xd_.data(), wd_.data(), touched_.data(), xpd_.data(), list,
                                                     last_pass, part)
                           : contact_search_->resolve(a, c, box_a, box_c, xd_.data(), wd_.data(), touched_.data(), xpd_.data(), list,
                                                      last_pass, part);
    if (pushed == 0) return;
    store_framed(A);
    store_framed(B);
    wake(A);
    wake(B);
  };
  // The ordered pairs whose boxes overlap, in body order (the reference's order), each put in the
  // round after the last round that holds one of its bodies. A pair reads and writes only its two
  // bodies (their particles, touched flags and sleep state), so the pairs of one round commute
  // and run in parallel, while two pairs that share a body keep their order: the result is the
  // serial pass's, bit for bit, for any thread count.
  // As the reference, every pair's vertex contacts and then every pair's edge contacts, the boxes
  // taken again between the two.
  for (const Part part : {Part::Vertices, Part::Edges}) {
    if (part == Part::Edges && !ph_.edge_contacts) break;
    take_boxes();
    std::vector<std::vector<std::pair<int, int>>> rounds;
    std::vector<int> last(static_cast<std::size_t>(nb), -1);
    for (int a : which)
      for (int c : which) {
        if (a == c || body_contacts_->tied(a, c)) continue;  // tied by an attachment: no contacts
        const auto& held_a = held_[static_cast<std::size_t>(a)];
        const auto held = held_a.find(c);
        if (Aabb::intersect(boxes[static_cast<std::size_t>(a)], boxes[static_cast<std::size_t>(c)]).empty() &&
            (held == held_a.end() || held->second.empty()))
          continue;
        const int r = std::max(last[static_cast<std::size_t>(a)], last[static_cast<std::size_t>(c)]) + 1;
        if (r == static_cast<int>(rounds.size())) rounds.emplace_back();
        rounds[static_cast<std::size_t>(r)].emplace_back(a, c);
        last[static_cast<std::size_t>(a)] = last[static_cast<std::size_t>(c)] = r;
      }
    for (const auto& round : rounds) {
      if (round.size() == 1) {
        process(round[0].first, round[0].second, part);
        continue;
      }
      tbb::parallel_for(std::size_t{0}, round.size(),
                        [&](std::size_t k) { process(round[k].first, round[k].second, part); });
    }
  }
  wake_tie_groups(which);
}

void OptimizedSimulation::wake_tie_groups(const std::vector<int>& which) {
  for (int k : which) {
    const int g = tie_group_of_[static_cast<std::size_t>(k)];
    if (g < 0 || bodies_[static_cast<std::size_t>(k)].asleep) continue;
    for (int m : tie_groups_[static_cast<std::size_t>(g)]) {
      Body& b = bodies_[static_cast<std::size_t>(m)];
      if (!b.asleep) continue;
      // Not stepped since it fell asleep: its previous positions are its positions (velocity 0).
      for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i) {
        p_.px[i] = p_.x[i];
        p_.py[i] = p_.y[i];
        p_.pz[i] = p_.z[i];
      }
      b.asleep = false;
      b.calm_frames = 0;
    }
  }
}

void OptimizedSimulation::step_frame() {
  std::fill(touched_.begin(), touched_.end(), 0);
  // Recentring first where the islands are measured (body contacts); otherwise in the task that
  // steps the body (below), so that a body's particles are read by no other thread than the one
  // that steps it: BM_XpbdOptimized/4 0.218 / 0.219 -> 0.207 / 0.210 ms, /10 0.532 / 0.531 ->
  // 0.514 / 0.514 ms (alternated, medians of 7). A body's recentring reads and writes only its
  // own particles, so where it runs changes no bit.
  if (body_contacts_) tbb::parallel_for(std::size_t{0}, bodies_.size(), [&](std::size_t k) { recentre(bodies_[k]); });
  // The bodies that cannot touch another this frame step their whole frame as one task each (a
  // body's substeps read and write only its own particles); each island of those that may touch
  // one (islands_that_may_meet) steps its frame as one task, substep by substep with the body
  // pass between the halves. Pairs exist only within an island (a body's positions stay within
  // its grown box over the frame, which is checked: note_escape), and the pass takes an island's
  // pairs in the order it takes all pairs, so the result is that of stepping everything in
  // lockstep, bit for bit (test BodiesThatCannotMeetStepAloneWithTheSameBits). An island's bodies
  // stay close in the caches over its frame, as a lone body's do.
  std::vector<std::vector<int>> islands = islands_that_may_meet();
  join_attached(islands);
  auto everything = [&] {
    islands.assign(1, std::vector<int>(bodies_.size()));
    for (std::size_t k = 0; k < bodies_.size(); ++k) islands[0][k] = static_cast<int>(k);
  };
  if (lockstep_all_ && !islands.empty()) everything();
  auto step = [&] {
    std::vector<char> in_island(bodies_.size(), 0);
    for (const auto& island : islands)
      for (int k : island) in_island[static_cast<std::size_t>(k)] = 1;
    std::vector<std::size_t> alone;
    for (std::size_t k = 0; k < bodies_.size(); ++k)
      if (!in_island[k] && !bodies_[k].asleep) alone.push_back(k);
    // Fewer tasks than threads: an island's task takes a helper (step_island).
    const bool helped = alone.size() + islands.size() < static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
    tbb::parallel_for(std::size_t{0}, alone.size() + islands.size(), [&](std::size_t j) {
      if (j < alone.size()) {
        Body& b = bodies_[alone[j]];
        if (!body_contacts_) recentre(b);
        step_body(b);
        return;
      }
      if (!body_contacts_)
        for (int k : islands[j - alone.size()]) recentre(bodies_[static_cast<std::size_t>(k)]);
      step_island(islands[j - alone.size()], helped);
    });
  };
  // With body contacts, unless every body already steps in one island, the frame's start is kept
  // so that the frame can be stepped again in lockstep if a body leaves its grown box.
  watch_escape_ = body_contacts_.has_value() && bodies_.size() > 1 && !(islands.size() == 1 && islands[0].size() == bodies_.size());
  if (!watch_escape_) {
    step();
  } else {
    escaped_.store(false);
    Kept& k0 = kept_;
    k0.x = p_.x;  // into the buffers of the frame before: no allocation
    k0.y = p_.y;
    k0.z = p_.z;
    k0.vx = p_.vx;
    k0.vy = p_.vy;
    k0.vz = p_.vz;
    k0.bodies.resize(bodies_.size());
    for (std::size_t k = 0; k < bodies_.size(); ++k) {
      const Body& b = bodies_[k];
      k0.bodies[k].inverted = b.tets.inverted;
      k0.bodies[k].any_softened = b.edges.any_softened;
      k0.bodies[k].asleep = b.asleep;
      k0.bodies[k].calm_frames = b.calm_frames;
    }
    step();
    if (escaped_.load()) {
      // Back to the frame's start, and every body in lockstep. The edges' softened α is set again
      // from the inversion flags at the first substep (soften_inverted), the search's boxes are
      // measured again, the held contacts are cleared at each substep.
      p_.x = k0.x;
      p_.y = k0.y;
      p_.z = k0.z;
      p_.vx = k0.vx;
      p_.vy = k0.vy;
      p_.vz = k0.vz;
      for (std::size_t k = 0; k < bodies_.size(); ++k) {
        Body& b = bodies_[k];
        b.tets.inverted = k0.bodies[k].inverted;
        b.edges.any_softened = k0.bodies[k].any_softened || b.edges.any_softened;
        b.asleep = k0.bodies[k].asleep;
        b.calm_frames = k0.bodies[k].calm_frames;
        if (contact_search_) contact_search_->invalidate(static_cast<int>(k));
      }
      std::fill(touched_.begin(), touched_.end(), 0);
      watch_escape_ = false;
      everything();
      step();
    }
    watch_escape_ = false;
  }
  if (ph_.sleep_speed > 0) {
    // Sleep: every particle of the body slower than sleep_speed for sleep_frames frames (a body on
    // a moving pin never); a tie group all at once, when every body of it is calm.
    const float v2 = static_cast<float>(ph_.sleep_speed * ph_.sleep_speed);
    auto calm = [&](const Body& b) {
      if (!b.driven.empty()) return false;
      for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i)
        if (!(p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i] + p_.vz[i] * p_.vz[i] < v2)) return false;
      return true;
    };
    auto fall_asleep = [&](Body& b) {
      b.asleep = true;
      for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i)
        p_.vx[i] = p_.vy[i] = p_.vz[i] = 0;
    };
    tbb::parallel_for(std::size_t{0}, bodies_.size(), [&](std::size_t k) {
      Body& b = bodies_[k];
      if (b.asleep || b.attached) return;
      b.calm_frames = calm(b) ? b.calm_frames + 1 : 0;
      if (b.calm_frames >= ph_.sleep_frames) fall_asleep(b);
    });
    for (const auto& group : tie_groups_) {
      if (bodies_[static_cast<std::size_t>(group[0])].asleep) continue;  // all of it (it sleeps and wakes as one)
      bool all = true;
      for (int k : group) all = all && calm(bodies_[static_cast<std::size_t>(k)]);
      for (int k : group) {
        Body& b = bodies_[static_cast<std::size_t>(k)];
        b.calm_frames = all ? b.calm_frames + 1 : 0;
      }
      if (bodies_[static_cast<std::size_t>(group[0])].calm_frames >= ph_.sleep_frames)
        for (int k : group) fall_asleep(bodies_[static_cast<std::size_t>(k)]);
    }
  }
  int c = 0;
  for (char t : touched_) c += t;
  contacts_ = c;
  ++frames_done_;
}

SimState OptimizedSimulation::state() const {
  SimState s;
  const std::size_t n = slot_of_.size();
  s.x.resize(n);
  s.v.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(slot_of_[i]);
    s.v[i] = Vec3d(p_.vx[k], p_.vy[k], p_.vz[k]);
    s.x[i] = Vec3d(p_.x[k], p_.y[k], p_.z[k]);  // a particle in no body
  }
  for (const Body& b : bodies_)
    for (auto i = static_cast<std::size_t>(b.v_begin); i < static_cast<std::size_t>(b.v_end); ++i)
      s.x[i - static_cast<std::size_t>(b.shift)] = world(b, i);
  s.contacts = contacts_;
  return s;
}

class OptimizedBackend final : public SimulateBackend {
 public:
  std::string name() const override { return "optimized"; }
  BackendRole role() const override { return BackendRole::Optimized; }
  std::string description() const override {
    return std::string("XPBD, float SoA, coloured constraints, ") +
           (SOFTMARCH_SIMD_AVX2 ? (avx512_sweeps_available() ? "AVX2 (sweeps AVX-512)" : "AVX2") : "scalar lanes") +
           ", TBB over bodies (optimized/cpu/xpbd)";
  }
  std::unique_ptr<Simulation> create(const SoftBodyWorld& world, std::string* why) const override {
    if (world.physics.solver != Physics::Solver::GaussSeidel) {
      if (why) *why = "physics.solver \"direct\" is built in the reference backend only (reference/xpbd/direct.cpp)";
      return nullptr;
    }
    try {
      return std::make_unique<OptimizedSimulation>(world, OptimizedXpbdOptions{});
    } catch (const std::invalid_argument& e) {
      if (why) *why = e.what();
      return nullptr;
    }
  }
  std::vector<std::string> caveats(const SoftBodyWorld& world) const override { return float_caveats(world); }
};

}  // namespace

std::vector<std::string> float_caveats(const SoftBodyWorld& w) {
  const double g = w.physics.gravity.norm(), h = w.physics.dt / w.physics.substeps, pull = g * h * h;
  if (!(pull > 0)) return {};
  // The worst body: the largest coordinate relative to its origin (its box's half-extent, plus the
  // grid's half step), rounded by up to u X in each substep.
  const double u = std::ldexp(1.0, -24);
  double worst = 0, X_worst = 0;
  int body = -1, over = 0;
  const std::vector<SoftBodyRange> ranges = body_ranges(w);
  for (std::size_t b = 0; b < ranges.size(); ++b) {
    Aabb box;
    for (int i = ranges[b].vertex_begin; i < ranges[b].vertex_end; ++i) box.extend(w.x[static_cast<std::size_t>(i)]);
    if (box.empty()) continue;
    const double X = 0.5 * box.extent().maxCoeff() + 0.5 * kOriginGrid;
    const double ratio = 2 * u * X / pull;  // the bound on a resting body's relative sag error
    if (ratio <= 1) continue;
    ++over;
    if (ratio > worst) {
      worst = ratio;
      X_worst = X;
      body = static_cast<int>(b);
    }
  }
  if (body < 0) return {};
  char msg[640];
  std::snprintf(msg, sizeof msg,
                "/bodies/%d%s: the optimized backend's float positions (%.2g m from the body's origin) round by up to %.2g m "
                "in each substep, more than half of gravity's pull in one substep (g h^2 = %.2g m), so a resting body's sag "
                "and slow motions can be off by up to %.3g times gravity's own effect (docs/xpbd.md, the twin's float "
                "resolution); fewer substeps (h^2 at least 2 u X / g = %.2g s^2) or --impl reference (double) resolve it",
                body, over > 1 ? (" and " + std::to_string(over - 1) + " more").c_str() : "", X_worst, u * X_worst, pull, worst,
                2 * u * X_worst / g);
  return {msg};
}

SoftBodyWorld colour_ordered(const SoftBodyWorld& world) {
  SoftBodyWorld w = world;
  const std::vector<BodyOrder> order = plan(world);
  const std::vector<SoftBodyRange> ranges = body_ranges(world);
  for (std::size_t b = 0; b < ranges.size(); ++b) {
    // Active constraints first in colour order, then the inactive ones in their order.
    auto permute = [&](int begin, int end, const std::vector<int>& active, auto apply) {
      std::vector<int> perm = active;
      std::vector<char> used(static_cast<std::size_t>(end - begin), 0);
      for (int a : active) used[static_cast<std::size_t>(a - begin)] = 1;
      for (int i = begin; i < end; ++i)
        if (!used[static_cast<std::size_t>(i - begin)]) perm.push_back(i);
      for (std::size_t k = 0; k < perm.size(); ++k) apply(begin + static_cast<int>(k), perm[k]);
    };
    permute(ranges[b].edge_begin, ranges[b].edge_end, order[b].edges, [&](int to, int from) {
      const auto t = static_cast<std::size_t>(to), f = static_cast<std::size_t>(from);
      w.edges[t] = world.edges[f];
      w.edge_rest[t] = world.edge_rest[f];
      w.edge_compliance[t] = world.edge_compliance[f];
    });
    permute(ranges[b].tet_begin, ranges[b].tet_end, order[b].tets, [&](int to, int from) {
      const auto t = static_cast<std::size_t>(to), f = static_cast<std::size_t>(from);
      w.tets[t] = world.tets[f];
      w.tet_rest_volume[t] = world.tet_rest_volume[f];
      w.volume_compliance[t] = world.volume_compliance[f];
      w.tet_inv_rest[t] = world.tet_inv_rest[f];
      w.nh_mu[t] = world.nh_mu[f];
      w.nh_lambda[t] = world.nh_lambda[f];
    });
  }
  return w;
}

XpbdColouring colouring_summary(const SoftBodyWorld& world) {
  XpbdColouring c;
  c.edge_colour.assign(world.edges.size(), -1);
  c.tet_colour.assign(world.tets.size(), -1);
  for (const BodyOrder& b : plan(world)) {
    c.edge_colours = std::max(c.edge_colours, static_cast<int>(b.edge_starts.size()) - 1);
    c.tet_colours = std::max(c.tet_colours, static_cast<int>(b.tet_starts.size()) - 1);
    for (std::size_t k = 0; k + 1 < b.edge_starts.size(); ++k)
      for (int j = b.edge_starts[k]; j < b.edge_starts[k + 1]; ++j)
        c.edge_colour[static_cast<std::size_t>(b.edges[static_cast<std::size_t>(j)])] = static_cast<int>(k);
    for (std::size_t k = 0; k + 1 < b.tet_starts.size(); ++k)
      for (int j = b.tet_starts[k]; j < b.tet_starts[k + 1]; ++j)
        c.tet_colour[static_cast<std::size_t>(b.tets[static_cast<std::size_t>(j)])] = static_cast<int>(k);
  }
  return c;
}

bool avx512_sweeps_available() { return kHaveAvx512Build && cpu_has_avx512(); }

std::unique_ptr<Simulation> make_optimized_simulation(const SoftBodyWorld& world, const OptimizedXpbdOptions& opts) {
  return std::make_unique<OptimizedSimulation>(world, opts);
}

void register_simulate_backend(Registry& r) { r.add(std::make_unique<OptimizedBackend>()); }

}  // namespace softmarch::opt

