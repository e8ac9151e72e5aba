// The optimized sphere tracer (see raymarch.h for the plan). Sources beyond the reference's:
// - M. Keinert, C. Schied, M. Kass, M. Stamminger, "Enhanced sphere tracing", STAG 2014:
//   over-relaxed steps ω·r with the fall-back when the unbounding spheres of two successive
//   points stop overlapping (|r_i| + |r_{i−1}| < step), which never skips a surface.
//   (Bálint & Valasek 2018 generalise the same idea.)
// - Per-packet pruning of the union by bounding boxes: the objects a 4×2 block of rays can touch
//   come from a BVH over the boxes of {f ≤ c}; the spatial part of Keeter 2020's per-tile pruning.
// - Inside an object's program (M. Keeter, "Massively parallel rendering of complex closed-form
//   implicit surfaces", SIGGRAPH 2020, with Lipschitz bounds in place of its interval arithmetic):
//   a tree of pruned programs over the object's box (sdf_program.h PruneTree); each evaluation
//   of a packet's lanes runs the program of the smallest cell that holds their points, which
//   gives the full program's bits at those points (SdfProgram::prune says why).
// Why pruning is exact: outside an object's box its f exceeds c, so (1) an object whose box no
// ray of the packet crosses cannot be hit by those rays, and leaving it out of the minimum only
// lengthens steps that still never pass a remaining surface; (2) with c ≥ L·4(ε + h) it cannot
// win the minimum at the normal's tetrahedron taps either.
#include "optimized/cpu/raymarch.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cfloat>
#include <bit>
#include <chrono>
#include <cmath>

#include "optimized/cpu/sdf_program.h"
#include "optimized/cpu/simd.h"
#include "reference/raymarch/raymarch.h"
#include "reference/sdf/sdf.h"

namespace softmarch::opt {
namespace {

using simd::F8;
using simd::M8;
constexpr float kInfF = std::numeric_limits<float>::infinity();
constexpr int kTileW = 16, kTileH = 8;  // pixels per tile: 4 × 4 packets of 4 × 2

struct Object {
  bool sphere = false;
  float cx = 0, cy = 0, cz = 0, r = 0;  // sphere: world centre and radius
  int program = -1;                      // otherwise: index into programs
  int tree = -1;                         // its pruned programs by cell (index into trees), or -1
  float inv_l = 1;                       // 1 / Lipschitz bound
  int leaves = 1;
  bool bounded = true;
  float lo[3]{}, hi[3]{};                // box of {f ≤ c}
  Vec3f color{0.8f, 0.8f, 0.8f};
  bool multi_color = false;              // colour varies inside: ref::evaluate at the hit
  const SdfNode* node = nullptr;
};

struct BvhNode {
  float lo[3], hi[3];
  int first = 0, count = 0;  // leaf: objects order[first, first + count); inner: children first, first + 1
};

int count_leaves(const SdfNode& n) {
  if (is_primitive(n.kind)) return 1;
  int c = 0;
  for (const SdfNode& ch : n.children) c += count_leaves(ch);
  return c;
}

int count_colors(const SdfNode& n) {
  int c = n.color ? 1 : 0;
  for (const SdfNode& ch : n.children) c += count_colors(ch);
  return c;
}


struct Rays {
  F8 ox, oy, oz, dx, dy, dz;
};

struct Scratch {
  std::vector<Pt<F8>> P;
  std::vector<F8> D;
  std::vector<int> ids, ids2;
  std::vector<int> stack;
};

// Programs of this many instructions or more get a tree of pruned programs (PruneTree).
constexpr std::size_t kPruneMinInstructions = 16;

// The box of the lanes of m (false when none).
bool lane_box(F8 x, F8 y, F8 z, M8 m, float lo[3], float hi[3]) {
  const int b = simd::bits(m);
  if (!b) return false;
  alignas(32) float v[3][8];
  x.store(v[0]);
  y.store(v[1]);
  z.store(v[2]);
  for (int k = 0; k < 3; ++k) {
    lo[k] = kInfF;
    hi[k] = -kInfF;
    for (int l = 0; l < 8; ++l)
      if (b >> l & 1) {
        lo[k] = std::min(lo[k], v[k][l]);
        hi[k] = std::max(hi[k], v[k][l]);
      }
  }
  return true;
}

F8 powi(F8 x, int n) {
  F8 r(1.0f);
  while (n > 0) {
    if (n & 1) r = r * x;
    x = x * x;
    n >>= 1;
  }
  return r;
}

class OptRenderer final : public Renderer {
 public:
  OptRenderer(const Scene& scene, const OptimizedRaymarchOptions& opts) : scene_(scene), prune_(opts.prune) { build(); }
  RenderResult render(const Camera& camera, const RenderOptions& opts) const override;
  RaymarchLayout layout;

