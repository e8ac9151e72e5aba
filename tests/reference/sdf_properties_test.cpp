// RapidCheck properties over random SDF trees of depth ≤ 4, with query points aimed at the
// features where SDF code goes wrong: box corners and edges (the corners, edges and faces of the
// leaves' world boxes) and blend regions (between two leaves). Failures print the shrunk tree and
// RapidCheck's seed (rerun with RC_PARAMS="seed=N").
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <sstream>

#include "conformance/truth.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

namespace {

double unit(int lo, int hi, double scale) { return *rc::gen::inRange(lo, hi) * scale; }
Vec3d vec(int lo, int hi, double scale) { return {unit(lo, hi, scale), unit(lo, hi, scale), unit(lo, hi, scale)}; }

SdfNode gen_primitive() {
  SdfNode n;
  n.kind = static_cast<SdfKind>(*rc::gen::inRange(0, 10));
  if (n.kind == SdfKind::Plane) n.kind = SdfKind::Sphere;  // planes make every box unbounded
  n.radius = unit(5, 60, 0.01);
  n.half_extents = vec(5, 60, 0.01);
  n.normal = Vec3d(unit(-10, 11, 0.1), 1, unit(-10, 11, 0.1)).normalized();
  n.major_radius = unit(30, 70, 0.01);
  n.minor_radius = unit(5, 29, 0.01);
  n.a = vec(-40, 40, 0.01);
  n.b = vec(-40, 40, 0.01);
  n.half_height = unit(5, 60, 0.01);
  n.radius_bottom = unit(0, 50, 0.01);
  n.radius_top = unit(1, 50, 0.01);
  n.radii = vec(10, 60, 0.01);
  n.size = unit(10, 60, 0.01);
  if (n.kind == SdfKind::RoundBox) n.radius = std::min(n.radius, n.half_extents.minCoeff());
  return n;
}

SdfNode gen_tree(int depth) {
  SdfNode n;
  const int pick = depth <= 0 ? 0 : *rc::gen::inRange(0, 12);
  if (pick == 0) {
    n = gen_primitive();
  } else {
    const SdfKind ops[] = {SdfKind::Union, SdfKind::Subtraction, SdfKind::Intersection, SdfKind::SmoothUnion,
                           SdfKind::SmoothSubtraction, SdfKind::SmoothIntersection, SdfKind::Round, SdfKind::Onion,
                           SdfKind::Mask, SdfKind::Clip, SdfKind::Displace};
    n.kind = ops[pick - 1];
    const bool unary = n.kind == SdfKind::Round || n.kind == SdfKind::Onion || n.kind == SdfKind::Clip ||
                       n.kind == SdfKind::Displace;
    n.children.push_back(gen_tree(depth - 1));
    if (!unary) n.children.push_back(gen_tree(depth - 1));
    n.k = unit(1, 40, 0.01);
    n.radius = unit(1, 20, 0.01);
    n.thickness = unit(1, 10, 0.01);
    n.normal = Vec3d(unit(-10, 11, 0.1), 1, unit(-10, 11, 0.1)).normalized();
    n.offset = unit(-20, 20, 0.01);
    n.amplitude = unit(0, 10, 0.01);
    n.frequency = unit(1, 300, 0.1);
  }
  if (*rc::gen::inRange(0, 3) == 0) {
    n.transform.translate = vec(-50, 50, 0.01);
    n.transform.rotate_deg = vec(-180, 180, 1.0);
    n.transform.scale = unit(50, 200, 0.01);
  }
  return n;
}

// The world-space boxes of the leaves: each leaf's own box (ref::bounds includes its transform)
// carried out through its ancestors' transforms, corner by corner.
void leaf_boxes(const SdfNode& n, std::vector<const Transform*>& chain, std::vector<Aabb>& out) {
  if (is_primitive(n.kind)) {
    const Aabb local = ref::bounds(n);
    if (!local.bounded() || local.empty()) return;
    Aabb world;
    for (int k = 0; k < 8; ++k) {
      Vec3d c((k & 1) ? local.hi.x() : local.lo.x(), (k & 2) ? local.hi.y() : local.lo.y(), (k & 4) ? local.hi.z() : local.lo.z());
      for (auto it = chain.rbegin(); it != chain.rend(); ++it) c = (*it)->translate + (*it)->rotation() * ((*it)->scale * c);
      world.extend(c);
    }
    out.push_back(world);
    return;
  }
  chain.push_back(&n.transform);
  for (const auto& c : n.children) leaf_boxes(c, chain, out);
  chain.pop_back();
}

// A query aimed at a feature: a corner, an edge midpoint or a face centre of a leaf's world box
// (box corners and edges for boxes; extremal points for the others), the midpoint between two
// leaves (where smooth operators blend), or anywhere in the root's box grown by 40%; plus noise
// of 1e-5 to 1e-2.
Vec3d gen_point(const SdfNode& tree) {
  std::vector<Aabb> boxes;
  std::vector<const Transform*> chain;
  leaf_boxes(tree, chain, boxes);
  Aabb root = ref::bounds(tree);
  if (!root.bounded() || root.empty()) root = {Vec3d::Constant(-2), Vec3d::Constant(2)};
  const Vec3d noise = vec(-100, 100, 1e-5) * std::pow(10.0, *rc::gen::inRange(0, 4));
  const int mode = boxes.empty() ? 2 : *rc::gen::inRange(0, 3);
  if (mode == 0) {
    const Aabb& box = boxes[*rc::gen::inRange<std::size_t>(0, boxes.size())];
    Vec3d q;
    for (int k = 0; k < 3; ++k)
      q[k] = *rc::gen::inRange(0, 3) == 0 ? box.center()[k] : (*rc::gen::arbitrary<bool>() ? box.lo[k] : box.hi[k]);
    return q + noise;
  }
  if (mode == 1) {
    const Aabb& a = boxes[*rc::gen::inRange<std::size_t>(0, boxes.size())];
    const Aabb& b = boxes[*rc::gen::inRange<std::size_t>(0, boxes.size())];
    return 0.5 * (a.center() + b.center()) + noise;
  }
  const Vec3d t(unit(0, 1000, 1e-3), unit(0, 1000, 1e-3), unit(0, 1000, 1e-3));
  return root.lo + t.cwiseProduct(root.extent()) * 1.4 - 0.2 * root.extent() + noise;
}

std::string show(const SdfNode& n, int indent = 0) {
  std::ostringstream s;
  s << std::string(indent, ' ') << to_string(n.kind) << " r=" << n.radius << " b=" << n.half_extents.transpose()
    << " k=" << n.k << " t=" << n.transform.translate.transpose() << " rot=" << n.transform.rotate_deg.transpose()
    << " s=" << n.transform.scale << "\n";
  for (const auto& c : n.children) s << show(c, indent + 2);
  return s.str();
}

}  // namespace

