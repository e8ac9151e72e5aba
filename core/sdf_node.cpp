#include "core/sdf_node.h"

#include <Eigen/Geometry>

namespace softmarch {

const char* to_string(SdfKind k) {
  switch (k) {
    case SdfKind::Sphere: return "sphere";
    case SdfKind::Box: return "box";
    case SdfKind::RoundBox: return "round_box";
    case SdfKind::Plane: return "plane";
    case SdfKind::Torus: return "torus";
    case SdfKind::Capsule: return "capsule";
    case SdfKind::CappedCylinder: return "capped_cylinder";
    case SdfKind::CappedCone: return "capped_cone";
    case SdfKind::Ellipsoid: return "ellipsoid";
    case SdfKind::Octahedron: return "octahedron";
    case SdfKind::Union: return "union";
    case SdfKind::Subtraction: return "subtraction";
    case SdfKind::Intersection: return "intersection";
    case SdfKind::SmoothUnion: return "smooth_union";
    case SdfKind::SmoothSubtraction: return "smooth_subtraction";
    case SdfKind::SmoothIntersection: return "smooth_intersection";
    case SdfKind::Round: return "round";
    case SdfKind::Onion: return "onion";
    case SdfKind::Mask: return "mask";
    case SdfKind::Clip: return "clip";
    case SdfKind::Displace: return "displace";
  }
  return "?";
}

bool is_primitive(SdfKind k) { return static_cast<int>(k) <= static_cast<int>(SdfKind::Octahedron); }

Mat3d Transform::rotation() const {
  const double d2r = kPi / 180.0;
  return (Eigen::AngleAxisd(rotate_deg.z() * d2r, Vec3d::UnitZ()) *
          Eigen::AngleAxisd(rotate_deg.y() * d2r, Vec3d::UnitY()) *
          Eigen::AngleAxisd(rotate_deg.x() * d2r, Vec3d::UnitX()))
      .toRotationMatrix();
}

void union_objects(const SdfNode& node, std::vector<const SdfNode*>* out, bool split_coloured) {
  if (node.kind == SdfKind::Union && node.transform.identity() && (split_coloured || !node.color) && !node.children.empty()) {
    for (const SdfNode& c : node.children) union_objects(c, out, split_coloured);
    return;
  }
  out->push_back(&node);
}

}  // namespace softmarch
