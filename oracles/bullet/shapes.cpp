#include "oracles/bullet/shapes.h"

#include <Eigen/Geometry>

namespace softmarch::bullet {

namespace {
btQuaternion bt(const Eigen::Quaterniond& q) {
  return btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()), static_cast<btScalar>(q.z()),
                      static_cast<btScalar>(q.w()));
}
}  // namespace

std::optional<PlacedShape> primitive_shape(const SdfNode& n, PlaneAs plane) {
  const double s = n.transform.scale;
  PlacedShape out;
  btTransform local;  // the Bullet shape's frame in the node's (scaled) local frame
  local.setIdentity();
  switch (n.kind) {
    case SdfKind::Sphere: out.shape = std::make_unique<btSphereShape>(static_cast<btScalar>(s * n.radius)); break;
    case SdfKind::Box:
      out.shape = std::make_unique<btBoxShape>(bt(s * n.half_extents));
      out.shape->setMargin(0);
      break;
    case SdfKind::CappedCylinder:
      out.shape = std::make_unique<btCylinderShape>(bt(s * Vec3d(n.radius, n.half_height, n.radius)));
      out.shape->setMargin(0);
      break;
    case SdfKind::Capsule: {
      const Vec3d ab = n.b - n.a;
      const double len = ab.norm();
      out.shape = std::make_unique<btCapsuleShape>(static_cast<btScalar>(s * n.radius), static_cast<btScalar>(s * len));
      local.setOrigin(bt(s * 0.5 * (n.a + n.b)));
      if (len > 0) local.setRotation(bt(Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitY(), ab / len)));
      break;
    }
    case SdfKind::Plane:
      if (plane == PlaneAs::StaticPlane) {
        out.shape = std::make_unique<btStaticPlaneShape>(bt(n.normal), static_cast<btScalar>(s * n.offset));
      } else {
        out.shape = std::make_unique<btBoxShape>(btVector3(1000, 1, 1000));
        out.shape->setMargin(0);
        local.setRotation(bt(Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitY(), n.normal)));
        local.setOrigin(bt((s * n.offset - 1) * n.normal));
      }
      break;
    default: return std::nullopt;
  }
  const Transform& t = n.transform;
  btTransform placement;
  placement.setOrigin(bt(t.translate));
  placement.setRotation(bt(Eigen::Quaterniond(t.rotation())));
  out.placement = placement * local;
  return out;
}

}  // namespace softmarch::bullet