RC_GTEST_PROP(SdfProperties, LipschitzBoundHolds, ()) {
  const SdfNode tree = gen_tree(*rc::gen::inRange(0, 5));
  RC_LOG() << show(tree);
  const Vec3d a = gen_point(tree);
  const Vec3d b = a + vec(-100, 100, 1e-3) * std::pow(10.0, -*rc::gen::inRange(0, 3));
  RC_PRE((a - b).norm() > 1e-6);
  const double L = ref::lipschitz(tree);
  const double fa = ref::distance(tree, a), fb = ref::distance(tree, b);
  RC_ASSERT(std::isfinite(fa));
  // rounding: |f| ≤ ~10, 1e3 ulps of it over |a − b| ≥ 1e-6
  RC_ASSERT(std::abs(fa - fb) <= L * (a - b).norm() + 1e-11);
}

RC_GTEST_PROP(SdfProperties, BoundsContainTheSolid, ()) {
  const SdfNode tree = gen_tree(*rc::gen::inRange(0, 5));
  RC_LOG() << show(tree);
  const Aabb box = ref::bounds(tree);
  const Vec3d p = gen_point(tree);
  if (!box.contains(p, 1e-9)) {
    RC_ASSERT(ref::distance(tree, p) > 0);
  }
}

RC_GTEST_PROP(SdfProperties, ExactNodesMatchTheClosedForm, ()) {
  SdfNode tree = gen_primitive();
  if (*rc::gen::arbitrary<bool>()) {
    tree.transform.translate = vec(-50, 50, 0.01);
    tree.transform.rotate_deg = vec(-180, 180, 1.0);
    tree.transform.scale = unit(50, 200, 0.01);
  }
  if (*rc::gen::arbitrary<bool>()) {
    SdfNode r;
    r.kind = *rc::gen::arbitrary<bool>() ? SdfKind::Round : SdfKind::Onion;
    r.radius = unit(1, 20, 0.01);
    r.thickness = unit(1, 10, 0.01);
    r.children.push_back(tree);
    tree = r;
  }
  RC_PRE(conform::has_closed_form(tree));  // a rounded ellipsoid bound is not the true offset
  const Vec3d p = gen_point(tree);
  const double f = ref::distance(tree, p);
  const double truth = *conform::closed_form_distance(tree, p);
  RC_ASSERT(std::isfinite(f));
  if (ref::exactness(tree) == Exactness::Exact) {
    RC_ASSERT(std::abs(f - truth) <= 1e-12);
  } else {  // the ellipsoid: |f| / L never exceeds the true distance, and the sign agrees
    RC_ASSERT(std::abs(f) / ref::lipschitz(tree) <= std::abs(truth) + 1e-12);
    RC_ASSERT((f < 0) == (truth < 0) || std::abs(truth) < 1e-12);
  }
}

