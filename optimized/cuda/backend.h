#pragma once
#include "core/backend.h"
namespace softmarch::cuda {
// Registers the `cuda` backend of the sdf capability. It is always listed; without a CUDA device
// at run time it reports itself unavailable (a SKIP in every case), never a silent pass.
void register_sdf_backend(Registry& r);
}
