#pragma once
#include "core/backend.h"
namespace softmarch::ref {
// Registers the `reference` backend of the sdf capability.
void register_sdf_backend(Registry& r);
}
