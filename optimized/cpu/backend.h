#pragma once
#include "core/backend.h"
namespace softmarch::opt {
// Registers the `optimized` backend of the sdf capability.
void register_sdf_backend(Registry& r);
}