 private:
  void build();
  void build_bvh(int node, int first, int count);
  void query(const Rays& R, F8 tmin, F8 tmax, M8 active, float pad, Scratch& s, std::vector<int>& out, F8* enter,
             F8* exit) const;
  // `box`, when given, holds the points of the lanes that matter: each program is then its
  // pruning for the smallest cell of its tree that holds the box (the same bits there).
  F8 eval(const std::vector<int>& ids, F8 px, F8 py, F8 pz, F8* arg, Scratch& s, std::int64_t* evals,
          int nactive, const float (*box)[3] = nullptr) const;
  void trace_packet(const CameraFrame& fr, int I0, int J0, int Wb, int Hb, int s, bool shade_it, Image* color,
                    Image* depth, Image* normal, RenderStats* st, Scratch& sc) const;
  void shadow(const Light& l, const Rays& R, F8 tmax, M8 need, Scratch& sc, RenderStats* st, F8* factor) const;
  // Whether any of these objects has a tree of pruned programs.
  bool any_tree(const std::vector<int>& ids) const {
    return std::any_of(ids.begin(), ids.end(), [&](int id) { return objects_[static_cast<std::size_t>(id)].tree >= 0; });
  }

  Scene scene_;
  bool prune_ = true;
  std::vector<Object> objects_;
  std::vector<SdfProgram> programs_;
  std::vector<PruneTree> trees_;
  std::vector<int> unbounded_;
  std::vector<BvhNode> nodes_;
  std::vector<int> order_;
  float soft_pad_ = 0;  // box padding for soft-shadow rays (objects within the penumbra reach)
  int max_point_regs_ = 1, max_dist_regs_ = 1;
};

void OptRenderer::build() {
  if (!scene_.sdf) return;
  std::vector<const SdfNode*> nodes;
  union_objects(*scene_.sdf, &nodes);  // the objects (core/sdf_node.h)
  const RenderSettings& rs = scene_.render;
  Aabb all;
  for (const SdfNode* n : nodes) {
    Object o;
    o.node = n;
    o.leaves = count_leaves(*n);
    const double L = ref::lipschitz(*n);
    o.inv_l = static_cast<float>(1.0 / L);
    const double c = 4.0 * (rs.hit_epsilon + rs.normal_epsilon) * L;
    const Aabb box = ref::bounds(*n, c);
    o.bounded = box.bounded();
    for (int k = 0; k < 3; ++k) {
      o.lo[k] = static_cast<float>(box.lo[k]);
      o.hi[k] = static_cast<float>(box.hi[k]);
    }
    if (o.bounded) all = Aabb::merge(all, box);
    const int colors = count_colors(*n);
    o.multi_color = colors > 1 && !n->color;
    const Vec3d col = n->color ? *n->color : (colors == 1 ? ref::evaluate(*n, box.bounded() ? box.center() : Vec3d::Zero()).color
                                                           : ref::kDefaultColor);
    o.color = col.cast<float>();
    if (n->kind == SdfKind::Sphere) {
      o.sphere = true;
      o.cx = static_cast<float>(n->transform.translate.x());
      o.cy = static_cast<float>(n->transform.translate.y());
      o.cz = static_cast<float>(n->transform.translate.z());
      o.r = static_cast<float>(n->radius * n->transform.scale);
      ++layout.spheres;
    } else {
      o.program = static_cast<int>(programs_.size());
      programs_.emplace_back(*n);
      if (prune_ && o.bounded && programs_.back().code().size() >= kPruneMinInstructions) {
        o.tree = static_cast<int>(trees_.size());
        trees_.emplace_back(programs_.back(), o.lo, o.hi);
        layout.pruned_cells += static_cast<int>(trees_.back().cells());
      }
      max_point_regs_ = std::max(max_point_regs_, programs_.back().point_registers());
      max_dist_regs_ = std::max(max_dist_regs_, programs_.back().distance_registers());
      ++layout.programs;
    }
    if (o.multi_color) ++layout.multi_color;
    const int id = static_cast<int>(objects_.size());
    objects_.push_back(o);
    if (o.bounded) order_.push_back(id);
    else unbounded_.push_back(id);
  }
  layout.objects = static_cast<int>(objects_.size());
  layout.unbounded = static_cast<int>(unbounded_.size());
  // Soft shadows: an object at distance h from a shadow ray lowers the factor only while
  // k·h/t < 1, i.e. h < t/k; t ≤ the scene's extent (or max_distance) bounds the reach.
  double k_min = kInf;
  for (const Light& l : scene_.lights)
    if (l.shadow == Light::Shadow::Soft) k_min = std::min(k_min, l.softness);
  if (std::isfinite(k_min)) {
    const double reach = all.empty() ? rs.max_distance : std::min(rs.max_distance, all.extent().norm());
    soft_pad_ = static_cast<float>(reach / k_min);
  }
  if (!order_.empty()) {
    nodes_.reserve(2 * order_.size());
    nodes_.emplace_back();
    build_bvh(0, 0, static_cast<int>(order_.size()));
  }
  layout.bvh_nodes = static_cast<int>(nodes_.size());
}

// Top-down: split at the median of the centres along the box's longest axis; leaves ≤ 4 objects.
void OptRenderer::build_bvh(int node, int first, int count) {
  BvhNode b;
  for (int k = 0; k < 3; ++k) {
    b.lo[k] = kInfF;
    b.hi[k] = -kInfF;
  }
  for (int i = first; i < first + count; ++i) {
    const Object& o = objects_[static_cast<std::size_t>(order_[static_cast<std::size_t>(i)])];
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = std::min(b.lo[k], o.lo[k]);
      b.hi[k] = std::max(b.hi[k], o.hi[k]);
    }
  }
  if (count <= 4) {
    b.first = first;
    b.count = count;
    nodes_[static_cast<std::size_t>(node)] = b;
    return;
  }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (b.hi[k] - b.lo[k] > b.hi[axis] - b.lo[axis]) axis = k;
  const int mid = first + count / 2;
  auto centre = [&](int id) {
    const Object& o = objects_[static_cast<std::size_t>(id)];
    return o.lo[axis] + o.hi[axis];
  };
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                   [&](int a, int c) { return centre(a) < centre(c) || (centre(a) == centre(c) && a < c); });
  const int left = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  b.first = left;
  b.count = 0;
  nodes_[static_cast<std::size_t>(node)] = b;
  build_bvh(left, first, mid - first);
  build_bvh(left + 1, mid, first + count - mid);
}

