// SDF evaluation throughput: the reference (double, recursive) against the optimized flat float
// program (8 lanes + TBB), on the scene-format example tree. Ratios, measured in the same run.
#include <benchmark/benchmark.h>

#include <random>

#include "core/scene.h"
#include "optimized/cpu/sdf_program.h"
#include "reference/sdf/sdf.h"

namespace {

softmarch::SdfNode example_tree() {
  return softmarch::parse_sdf_json(R"({"op": "union", "children": [
      {"shape": "plane", "normal": [0, 1, 0], "offset": 0},
      {"shape": "sphere", "radius": 0.5, "translate": [0, 0.5, 0]},
      {"op": "smooth_union", "k": 0.2, "children": [
        {"shape": "box", "half_extents": [0.4, 0.4, 0.4], "translate": [1, 0.4, 0]},
        {"shape": "torus", "major_radius": 0.5, "minor_radius": 0.15, "translate": [1, 0.8, 0], "rotate_deg": [90, 0, 0]}]}]})",
                                   "bench", "/sdf");
}

std::vector<softmarch::Vec3d> points(std::size_t n) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2, 2);
  std::vector<softmarch::Vec3d> p(n);
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

void BM_SdfReference(benchmark::State& st) {
  const auto tree = example_tree();
  const auto p = points(static_cast<std::size_t>(st.range(0)));
  double sum = 0;
  for (auto _ : st)
    for (const auto& q : p) sum += softmarch::ref::distance(tree, q);
  benchmark::DoNotOptimize(sum);
  st.SetItemsProcessed(st.iterations() * st.range(0));
}

void BM_SdfOptimized(benchmark::State& st) {
  const softmarch::opt::SdfProgram prog(example_tree());
  const auto p = points(static_cast<std::size_t>(st.range(0)));
  std::vector<double> out(p.size());
  for (auto _ : st) prog.distance(p, out);
  benchmark::DoNotOptimize(out.data());
  st.SetItemsProcessed(st.iterations() * st.range(0));
}

}  // namespace

BENCHMARK(BM_SdfReference)->Arg(1 << 16);
BENCHMARK(BM_SdfOptimized)->Arg(1 << 16);
BENCHMARK_MAIN();
