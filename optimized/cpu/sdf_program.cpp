// Flat-program SDF evaluation. compile() walks the tree once: a transform becomes a TRANSFORM
// instruction producing a new point register, a primitive reads a point register and writes a
// distance register, an operator combines distance registers; SCALE multiplies by a transform's
// uniform scale after its subtree. evaluation runs the instructions in order over 8 lanes.
#include "optimized/cpu/sdf_program.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

#include "optimized/cpu/sdf_interp.h"
#include "optimized/cpu/simd.h"

namespace softmarch::opt {

using simd::F8;
using simd::M8;

namespace {
float f(double v) { return static_cast<float>(v); }
}  // namespace

SdfProgram::SdfProgram(const SdfNode& tree) { root_ = compile(tree, 0); }

int SdfProgram::compile(const SdfNode& n, int point_reg) {
  int pr = point_reg;
  if (!n.transform.identity()) {
    Instr t{kTransform, n_point_++, point_reg, 0, 0, {}};
    const Mat3d Rt = n.transform.rotation().transpose();
    for (int i = 0; i < 9; ++i) t.p[i] = f(Rt(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) t.p[9 + i] = f(n.transform.translate[i]);
    t.p[12] = f(1.0 / n.transform.scale);
    code_.push_back(t);
    pr = t.dst;
  }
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
    in.dst = n_dist_++;
    code_.push_back(in);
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
        int acc = regs[0];
        for (std::size_t i = 1; i < regs.size(); ++i) {
          Instr s{static_cast<int>(n.kind), n_dist_++, acc, regs[i], pr, {}};
          code_.push_back(s);
          acc = s.dst;
        }
        if (regs.size() == 1) {
          Instr s{kCopy, n_dist_++, acc, -1, pr, {}};  // copy
          code_.push_back(s);
          acc = s.dst;
        }
        in.dst = acc;
        break;
      }
      case SdfKind::SmoothUnion:
      case SdfKind::SmoothSubtraction:
      case SdfKind::SmoothIntersection:
      case SdfKind::Mask:
        in.b = regs[1];
        in.p[0] = f(n.k);
        in.dst = n_dist_++;
        code_.push_back(in);
        break;
      case SdfKind::Round: in.p[0] = f(n.radius); in.dst = n_dist_++; code_.push_back(in); break;
      case SdfKind::Onion: in.p[0] = f(n.thickness); in.dst = n_dist_++; code_.push_back(in); break;
      case SdfKind::Displace:
        in.p[0] = f(n.amplitude);
        in.p[1] = f(n.frequency);
        in.dst = n_dist_++;
        code_.push_back(in);
        break;
      case SdfKind::Clip:
        for (int i = 0; i < 3; ++i) in.p[i] = f(n.normal[i]);
        in.p[3] = f(n.offset);
        in.dst = n_dist_++;
        code_.push_back(in);
        break;
      default: break;
    }
  }
  if (!n.transform.identity()) {
    Instr s{kScale, n_dist_++, in.dst, -1, pr, {}};
    s.p[0] = f(n.transform.scale);
    code_.push_back(s);
    return s.dst;
  }
  return in.dst;
}

void SdfProgram::distance8(const float* xs, const float* ys, const float* zs, float* out) const {
  // Registers, reused per thread (no allocation per batch once grown).
  thread_local std::vector<Pt<F8>> P;
  thread_local std::vector<F8> D;
  P.resize(static_cast<std::size_t>(n_point_));
  D.resize(static_cast<std::size_t>(std::max(n_dist_, 1)));
  P[0] = {F8::load(xs), F8::load(ys), F8::load(zs)};
  interpret<F8, M8>(code_.data(), static_cast<int>(code_.size()), P.data(), D.data());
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