// Slab test of 8 rays against a box padded by `pad`, clipped to [tmin, tmax].
inline M8 slab(const Rays& R, const F8& ix, const F8& iy, const F8& iz, const float* lo, const float* hi, float pad,
               F8 tmin, F8 tmax, M8 active, F8* tn, F8* tf) {
  const F8 x0 = (F8(lo[0] - pad) - R.ox) * ix, x1 = (F8(hi[0] + pad) - R.ox) * ix;
  const F8 y0 = (F8(lo[1] - pad) - R.oy) * iy, y1 = (F8(hi[1] + pad) - R.oy) * iy;
  const F8 z0 = (F8(lo[2] - pad) - R.oz) * iz, z1 = (F8(hi[2] + pad) - R.oz) * iz;
  *tn = simd::max(simd::max(simd::min(x0, x1), simd::min(y0, y1)), simd::max(simd::min(z0, z1), tmin));
  *tf = simd::min(simd::min(simd::max(x0, x1), simd::max(y0, y1)), simd::min(simd::max(z0, z1), tmax));
  return active && (*tn <= *tf);
}

void OptRenderer::query(const Rays& R, F8 tmin, F8 tmax, M8 active, float pad, Scratch& s, std::vector<int>& out,
                        F8* enter, F8* exit) const {
  out.clear();
  *enter = F8(kInfF);
  *exit = F8(-kInfF);
  const F8 one(1.0f);
  const F8 ix = one / R.dx, iy = one / R.dy, iz = one / R.dz;
  if (!nodes_.empty()) {
    s.stack.clear();
    s.stack.push_back(0);
    while (!s.stack.empty()) {
      const BvhNode& n = nodes_[static_cast<std::size_t>(s.stack.back())];
      s.stack.pop_back();
      F8 tn, tf;
      if (!simd::any(slab(R, ix, iy, iz, n.lo, n.hi, pad, tmin, tmax, active, &tn, &tf))) continue;
      if (n.count == 0) {
        s.stack.push_back(n.first + 1);
        s.stack.push_back(n.first);
        continue;
      }
      for (int i = n.first; i < n.first + n.count; ++i) {
        const int id = order_[static_cast<std::size_t>(i)];
        const Object& o = objects_[static_cast<std::size_t>(id)];
        const M8 h = slab(R, ix, iy, iz, o.lo, o.hi, pad, tmin, tmax, active, &tn, &tf);
        if (!simd::any(h)) continue;
        out.push_back(id);
        *enter = simd::select(h, simd::min(*enter, tn), *enter);
        *exit = simd::select(h, simd::max(*exit, tf), *exit);
      }
    }
  }
  for (int id : unbounded_) {
    out.push_back(id);
    *enter = simd::select(active, simd::min(*enter, tmin), *enter);
    *exit = simd::select(active, simd::max(*exit, tmax), *exit);
  }
  std::sort(out.begin(), out.end());  // the reference's order: ties go to the earlier object
}

