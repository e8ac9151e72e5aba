#include "oracles/bullet/bullet.h"

#include <LinearMath/btScalar.h>

#ifdef BT_USE_DOUBLE_PRECISION
#error "softmarch_oracle_bullet is Bullet's float build (contact.cpp is the double one)"
#endif

namespace softmarch::bullet {

std::string version() {
  return "Bullet " + std::to_string(BT_BULLET_VERSION / 100) + "." + std::to_string(BT_BULLET_VERSION % 100) + " (float)";
}

}  // namespace softmarch::bullet