RC_GTEST_PROP(SdfProperties, BoundNodesNeverExceedTheDistanceToTheirZeroSet, ()) {
  // For a bound (1-Lipschitz) tree, |f(q)| ≤ |q − s| for every point s of the zero set; we find
  // zero-set points by bisection along segments from q to points of the other sign.
  const SdfNode tree = gen_tree(*rc::gen::inRange(1, 5));
  RC_LOG() << show(tree);
  RC_PRE(ref::exactness(tree) != Exactness::None);
  const Vec3d q = gen_point(tree);
  const double fq = ref::distance(tree, q);
  for (int i = 0; i < 20; ++i) {
    Vec3d a = q, b = gen_point(tree);
    if ((ref::distance(tree, b) < 0) == (fq < 0)) continue;
    for (int it = 0; it < 100; ++it) {
      const Vec3d m = 0.5 * (a + b);
      ((ref::distance(tree, m) < 0) == (fq < 0) ? a : b) = m;
    }
    RC_ASSERT(std::abs(fq) <= (q - 0.5 * (a + b)).norm() + 1e-12);
  }
}

// A shrunk counterexample kept as a named test: a smooth union whose child boxes were grown by
// k/4 only in the child's frame used to leave the blend outside the bounds when scaled.
TEST(SdfBadCases, ScaledSmoothUnionBoundsContainTheBlend) {
  SdfNode a, b, u;
  a.kind = b.kind = SdfKind::Sphere;
  a.radius = b.radius = 0.3;
  a.transform.translate = {-0.35, 0, 0};
  b.transform.translate = {0.35, 0, 0};
  u.kind = SdfKind::SmoothUnion;
  u.k = 0.4;
  u.transform.scale = 2.0;
  u.children = {a, b};
  const Aabb box = ref::bounds(u);
  // the blend bulges at x = 0 to |y| where f = 0; every point outside the box is outside the solid
  for (double y = 0; y < 2; y += 1e-3)
    if (!box.contains({0, y, 0}, 1e-12)) {
      EXPECT_GT(ref::distance(u, {0, y, 0}), 0) << y;
    }
}