F8 OptRenderer::eval(const std::vector<int>& ids, F8 px, F8 py, F8 pz, F8* arg, Scratch& s, std::int64_t* evals,
                     int nactive, const float (*box)[3]) const {
  F8 best(kInfF);
  for (int id : ids) {
    const Object& o = objects_[static_cast<std::size_t>(id)];
    F8 f;
    int leaves = o.leaves;
    if (o.sphere) {
      const F8 x = px - F8(o.cx), y = py - F8(o.cy), z = pz - F8(o.cz);
      f = simd::sqrt(x * x + y * y + z * z) - F8(o.r);
    } else {
      const SdfProgram& p = programs_[static_cast<std::size_t>(o.program)];
      const std::vector<Instr>& code =
          (box && o.tree >= 0) ? trees_[static_cast<std::size_t>(o.tree)].code_for(box[0], box[1], &leaves) : p.code();
      s.P[0] = {px, py, pz};
      interpret<F8, M8>(code.data(), static_cast<int>(code.size()), s.P.data(), s.D.data());
      f = s.D[static_cast<std::size_t>(p.root())] * F8(o.inv_l);
    }
    if (arg) *arg = simd::select(f < best, F8(static_cast<float>(id)), *arg);
    best = simd::min(best, f);
    *evals += static_cast<std::int64_t>(leaves) * nactive;
  }
  return best;
}

// Marches the shadow rays R (unit directions) of the lanes in `need` over (0, tmax); writes the
// factor per lane (1 where not needed); counts into st.
void OptRenderer::shadow(const Light& l, const Rays& R, F8 tmax, M8 need, Scratch& sc, RenderStats* st,
                          F8* factor) const {
  const RenderSettings& rs = scene_.render;
  const bool soft = l.shadow == Light::Shadow::Soft;
  F8 enter, exit;
  query(R, F8(0.0f), tmax, need, soft ? soft_pad_ : 0.0f, sc, sc.ids2, &enter, &exit);
  M8 active = need && (enter <= exit);
  F8 t = simd::select(active, enter, F8(0.0f));
  const bool pruning = any_tree(sc.ids2);
  const F8 tend = exit, eps(static_cast<float>(rs.hit_epsilon)), k(static_cast<float>(l.softness));
  F8 res(1.0f), ph(1e20f);
  const F8 zero(0.0f);
  int it = 0;
  for (; it < rs.max_steps && simd::any(active); ++it) {
    const int na = std::popcount(static_cast<unsigned>(simd::bits(active)));
    const F8 qx = R.ox + t * R.dx, qy = R.oy + t * R.dy, qz = R.oz + t * R.dz;
    float box[2][3];
    const bool boxed = pruning && lane_box(qx, qy, qz, active, box[0], box[1]);
    const F8 h = eval(sc.ids2, qx, qy, qz, nullptr, sc, &st->sdf_evaluations, na, boxed ? box : nullptr);
    const M8 blocked = active && (h < eps);
    res = simd::select(blocked, zero, res);
    active = simd::andnot(active, blocked);
    if (soft) {
      const F8 y = h * h / (F8(2.0f) * ph);
      const F8 d = simd::sqrt(simd::max(zero, h * h - y * y));
      const F8 ty = t - y;
      const M8 upd = active && (ty > zero);
      res = simd::select(upd, simd::min(res, k * d / simd::select(upd, ty, F8(1.0f))), res);
      ph = simd::select(active, h, ph);
    }
    t = simd::select(active, t + h, t);
    active = simd::andnot(active, t > tend);
  }
  if (simd::any(active)) st->shadow_capped += std::popcount(static_cast<unsigned>(simd::bits(active)));
  *factor = simd::select(need, simd::clamp(res, zero, F8(1.0f)), F8(1.0f));
}

