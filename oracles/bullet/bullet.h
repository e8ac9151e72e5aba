// softmarch/oracles/bullet/bullet.h — the Bullet soft-body peer, in Bullet's float build
// (pkg-config bullet, library softmarch_oracle_bullet). The contact oracle is contact.h, in the
// double build: the two share Bullet's symbol names, so no program links both.
#pragma once

#include <string>

#include "core/backend.h"

namespace softmarch::bullet {

std::string version();  // "Bullet 3.24 (float)"

// Registers the `bullet` simulate backend: Bullet's btSoftBody built from the same tet meshes, the
// peer of the XPBD solvers (soft_body.cpp states how the parameters map), colliding with the
// ground and with an SDF world whose objects are primitives Bullet has shapes for.
void register_simulate_backend(Registry& r);

}  // namespace softmarch::bullet
