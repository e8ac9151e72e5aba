// Flat-program SDF evaluation. compile() walks the tree once: a transform becomes a TRANSFORM
// instruction producing a new point register, a primitive reads a point register and writes a
// distance register, an operator combines distance registers; SCALE multiplies by a transform's
// uniform scale after its subtree. evaluation runs the instructions in order over 8 lanes.
#include "optimized/cpu/sdf_program.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "optimized/cpu/sdf_interp.h"
#include "optimized/cpu/simd.h"
#include "reference/sdf/sdf.h"

namespace softmarch::opt {

using simd::F8;
using simd::M8;

namespace {
float f(double v) { return static_cast<float>(v); }
// A primitive's instruction (not a transform, scale, copy or operator).
bool is_leaf(const Instr& in) {
  return in.op != kTransform && in.op != kScale && in.op != kCopy && is_primitive(static_cast<SdfKind>(in.op));
}
}  // namespace

SdfProgram::SdfProgram(const SdfNode& tree) {
  root_ = compile(tree, 0);
  translate_.resize(code_.size(), Vec3d::Zero());
  for (const Instr& in : code_) leaves_ += is_leaf(in) ? 1 : 0;
}

// Appends `in` (dst is set here, a new distance register) with the world Lipschitz bound of its
// value: `lipschitz` is the bound in the units of its frame (the point register it reads), so the
// world bound is that over the frame's scale.
int SdfProgram::emit(const Instr& in, double lipschitz) {
  Instr x = in;
  x.dst = n_dist_++;
  const double scale = point_scale_[static_cast<std::size_t>(in.point)];
  lip_.push_back(lipschitz / scale);
  frame_.push_back(scale);
  code_.push_back(x);
  return x.dst;
}

int SdfProgram::compile(const SdfNode& n, int point_reg) {
  int pr = point_reg;
  if (!n.transform.identity()) {
    Instr t{kTransform, n_point_++, point_reg, 0, 0, {}};
    const Mat3d Rt = n.transform.rotation().transpose();
    for (int i = 0; i < 9; ++i) t.p[i] = f(Rt(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) t.p[9 + i] = f(n.transform.translate[i]);
    t.p[12] = f(1.0 / n.transform.scale);
    code_.push_back(t);
    translate_.resize(code_.size(), Vec3d::Zero());
    translate_.back() = n.transform.translate;
    point_scale_.push_back(point_scale_[static_cast<std::size_t>(point_reg)] * n.transform.scale);
    pr = t.dst;
  }
  // The node's own bound, in its frame (uniform scaling keeps a Lipschitz bound).
  const double L = ref::lipschitz(n);
  Instr in{static_cast<int>(n.kind), -1, -1, -1, pr, {}};
  if (is_primitive(n.kind)) {
    switch (n.kind) {
      case SdfKind::Sphere: in.p[0] = f(n.radius); break;
      case SdfKind::Box:
      case SdfKind::RoundBox:
        for (int i = 0; i < 3; ++i) in.p[i] = f(n.half_extents[i]);
        in.p[3] = f(n.kind == SdfKind::RoundBox ? n.radius : 0.0);
        break;
      case SdfKind::Plane:
        for (int i = 0; i < 3; ++i) in.p[i] = f(n.normal[i]);
        in.p[3] = f(n.offset);
        break;
      case SdfKind::Torus: in.p[0] = f(n.major_radius), in.p[1] = f(n.minor_radius); break;
      case SdfKind::Capsule: {
        const Vec3d ba = n.b - n.a;
        for (int i = 0; i < 3; ++i) in.p[i] = f(n.a[i]), in.p[3 + i] = f(ba[i]);
        const double bb = ba.dot(ba);
        in.p[6] = f(bb > 0 ? 1.0 / bb : 0.0);
        in.p[7] = f(n.radius);
        break;
      }
      case SdfKind::CappedCylinder: in.p[0] = f(n.radius), in.p[1] = f(n.half_height); break;
      case SdfKind::CappedCone: {
        const double h = n.half_height, r1 = n.radius_bottom, r2 = n.radius_top;
        in.p[0] = f(h), in.p[1] = f(r1), in.p[2] = f(r2);
        in.p[3] = f(1.0 / ((r2 - r1) * (r2 - r1) + 4 * h * h));
        break;
      }
      case SdfKind::Ellipsoid:
        for (int i = 0; i < 3; ++i) in.p[i] = f(1.0 / n.radii[i]);
        in.p[6] = f(n.radii.minCoeff());
        break;
      case SdfKind::Octahedron: in.p[0] = f(n.size); break;
      default: break;
    }
    in.dst = emit(in, L);
  } else {
    std::vector<int> regs;
    for (const SdfNode& c : n.children) regs.push_back(compile(c, pr));
    if (regs.empty()) return -1;  // the scene reader refuses operators without children
    in.a = regs[0];
    switch (n.kind) {
      case SdfKind::Union:
      case SdfKind::Intersection:
      case SdfKind::Subtraction: {
        // fold left: dst = op(dst, child_i)
        // (the bound of min or max of two is the larger of theirs)
        int acc = regs[0];
        for (std::size_t i = 1; i < regs.size(); ++i) {
          const double l = std::max(lip_[static_cast<std::size_t>(acc)], lip_[static_cast<std::size_t>(regs[i])]) *
                           point_scale_[static_cast<std::size_t>(pr)];
          acc = emit(Instr{static_cast<int>(n.kind), -1, acc, regs[i], pr, {}}, l);
        }
        if (regs.size() == 1)
          acc = emit(Instr{kCopy, -1, acc, -1, pr, {}}, lip_[static_cast<std::size_t>(acc)] * point_scale_[static_cast<std::size_t>(pr)]);
        in.dst = acc;
        break;
      }
      case SdfKind::SmoothUnion:
      case SdfKind::SmoothSubtraction:
      case SdfKind::SmoothIntersection:
      case SdfKind::Mask:
        in.b = regs[1];
        in.p[0] = f(n.k);
        in.dst = emit(in, L);
        break;
      case SdfKind::Round: in.p[0] = f(n.radius); in.dst = emit(in, L); break;
      case SdfKind::Onion: in.p[0] = f(n.thickness); in.dst = emit(in, L); break;
      case SdfKind::Displace:
        in.p[0] = f(n.amplitude);
        in.p[1] = f(n.frequency);
        in.dst = emit(in, L);
        break;
      case SdfKind::Clip:
        for (int i = 0; i < 3; ++i) in.p[i] = f(n.normal[i]);
        in.p[3] = f(n.offset);
        in.dst = emit(in, L);
        break;
      default: break;
    }
  }
  if (!n.transform.identity()) {
    Instr s{kScale, -1, in.dst, -1, point_reg, {}};  // back in the parent's frame: the same world bound
    s.p[0] = f(n.transform.scale);
    return emit(s, lip_[static_cast<std::size_t>(in.dst)] * point_scale_[static_cast<std::size_t>(point_reg)]);
  }
  return in.dst;
}

bool SdfProgram::prune(const float centre[3], float radius, std::vector<Instr>* out, int* leaves) const {
  return prune(code_, centre, radius, out, leaves);
}

bool SdfProgram::prune(const std::vector<Instr>& from, const float centre[3], float radius, std::vector<Instr>* out,
                       int* leaves) const {
  const int n = static_cast<int>(from.size());
  // Scratch reused per thread: no allocation per call once grown.
  thread_local std::vector<Pt<float>> P;
  thread_local std::vector<float> D;
  thread_local std::vector<Instr> code;
  thread_local std::vector<char> need_d, need_p, keep;
  P.resize(static_cast<std::size_t>(n_point_));
  D.resize(static_cast<std::size_t>(std::max(n_dist_, 1)));
  P[0] = {centre[0], centre[1], centre[2]};
  interpret<float, bool>(from.data(), n, P.data(), D.data());
  const float c_norm = std::sqrt(centre[0] * centre[0] + centre[1] * centre[1] + centre[2] * centre[2]);
  // The interval of register r over the ball, in its frame's units, widened by 2e: e bounds the
  // float evaluation's error at a point (32 ε of the magnitudes it combines: the point's
  // coordinates in the frame, and the value), once at the centre and once at the point.
  auto interval = [&](int r, float* lo, float* hi) {
    const auto u = static_cast<std::size_t>(r);
    const float v = D[u], frame = static_cast<float>(frame_[u]);
    const float e = 32 * FLT_EPSILON * ((c_norm + radius) / frame + std::abs(v) + 1.0f);
    // g(x) = f(x_frame), x_frame = Rᵀ(x − t)/S: |g(x) − g(c)| ≤ L_frame |x − c| / S = lip |x − c|.
    const float w = static_cast<float>(lip_[u]) * radius;
    *lo = v - w - 2 * e;
    *hi = v + w + 2 * e;
    return std::isfinite(*lo) && std::isfinite(*hi);
  };
  code.assign(from.begin(), from.end());
  need_d.assign(D.size(), 0);
  need_p.assign(P.size(), 0);
  keep.assign(static_cast<std::size_t>(n), 0);
  need_d[static_cast<std::size_t>(root_)] = 1;
  bool pruned = false;
  for (int i = n - 1; i >= 0; --i) {
    Instr& in = code[static_cast<std::size_t>(i)];
    if (in.op == kTransform) {
      if (!need_p[static_cast<std::size_t>(in.dst)]) continue;
      keep[static_cast<std::size_t>(i)] = 1;
      need_p[static_cast<std::size_t>(in.a)] = 1;
      continue;
    }
    if (!need_d[static_cast<std::size_t>(in.dst)]) continue;
    keep[static_cast<std::size_t>(i)] = 1;
    const auto kind = static_cast<SdfKind>(in.op);
    const bool is_min = in.op == static_cast<int>(SdfKind::Union);
    const bool is_max = in.op == static_cast<int>(SdfKind::Intersection) || in.op == static_cast<int>(SdfKind::Mask);
    const bool is_sub = in.op == static_cast<int>(SdfKind::Subtraction);
    float alo = 0, ahi = 0, blo = 0, bhi = 0;
    if ((is_min || is_max || is_sub) && interval(in.a, &alo, &ahi) && interval(in.b, &blo, &bhi)) {
      if (is_sub) {  // max(a, −b)
        const float nlo = -bhi, nhi = -blo;
        blo = nlo;
        bhi = nhi;
      }
      // vmin(a, b) = a < b ? a : b and vmax(a, b) = a > b ? a : b: a strict order over the whole
      // ball picks the same operand at every point.
      const bool a_wins = is_min ? ahi < blo : alo > bhi;
      const bool b_wins = is_min ? bhi < alo : blo > ahi;
      if (a_wins || b_wins) {
        pruned = true;
        const int src = a_wins ? in.a : in.b;
        const bool negate = b_wins && is_sub;
        in = Instr{negate ? kScale : kCopy, in.dst, src, -1, in.point, {}};
        if (negate) in.p[0] = -1.0f;  // x × (−1) is −x exactly
      }
    }
    if (in.op == kCopy || in.op == kScale) {
      need_d[static_cast<std::size_t>(in.a)] = 1;
      continue;
    }
    if (is_primitive(kind) || kind == SdfKind::Displace || kind == SdfKind::Clip) need_p[static_cast<std::size_t>(in.point)] = 1;
    if (in.a >= 0 && !is_primitive(kind)) need_d[static_cast<std::size_t>(in.a)] = 1;
    if (in.b >= 0 && !is_primitive(kind)) need_d[static_cast<std::size_t>(in.b)] = 1;
  }
  if (!pruned) return false;
  out->clear();
  int nl = 0;
  for (int i = 0; i < n; ++i) {
    if (!keep[static_cast<std::size_t>(i)]) continue;
    const Instr& in = code[static_cast<std::size_t>(i)];
    out->push_back(in);
    nl += is_leaf(in) ? 1 : 0;
  }
  *leaves = nl;
  return true;
}

PruneTree::PruneTree(const SdfProgram& program, const float lo[3], const float hi[3], int max_depth, std::size_t min_size)
    : program_(&program) {
  codes_.push_back(program.code());
  leaves_.push_back(program.leaves());
  Node root;
  for (int k = 0; k < 3; ++k) root.lo[k] = lo[k], root.hi[k] = hi[k];
  nodes_.push_back(root);
  // Breadth first: node i's children are made from node i's code.
  std::vector<int> depth{0};
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (depth[i] >= max_depth || codes_[static_cast<std::size_t>(nodes_[i].code)].size() < min_size) continue;
    const Node parent = nodes_[i];
    nodes_[i].child = static_cast<int>(nodes_.size());
    for (int c = 0; c < 8; ++c) {
      Node ch;
      for (int k = 0; k < 3; ++k) {
        const float mid = 0.5f * (parent.lo[k] + parent.hi[k]);
        ch.lo[k] = (c >> k & 1) ? mid : parent.lo[k];
        ch.hi[k] = (c >> k & 1) ? parent.hi[k] : mid;
      }
      // The ball around the cell (its half-diagonal, rounded up by a few ulps of the coordinates).
      const float cen[3] = {0.5f * (ch.lo[0] + ch.hi[0]), 0.5f * (ch.lo[1] + ch.hi[1]), 0.5f * (ch.lo[2] + ch.hi[2])};
      const float dx = ch.hi[0] - ch.lo[0], dy = ch.hi[1] - ch.lo[1], dz = ch.hi[2] - ch.lo[2];
      const float m = std::max({std::abs(cen[0]), std::abs(cen[1]), std::abs(cen[2])});
      const float radius = 0.5f * std::sqrt(dx * dx + dy * dy + dz * dz) * (1 + 1e-5f) + 8 * FLT_EPSILON * (m + dx + dy + dz) + 1e-7f;
      std::vector<Instr> code;
      int leaves = 0;
      if (program.prune(codes_[static_cast<std::size_t>(parent.code)], cen, radius, &code, &leaves)) {
        ch.code = static_cast<int>(codes_.size());
        codes_.push_back(std::move(code));
        leaves_.push_back(leaves);
      } else {
        ch.code = parent.code;  // nothing more to prune here: the parent's code, shared
      }
      nodes_.push_back(ch);
      depth.push_back(depth[i] + 1);
    }
  }
}

const std::vector<Instr>& PruneTree::code_for(const float lo[3], const float hi[3], int* leaves) const {
  const Node* n = &nodes_[0];
  auto holds = [&](const Node& c) {
    return c.lo[0] <= lo[0] && hi[0] <= c.hi[0] && c.lo[1] <= lo[1] && hi[1] <= c.hi[1] && c.lo[2] <= lo[2] && hi[2] <= c.hi[2];
  };
  if (!holds(*n)) {
    *leaves = program_->leaves();
    return program_->code();
  }
  while (n->child >= 0) {
    const Node* next = nullptr;
    for (int c = 0; c < 8 && !next; ++c)
      if (holds(nodes_[static_cast<std::size_t>(n->child + c)])) next = &nodes_[static_cast<std::size_t>(n->child + c)];
    if (!next) break;
    n = next;
  }
  *leaves = leaves_[static_cast<std::size_t>(n->code)];
  return codes_[static_cast<std::size_t>(n->code)];
}

void SdfProgram::distance8(const float* xs, const float* ys, const float* zs, float* out) const {
  distance8(code_, xs, ys, zs, xs, ys, zs, out);  // code_ does not read the extra point register
}

std::vector<Instr> SdfProgram::relative_to(const double origin[3], bool* world) const {
  std::vector<Instr> code = code_;
  *world = false;
  for (std::size_t k = 0; k < code.size(); ++k) {
    Instr& in = code[k];
    if (in.op == kTransform && in.a == 0) {
      for (int i = 0; i < 3; ++i) in.p[9 + i] = f(translate_[k][i] - origin[i]);
    } else if (in.point == 0 && (is_leaf(in) || in.op == static_cast<int>(SdfKind::Displace) || in.op == static_cast<int>(SdfKind::Clip))) {
      in.point = n_point_;  // reads the query point: a primitive, a displacement, a clip's plane
      *world = true;
    }
  }
  return code;
}

void SdfProgram::distance8(const std::vector<Instr>& code, const float* xs, const float* ys, const float* zs, const float* xw,
                           const float* yw, const float* zw, float* out) const {
  // Registers, reused per thread (no allocation per batch once grown).
  thread_local std::vector<Pt<F8>> P;
  thread_local std::vector<F8> D;
  P.resize(static_cast<std::size_t>(n_point_) + 1);
  D.resize(static_cast<std::size_t>(std::max(n_dist_, 1)));
  P[0] = {F8::load(xs), F8::load(ys), F8::load(zs)};
  P[static_cast<std::size_t>(n_point_)] = {F8::load(xw), F8::load(yw), F8::load(zw)};
  interpret<F8, M8>(code.data(), static_cast<int>(code.size()), P.data(), D.data());
  D[static_cast<std::size_t>(root_)].store(out);
}

void SdfProgram::distance(std::span<const Vec3d> points, std::span<double> out) const {
  const std::size_t n = points.size();
  const std::size_t batches = (n + simd::kLanes - 1) / simd::kLanes;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, batches, 64), [&](const tbb::blocked_range<std::size_t>& r) {
    alignas(32) float x[simd::kLanes], y[simd::kLanes], z[simd::kLanes], d[simd::kLanes];
    for (std::size_t b = r.begin(); b != r.end(); ++b) {
      const std::size_t base = b * simd::kLanes;
      for (int l = 0; l < simd::kLanes; ++l) {
        const std::size_t i = std::min(base + l, n - 1);  // pad the last batch with a real point
        x[l] = static_cast<float>(points[i].x());
        y[l] = static_cast<float>(points[i].y());
        z[l] = static_cast<float>(points[i].z());
      }
      distance8(x, y, z, d);
      for (int l = 0; l < simd::kLanes && base + l < n; ++l) out[base + l] = d[l];
    }
  });
}

}  // namespace softmarch::opt
