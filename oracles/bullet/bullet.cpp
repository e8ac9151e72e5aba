#include "oracles/bullet/bullet.h"

#include "oracles/bullet/shapes.h"

#ifdef BT_USE_DOUBLE_PRECISION
#error "softmarch_oracle_bullet is Bullet's float build (contact.cpp is the double one)"
#endif

namespace softmarch::bullet {

std::string version() { return version_string(); }

}  // namespace softmarch::bullet
