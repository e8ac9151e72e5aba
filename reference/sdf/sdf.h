// softmarch/reference/sdf/sdf.h — the reference SDF library: evaluation of a tree (distance,
// material colour, gradient), and what each node guarantees (exactness, Lipschitz bound, a
// conservative bounding box). Double precision; deliberately plain recursion over the tree.
#pragma once

#include "core/backend.h"
#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::ref {

inline const Vec3d kDefaultColor{0.8, 0.8, 0.8};

struct SdfSample {
  double distance = kInf;
  Vec3d gradient = Vec3d::Zero();  // only filled by evaluate_with_gradient
  Vec3d color = kDefaultColor;
};

// Distance only (the hot path of every other capability).
double distance(const SdfNode& n, const Vec3d& p);
// Distance and the colour of the winning primitive. A material on an operator node colours its
// whole subtree; smooth operators blend the colours with the same weight h as the distances.
SdfSample evaluate(const SdfNode& n, const Vec3d& p);
// Distance, colour and gradient: analytic for sphere, plane, box, round box, torus, capsule and
// capped cylinder, through every operator and transform by the chain rule; central differences
// (step `fd_step` in local units) for the capped cone, ellipsoid and octahedron.
SdfSample evaluate_with_gradient(const SdfNode& n, const Vec3d& p, double fd_step = 1e-6);
// Central finite differences of the whole tree, step h: the check for the analytic gradient.
Vec3d gradient_fd(const SdfNode& n, const Vec3d& p, double h = 1e-6);

// What a node guarantees, derived from its kind and its children (analysis.cpp).
Exactness exactness(const SdfNode& n);
double lipschitz(const SdfNode& n);
// A box containing the sublevel set {f ≤ c} (c ≥ 0); c = 0 gives the solid's bounds.
Aabb bounds(const SdfNode& n, double c = 0.0);
SdfFieldInfo analyze(const SdfNode& n);

}  // namespace softmarch::ref