void OptRenderer::trace_packet(const CameraFrame& fr, int I0, int J0, int Wb, int Hb, int s, bool shade_it,
                               Image* color, Image* depth, Image* normal, RenderStats* st, Scratch& sc) const {
  const RenderSettings& rs = scene_.render;
  alignas(32) float lx[8], ly[8];
  int valid_bits = 0;
  for (int l = 0; l < 8; ++l) {
    const int I = I0 + (l & 3), J = J0 + (l >> 2);
    lx[l] = static_cast<float>((std::min(I, Wb - 1) + 0.5) / s);
    ly[l] = static_cast<float>((std::min(J, Hb - 1) + 0.5) / s);
    if (I < Wb && J < Hb) valid_bits |= 1 << l;
  }
  const M8 valid = simd::from_bits(valid_bits);
  const int nvalid = std::popcount(static_cast<unsigned>(valid_bits));
  // Directions: d = normalize(f + sx·r + sy·u) (core/render.h's camera), in float lanes.
  const F8 X = F8::load(lx), Y = F8::load(ly);
  const F8 sx = (F8(2.0f) * X / F8(static_cast<float>(fr.width)) - F8(1.0f)) * F8(static_cast<float>(fr.tan_half_fov * fr.aspect));
  const F8 sy = (F8(1.0f) - F8(2.0f) * Y / F8(static_cast<float>(fr.height))) * F8(static_cast<float>(fr.tan_half_fov));
  Rays R;
  {
    const F8 dx = F8(float(fr.f.x())) + sx * F8(float(fr.r.x())) + sy * F8(float(fr.u.x()));
    const F8 dy = F8(float(fr.f.y())) + sx * F8(float(fr.r.y())) + sy * F8(float(fr.u.y()));
    const F8 dz = F8(float(fr.f.z())) + sx * F8(float(fr.r.z())) + sy * F8(float(fr.u.z()));
    const F8 inv = F8(1.0f) / simd::sqrt(dx * dx + dy * dy + dz * dz);
    R = {F8(float(fr.eye.x())), F8(float(fr.eye.y())), F8(float(fr.eye.z())), dx * inv, dy * inv, dz * inv};
  }
  st->rays += nvalid;
  const F8 zero(0.0f), one(1.0f), eps(static_cast<float>(rs.hit_epsilon));
  F8 enter(kInfF), exit(-kInfF);
  if (!objects_.empty())
    query(R, zero, F8(static_cast<float>(rs.max_distance)), valid, 0.0f, sc, sc.ids, &enter, &exit);
  else
    sc.ids.clear();
  M8 active = valid && (enter <= exit);
  const bool pruning = any_tree(sc.ids);
  M8 hit = simd::from_bits(0), inside = hit;
  F8 t = simd::select(active, enter, zero);
  const F8 tend = exit;
  F8 omega(rs.relaxed ? static_cast<float>(rs.relaxation) : 1.0f), prev = zero, step = zero, steps = zero;
  for (int it = 0; it < rs.max_steps && simd::any(active); ++it) {
    const int na = std::popcount(static_cast<unsigned>(simd::bits(active)));
    const F8 qx = R.ox + t * R.dx, qy = R.oy + t * R.dy, qz = R.oz + t * R.dz;
    float box[2][3];
    const bool boxed = pruning && lane_box(qx, qy, qz, active, box[0], box[1]);
    const F8 r = eval(sc.ids, qx, qy, qz, nullptr, sc, &st->sdf_evaluations, na, boxed ? box : nullptr);
    steps = simd::select(active, steps + one, steps);
    if (it == 0) {  // the ray starts inside a solid (its box was entered at t = 0)
      inside = active && (t == zero) && (r < zero);
      active = simd::andnot(active, inside);
    }
    // Keinert et al.: the relaxed step failed when the two unbounding spheres do not overlap.
    const M8 fail = (omega > one) && ((r < zero) || (simd::abs(r) + prev < step));
    const M8 h = simd::andnot(active && (r < eps), fail);
    hit = hit || h;
    active = simd::andnot(active, h);
    const F8 new_step = simd::select(fail, step - omega * step, r * omega);
    const F8 t_safe = t + simd::select(fail, new_step, r);  // verified empty up to here
    omega = simd::select(fail, one, omega);
    prev = simd::abs(r);
    step = new_step;
    t = simd::select(active, t + new_step, t);
    active = simd::andnot(active, t_safe > tend);
  }
  const M8 capped = active;
  const M8 missed = simd::andnot(simd::andnot(valid, hit || inside), capped);
  const int hb = simd::bits(hit), ib = simd::bits(inside), cb = simd::bits(capped), mb = simd::bits(missed);
  st->hits += std::popcount(static_cast<unsigned>(hb));
  st->started_inside += std::popcount(static_cast<unsigned>(ib));
  st->capped += std::popcount(static_cast<unsigned>(cb));
  st->misses += std::popcount(static_cast<unsigned>(mb));
  alignas(32) float ts[8], ns[8];
  t.store(ts);
  steps.store(ns);
  for (int l = 0; l < 8; ++l)
    if (valid_bits >> l & 1) st->add_steps(static_cast<int>(ns[l]));

  // Colour and depth of each lane.
  alignas(32) float cr[8], cg[8], cbl[8];
  const Vec3f bg = rs.background.cast<float>();
  for (int l = 0; l < 8; ++l) {
    cr[l] = bg.x();
    cg[l] = bg.y();
    cbl[l] = bg.z();
    if (cb >> l & 1) {
      cr[l] = 1.0f;
      cg[l] = 0.0f;
      cbl[l] = 1.0f;
    }
  }
  const M8 surf = hit || inside;
  alignas(32) float nxs[8]{}, nys[8]{}, nzs[8]{};
  if ((shade_it || normal) && simd::any(surf)) {
    const int ns_ = std::popcount(static_cast<unsigned>(simd::bits(surf)));
    const F8 px = R.ox + t * R.dx, py = R.oy + t * R.dy, pz = R.oz + t * R.dz;
    // Normal: the tetrahedron technique at offset h; −d for rays that start inside.
    const float h = static_cast<float>(rs.normal_epsilon);
    static const float K[4][3] = {{1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {1, 1, 1}};
    F8 nx = zero, ny = zero, nz = zero;
    const int nh = std::popcount(static_cast<unsigned>(hb));
    if (hb) {
      // The taps of the hit lanes lie in the box of their points grown by h (and a few ulps).
      float box[2][3];
      bool boxed = pruning && lane_box(px, py, pz, hit, box[0], box[1]);
      for (int c = 0; boxed && c < 3; ++c) {
        const float pad = h + 4 * FLT_EPSILON * std::max(std::abs(box[0][c]), std::abs(box[1][c]));
        box[0][c] -= pad;
        box[1][c] += pad;
      }
      for (const auto& k : K) {
        const F8 f = eval(sc.ids, px + F8(h * k[0]), py + F8(h * k[1]), pz + F8(h * k[2]), nullptr, sc,
                          &st->sdf_evaluations, nh, boxed ? box : nullptr);
        nx = nx + F8(k[0]) * f;
        ny = ny + F8(k[1]) * f;
        nz = nz + F8(k[2]) * f;
      }
    }
    const F8 len = simd::sqrt(nx * nx + ny * ny + nz * nz);
    const M8 ok = len > zero;
    nx = simd::select(ok, nx / simd::select(ok, len, one), zero);
    ny = simd::select(ok, ny / simd::select(ok, len, one), one);
    nz = simd::select(ok, nz / simd::select(ok, len, one), zero);
    nx = simd::select(inside, -R.dx, nx);
    ny = simd::select(inside, -R.dy, ny);
    nz = simd::select(inside, -R.dz, nz);
    nx.store(nxs);
    ny.store(nys);
    nz.store(nzs);
    if (shade_it) {
      F8 arg(0.0f);
      eval(sc.ids, px, py, pz, &arg, sc, &st->sdf_evaluations, ns_);
      // Albedo of the winning object (per lane; ref::evaluate only for multi-coloured objects).
      alignas(32) float ar[8], ag[8], ab[8], args[8], pxs[8], pys[8], pzs[8];
      arg.store(args);
      px.store(pxs);
      py.store(pys);
      pz.store(pzs);
      const int sb = simd::bits(surf);
      for (int l = 0; l < 8; ++l) {
        Vec3f c(0.8f, 0.8f, 0.8f);
        if (sb >> l & 1) {
          const Object& o = objects_[static_cast<std::size_t>(args[l])];
          c = o.multi_color ? ref::evaluate(*o.node, Vec3d(pxs[l], pys[l], pzs[l])).color.cast<float>() : o.color;
        }
        ar[l] = c.x();
        ag[l] = c.y();
        ab[l] = c.z();
      }
      F8 ao = one;
      if (rs.ambient_occlusion) {
        st->ao_rays += ns_;
        Rays A{px, py, pz, nx, ny, nz};
        F8 e0, e1;
        query(A, zero, F8(0.13f), surf, 0.14f, sc, sc.ids2, &e0, &e1);
        F8 occ = zero, sca = one;
        for (int i = 0; i < 5; ++i) {
          const float hh = 0.01f + 0.12f * static_cast<float>(i) / 4.0f;
          const F8 f = eval(sc.ids2, px + F8(hh) * nx, py + F8(hh) * ny, pz + F8(hh) * nz, nullptr, sc,
                            &st->sdf_evaluations, ns_);
          occ = occ + (F8(hh) - f) * sca;
          sca = sca * F8(0.95f);
        }
        ao = simd::clamp(one - F8(3.0f) * occ, zero, one);
      }
      // Shading (core/render.h shade()), lane-wise.
      F8 dr = F8(static_cast<float>(rs.ambient)) * ao, dg = dr, db = dr, sr = zero, sg = zero, sbb = zero;
      for (const Light& l : scene_.lights) {
        F8 Lx, Ly, Lz, dist(kInfF);
        if (l.type == Light::Type::Directional) {
          const Vec3f L = (-l.direction.normalized()).cast<float>();
          Lx = F8(L.x());
          Ly = F8(L.y());
          Lz = F8(L.z());
        } else {
          Lx = F8(static_cast<float>(l.position.x())) - px;
          Ly = F8(static_cast<float>(l.position.y())) - py;
          Lz = F8(static_cast<float>(l.position.z())) - pz;
          dist = simd::sqrt(Lx * Lx + Ly * Ly + Lz * Lz);
          const M8 pos = dist > zero;
          const F8 inv = one / simd::select(pos, dist, one);
          Lx = simd::select(pos, Lx * inv, zero);
          Ly = simd::select(pos, Ly * inv, one);
          Lz = simd::select(pos, Lz * inv, zero);
        }
        const F8 ndl = nx * Lx + ny * Ly + nz * Lz;
        const M8 lit = surf && (ndl > zero);
        if (!simd::any(lit)) continue;
        F8 sfac = one;
        if (l.shadow != Light::Shadow::None) {
          st->shadow_rays += std::popcount(static_cast<unsigned>(simd::bits(lit)));
          const F8 off(static_cast<float>(ref::kShadowOffsetEpsilons * rs.hit_epsilon));
          Rays S{px + off * nx, py + off * ny, pz + off * nz, Lx, Ly, Lz};
          shadow(l, S, simd::min(dist, F8(static_cast<float>(rs.max_distance))), lit, sc, st, &sfac);
        }
        const F8 rad = F8(static_cast<float>(l.intensity)) * sfac;
        const F8 rr = rad * F8(static_cast<float>(l.color.x())), rg = rad * F8(static_cast<float>(l.color.y())),
                 rb = rad * F8(static_cast<float>(l.color.z()));
        dr = dr + simd::select(lit, ndl * rr, zero);
        dg = dg + simd::select(lit, ndl * rg, zero);
        db = db + simd::select(lit, ndl * rb, zero);
        F8 hx = Lx - R.dx, hy = Ly - R.dy, hz = Lz - R.dz;
        const F8 hl = simd::sqrt(hx * hx + hy * hy + hz * hz);
        const F8 ihl = one / simd::select(hl > zero, hl, one);
        const F8 ndh = simd::max(zero, (nx * hx + ny * hy + nz * hz) * ihl);
        const F8 p = powi(ndh, rs.shininess);
        sr = sr + simd::select(lit, p * rr, zero);
        sg = sg + simd::select(lit, p * rg, zero);
        sbb = sbb + simd::select(lit, p * rb, zero);
      }
      const F8 ks(static_cast<float>(rs.specular));
      const F8 outr = F8::load(ar) * dr + ks * sr, outg = F8::load(ag) * dg + ks * sg, outb = F8::load(ab) * db + ks * sbb;
      alignas(32) float o_r[8], o_g[8], o_b[8];
      outr.store(o_r);
      outg.store(o_g);
      outb.store(o_b);
      for (int l = 0; l < 8; ++l)
        if (sb >> l & 1) {
          cr[l] = o_r[l];
          cg[l] = o_g[l];
          cbl[l] = o_b[l];
        }
    }
  }
  for (int l = 0; l < 8; ++l) {
    if (!(valid_bits >> l & 1)) continue;
    const int I = I0 + (l & 3), J = J0 + (l >> 2);
    if (color) {
      color->at(I, J, 0) = cr[l];
      color->at(I, J, 1) = cg[l];
      color->at(I, J, 2) = cbl[l];
    }
    if (normal && (simd::bits(surf) >> l & 1)) {
      normal->at(I, J, 0) = nxs[l];
      normal->at(I, J, 1) = nys[l];
      normal->at(I, J, 2) = nzs[l];
    }
    if (depth) {
      float dv = kInfF;
      if (hb >> l & 1) dv = ts[l];
      if (ib >> l & 1) dv = 0.0f;
      if (cb >> l & 1) dv = std::numeric_limits<float>::quiet_NaN();
      depth->at(I, J) = dv;
    }
  }
}

RenderResult OptRenderer::render(const Camera& camera, const RenderOptions& opts) const {
  const auto start = std::chrono::steady_clock::now();
  const int W = render_width(camera, opts), H = render_height(camera, opts);
  const int s = scene_.render.supersample;
  RenderResult out;
  out.depth = Image(W, H, 1, kInfF);
  const CameraFrame fr(camera, W, H);
  tbb::task_arena arena(opts.threads > 0 ? opts.threads : tbb::task_arena::automatic);
  auto pass = [&](int ss, bool shade_it, Image* color, Image* depth, Image* normal) {
    const int Wb = W * ss, Hb = H * ss;
    const int tx = (Wb + kTileW - 1) / kTileW, ty = (Hb + kTileH - 1) / kTileH;
    std::vector<RenderStats> tile_stats(static_cast<std::size_t>(tx) * ty);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty), [&](const tbb::blocked_range<int>& range) {
        Scratch sc;
        sc.P.resize(static_cast<std::size_t>(max_point_regs_));
        sc.D.resize(static_cast<std::size_t>(max_dist_regs_));
        for (int tile = range.begin(); tile != range.end(); ++tile) {
          const int X0 = (tile % tx) * kTileW, Y0 = (tile / tx) * kTileH;
          for (int J = Y0; J < std::min(Y0 + kTileH, Hb); J += 2)
            for (int I = X0; I < std::min(X0 + kTileW, Wb); I += 4)
              trace_packet(fr, I, J, Wb, Hb, ss, shade_it, color, depth, normal, &tile_stats[static_cast<std::size_t>(tile)], sc);
        }
      });
    });
    for (const RenderStats& ts : tile_stats) out.stats.merge(ts);
  };
  const bool shade_it = !opts.depth_only;
  if (shade_it) out.normal = Image(W, H, 3, 0.0f);
  Image* normal = shade_it ? &out.normal : nullptr;
  Image big(W * s, H * s, 3);
  pass(s, shade_it, &big, s == 1 ? &out.depth : nullptr, s == 1 ? normal : nullptr);
  out.color = downsample(big, s);
  if (s > 1) pass(1, false, nullptr, &out.depth, normal);  // depth and normal of the pixel-centre rays
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

class OptRenderBackend final : public RenderBackend {
 public:
  std::string name() const override { return "optimized"; }
  BackendRole role() const override { return BackendRole::Optimized; }
  std::string description() const override {
#if SOFTMARCH_SIMD_AVX2
    return "optimized/cpu: objects + BVH packet pruning, relaxed stepping, AVX2 8 rays, TBB tiles";
#else
    return "optimized/cpu: objects + BVH packet pruning, relaxed stepping, scalar 8-lane fallback, TBB tiles";
#endif
  }
  std::unique_ptr<Renderer> prepare(const Scene& scene, std::string*) const override {
    return make_optimized_renderer(scene);
  }
};

}  // namespace

std::unique_ptr<Renderer> make_optimized_renderer(const Scene& scene, RaymarchLayout* layout,
                                                  const OptimizedRaymarchOptions& opts) {
  auto r = std::make_unique<OptRenderer>(scene, opts);
  if (layout) *layout = r->layout;
  return r;
}

void register_render_backend(Registry& r) { r.add(std::make_unique<OptRenderBackend>()); }

}  // namespace softmarch::opt
