// softmarch/oracles/bullet/shapes.h — internal to oracles/bullet (it includes Bullet's headers):
// the Bullet shape of an SDF primitive and its placement in world space, one mapping for the
// contact oracle (double build) and the soft-body peer's SDF world (float build). shapes.cpp is
// compiled into both libraries, each with its own btScalar.
#pragma once

#include <btBulletCollisionCommon.h>

#include <memory>
#include <optional>
#include <string>

#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::bullet {

// "Bullet 3.24 (float)" or "(double)", for the build this file is compiled in.
inline std::string version_string() {
  return "Bullet " + std::to_string(BT_BULLET_VERSION / 100) + "." + std::to_string(BT_BULLET_VERSION % 100) +
#ifdef BT_USE_DOUBLE_PRECISION
         " (double)";
#else
         " (float)";
#endif
}

inline btVector3 bt(const Vec3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()), static_cast<btScalar>(v.z()));
}

struct PlacedShape {
  std::unique_ptr<btCollisionShape> shape;
  btTransform placement;  // shape frame → world: the node's transform ∘ the shape's local frame
};

// How a plane becomes a Bullet shape: btStaticPlaneShape (exact; Bullet's narrowphase has an
// analytic path for it) or, for soft bodies, a box 2 m thick and 2 km wide whose top face is the
// plane (btSoftBody's SDF_RS contacts go through Bullet's sparse SDF, which measures convex shapes
// only, and btStaticPlaneShape is concave to Bullet).
enum class PlaneAs { StaticPlane, ThickBox };

// Sphere, box, capsule, capped cylinder and plane, with the node's transform (uniform scale folded
// into the dimensions). Zero margins (the sphere's radius is its margin, which Bullet treats
// exactly). nullopt for every other kind: Bullet has no shape for it.
std::optional<PlacedShape> primitive_shape(const SdfNode& n, PlaneAs plane);

}  // namespace softmarch::bullet
