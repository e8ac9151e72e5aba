// The CUDA kernel of the `cuda` sdf backend: the optimized flat program interpreted by the same
// source as the CPU (optimized/cpu/sdf_interp.h) with F = float, one thread per point. This file
// holds only the kernel and its launcher, so nvcc sees no C++20 header.
#include <cuda_runtime.h>

#include <stdexcept>
#include <string>

#include "optimized/cpu/sdf_interp.h"
#include "optimized/cuda/kernel.h"

namespace softmarch::cuda {
namespace {

__global__ void eval_kernel(const opt::Instr* code, int n, int root, const float* xyz, float* out, int count) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= count) return;
  opt::Pt<float> P[kMaxPointRegisters];
  float D[kMaxDistanceRegisters];
  P[0] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  opt::interpret<float, bool>(code, n, P, D);
  out[i] = D[root];
}

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw std::runtime_error(std::string("CUDA: ") + what + ": " + cudaGetErrorString(e));
}

}  // namespace

std::string device_problem() {
  int n = 0;
  const cudaError_t e = cudaGetDeviceCount(&n);
  if (e != cudaSuccess) return std::string("no CUDA device (") + cudaGetErrorString(e) + ")";
  if (n == 0) return "no CUDA device";
  return {};
}

void evaluate(const opt::Instr* code, int n, int root, const float* xyz, float* out, int count) {
  opt::Instr* d_code = nullptr;
  float *d_xyz = nullptr, *d_out = nullptr;
  check(cudaMalloc(&d_code, n * sizeof(opt::Instr)), "cudaMalloc");
  check(cudaMalloc(&d_xyz, 3 * count * sizeof(float)), "cudaMalloc");
  check(cudaMalloc(&d_out, count * sizeof(float)), "cudaMalloc");
  check(cudaMemcpy(d_code, code, n * sizeof(opt::Instr), cudaMemcpyHostToDevice), "cudaMemcpy");
  check(cudaMemcpy(d_xyz, xyz, 3 * count * sizeof(float), cudaMemcpyHostToDevice), "cudaMemcpy");
  eval_kernel<<<(count + 127) / 128, 128>>>(d_code, n, root, d_xyz, d_out, count);
  check(cudaGetLastError(), "kernel launch");
  check(cudaMemcpy(out, d_out, count * sizeof(float), cudaMemcpyDeviceToHost), "cudaMemcpy");
  cudaFree(d_code);
  cudaFree(d_xyz);
  cudaFree(d_out);
}

}  // namespace softmarch::cuda
