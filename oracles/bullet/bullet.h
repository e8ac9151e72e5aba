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

// Registers the `bullet` simulate backend: Bullet's btSoftBody built from the same tet meshes, the
// peer of the XPBD solvers (soft_body.cpp states how the parameters map).
void register_simulate_backend(Registry& r);

}  // namespace softmarch::bullet
