// softmarch/optimized/cuda/kernel.h — the host-side entry points of the CUDA kernel (kernel.cu).
#pragma once

#include <string>

#include "optimized/cpu/sdf_interp.h"

namespace softmarch::cuda {

inline constexpr int kMaxDistanceRegisters = 64, kMaxPointRegisters = 16;

// "" when a CUDA device is usable, else why not.
std::string device_problem();
// Evaluates the program at `count` points (xyz interleaved) into out. Throws std::runtime_error.
void evaluate(const opt::Instr* code, int n, int root, const float* xyz, float* out, int count);

}  // namespace softmarch::cuda
