// softmarch/oracles/bullet/bullet.h — answers from the Bullet physics library (float build).
#pragma once

#include <optional>
#include <string>

#include "core/backend.h"
#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::bullet {

std::string version();  // "Bullet 3.24"

// Signed distance from point p to a primitive (sphere, box, capsule, capped cylinder; the node's
// transform applied) by Bullet's narrowphase: GJK for separation, EPA for penetration, between a
// zero-margin shape and a point. nullopt for shapes Bullet has no convex shape for. Bullet runs
// in float: expect errors of a few float ulps times the shape's size (and GJK's tolerance).
std::optional<double> signed_distance(const SdfNode& primitive, const Vec3d& p);

// A contact between a small sphere (centre c, radius r) and a primitive, from Bullet's collision
// world: btCollisionWorld::contactPairTest between a btSphereShape and the primitive's shape
// (sphere, box, capsule, capped cylinder; the plane as btStaticPlaneShape), the node's transform
// applied (scale folded into the shape's dimensions). distance < 0 is a penetration depth;
// normal points out of the primitive. nullopt when Bullet reports no contact (farther than its
// contact threshold) or has no shape for the primitive.
struct SphereContact {
  double distance = 0;
  Vec3d normal = Vec3d::Zero();
};
std::optional<SphereContact> sphere_contact(const SdfNode& primitive, const Vec3d& c, double r);

// Registers the `bullet` simulate backend: Bullet's btSoftBody built from the same tet meshes, the
// peer of the XPBD solvers (soft_body.cpp states how the parameters map).
void register_simulate_backend(Registry& r);

}  // namespace softmarch::bullet
