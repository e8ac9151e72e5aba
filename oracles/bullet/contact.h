// softmarch/oracles/bullet/contact.h — contacts and distances from Bullet's narrowphase, in
// Bullet's double-precision build (pkg-config bullet-float64, library softmarch_oracle_bullet64).
// That build has the same symbol names as the float build the soft-body peer uses
// (softmarch_oracle_bullet, bullet.h): a program links one of the two, never both. Only the
// contact test program links this one.
#pragma once

#include <optional>
#include <string>

#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::bullet {

std::string version();  // "Bullet 3.24 (double)" here; bullet.h's says "(float)"

// Signed distance from point p to a primitive (sphere, box, capsule, capped cylinder; the node's
// transform applied) by Bullet's narrowphase: GJK for separation, EPA for penetration, between a
// zero-margin shape and a point. nullopt for shapes Bullet has no convex shape for.
std::optional<double> signed_distance(const SdfNode& primitive, const Vec3d& p);

// A contact between a small sphere (centre c, radius r) and a primitive, from Bullet's collision
// world: btCollisionWorld::contactPairTest between a btSphereShape and the primitive's shape
// (sphere, box, capsule, capped cylinder; the plane as btStaticPlaneShape), the node's transform
// applied (scale folded into the shape's dimensions). distance < 0 is a penetration depth;
// normal points out of the primitive. nullopt when Bullet reports no contact (farther than its
// contact threshold) or has no shape for the primitive.
//
// `separation_along_normal` is the other end of the bracket that Bullet's own answer certifies:
// the gap between the sphere and the primitive along Bullet's normal, n·c − r − h(n), with h the
// support function of Bullet's shape (localGetSupportingVertex, margin included). For a convex
// primitive the signed distance is the largest such separation over all directions, so it is at
// least this; and Bullet's distance is at least the signed distance (GJK's is the length of a
// point of the Minkowski difference, EPA's depth is that of a face of a polytope inscribed in
// it). So separation_along_normal ≤ signed distance ≤ distance: the difference is GJK's and EPA's
// duality gap where Bullet stopped, its convergence tolerance made explicit. (Bullet's GJK may stop
// before its REL_ERROR2 test is met: on the capped cylinder it exits when the Voronoi simplex
// solver finds the simplex degenerate, which leaves a gap of microns.)
struct SphereContact {
  double distance = 0;
  Vec3d normal = Vec3d::Zero();
  double separation_along_normal = 0;
};
std::optional<SphereContact> sphere_contact(const SdfNode& primitive, const Vec3d& c, double r);

}  // namespace softmarch::bullet
