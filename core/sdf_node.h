// softmarch/core/sdf_node.h — the description of an SDF tree, as the scene file states it.
// Evaluation, gradients, bounds and Lipschitz bounds live in reference/sdf (and its twins); this
// header only holds the data, so every backend reads the same tree.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/math.h"

namespace softmarch {

enum class SdfKind {
  // primitives (Quilez, https://iquilezles.org/articles/distfunctions/), in local coordinates
  Sphere,          // radius r, centred at the origin
  Box,             // half_extents b
  RoundBox,        // half_extents b (outer), edge radius r ≤ min(b)
  Plane,           // unit normal n, offset o: the plane n·x = o, solid where n·x < o
  Torus,           // major_radius R (circle in the xz plane), minor_radius r < R
  Capsule,         // segment a–b, radius r
  CappedCylinder,  // axis y, radius r, half_height h
  CappedCone,      // axis y, half_height h, radius_bottom r1 (at y = −h), radius_top r2 (at y = +h)
  Ellipsoid,       // radii (rx, ry, rz)
  Octahedron,      // size s: |x| + |y| + |z| = s
  // operators
  Union,                // min over children (n ≥ 1)
  Subtraction,          // children[0] minus the union of the others: max(a, −b)
  Intersection,         // max over children
  SmoothUnion,          // quadratic smooth minimum, blend radius k (Quilez "smin")
  SmoothSubtraction,    // −smin(−a, b)
  SmoothIntersection,   // −smin(−a, −b)
  Round,                // d − radius (one child)
  Onion,                // |d| − thickness (one child)
  Mask,                 // children[0] restricted to the region children[1]: max(a, m); colour from a
  Clip,                 // children[0] cut by the half-space n·x ≤ o: max(a, n·x − o)
  Displace,             // a + amplitude·sin(ω x) sin(ω y) sin(ω z), ω = frequency (one child):
                        // neither exact nor a bound; Lipschitz L_a + amplitude·ω·√3 (> 1)
};

const char* to_string(SdfKind k);
bool is_primitive(SdfKind k);

// A placement: x_world = translate + R · (scale · x_local), with R = Rz·Ry·Rx from rotate_deg
// (degrees about x, then y, then z). Only uniform scale, so distances scale exactly by `scale`.
struct Transform {
  Vec3d translate = Vec3d::Zero();
  Vec3d rotate_deg = Vec3d::Zero();
  double scale = 1.0;
  bool identity() const { return translate.isZero(0) && rotate_deg.isZero(0) && scale == 1.0; }
  Mat3d rotation() const;  // R
};

struct SdfNode {
  SdfKind kind = SdfKind::Sphere;
  // Primitive and operator parameters (which ones a kind uses is listed at SdfKind).
  double radius = 0.0;        // Sphere, RoundBox (edge), Capsule, CappedCylinder, Round
  Vec3d half_extents = Vec3d::Zero();  // Box, RoundBox
  Vec3d normal = Vec3d::UnitY();       // Plane, Clip (unit length)
  double offset = 0.0;                 // Plane, Clip
  double major_radius = 0.0, minor_radius = 0.0;  // Torus
  Vec3d a = Vec3d::Zero(), b = Vec3d::Zero();     // Capsule
  double half_height = 0.0;                       // CappedCylinder, CappedCone
  double radius_bottom = 0.0, radius_top = 0.0;   // CappedCone
  Vec3d radii = Vec3d::Zero();                    // Ellipsoid
  double size = 0.0;                              // Octahedron
  double k = 0.0;                                 // smooth operators: blend radius (> 0)
  double thickness = 0.0;                         // Onion
  double amplitude = 0.0, frequency = 0.0;        // Displace (metres, radians per metre)

  Transform transform;
  std::optional<Vec3d> color;  // material colour, linear RGB in [0, 1]
  std::vector<SdfNode> children;
  std::string pointer;  // JSON pointer of this node in its scene file, for messages
};

// The world's objects: the tree's nodes below plain unions, recursively, where a plain union is
// one that does not move its subtree (identity transform) and, unless `split_coloured` (physics,
// where colour does not matter), does not colour it. The field is the minimum of the objects'
// fields, so a renderer or a collision test may take each object on its own (its own bounds, its
// own program). A root that is not a plain union is the only object.
void union_objects(const SdfNode& node, std::vector<const SdfNode*>* out, bool split_coloured = false);

}  // namespace softmarch
