// Rendering benchmarks (the issue's experiment): frame time against object count for SDF spheres
// (reference, optimized) and the same spheres as triangles through Embree (embree-mesh) and
// OSMesa, 640×360 with shading, in one run; primary-ray throughput of the optimized tracer and of
// Embree on the same analytic spheres; and run time against error — ε, max steps and the stepping
// scheme against the depth error measured with Embree's analytic spheres.
// World: core/render.h random_spheres_scene(n, seed 1). Counters: fps, Mrays/s, per-frame stats.
// Quote medians: --benchmark_repetitions=5 --benchmark_report_aggregates_only=true.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "core/backend.h"
#include "core/image_compare.h"
#include "core/render.h"
#include "core/scene.h"
#include "oracles/embree/embree.h"
#include "oracles/osmesa/osmesa.h"
#include "optimized/cpu/raymarch.h"
#include "reference/raymarch/raymarch.h"

namespace {

using namespace softmarch;

enum Impl { kReference, kOptimized, kEmbree, kEmbreeMesh, kOsmesa };
constexpr double kMeshError = 1e-2;

std::unique_ptr<Renderer> make(Impl impl, const Scene& s) {
  std::string why;
  switch (impl) {
    case kReference: {
      Registry r;
      ref::register_render_backend(r);
      return r.render()[0]->prepare(s, &why);
    }
    case kOptimized: return opt::make_optimized_renderer(s);
    // The triangle peers tessellate each sphere with relative sagitta 1e-2: 23 segments around,
    // 12 rings, 528 triangles per sphere (the backends' 1e-3 gives ~5000, for accuracy).
    case kEmbree: return embree::make_renderer(s, kMeshError, false, &why);
    case kEmbreeMesh: return embree::make_renderer(s, kMeshError, true, &why);
    case kOsmesa: return osmesa::make_raster_renderer(s, kMeshError, &why);
  }
  return nullptr;
}

void report(benchmark::State& st, const RenderResult& r) {
  const double rays = static_cast<double>(r.stats.rays);
  st.counters["fps"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["evals/ray"] = static_cast<double>(r.stats.sdf_evaluations) / rays;
  st.counters["steps/ray"] = static_cast<double>(r.stats.steps) / rays;
  st.counters["capped"] = static_cast<double>(r.stats.capped);
  st.counters["hits"] = static_cast<double>(r.stats.hits);
}

// Frame: args (n spheres, shadow 0 none / 1 hard, depth_only, width).
template <Impl I>
void BM_Frame(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0)), w = static_cast<int>(st.range(3));
  const Scene s = random_spheres_scene(n, 1, w, w * 9 / 16, st.range(1) ? Light::Shadow::Hard : Light::Shadow::None);
  const auto r = make(I, s);
  if (!r) {
    st.SkipWithError("backend cannot render the scene");
    return;
  }
  RenderOptions o;
  o.depth_only = st.range(2) != 0;
  RenderResult last = r->render(s.camera, o);  // warm-up: OSMesa compiles its shaders on the first draw
  for (auto _ : st) {
    last = r->render(s.camera, o);
    benchmark::DoNotOptimize(last.color.data.data());
  }
  report(st, last);
}

void Counts(benchmark::internal::Benchmark* b) {
  for (int n : {10, 100, 1000, 10000}) b->Args({n, 0, 0, 640});
  b->Args({1000, 1, 0, 640});  // hard shadows from the light
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}
BENCHMARK_TEMPLATE(BM_Frame, kOptimized)->Apply(Counts);
BENCHMARK_TEMPLATE(BM_Frame, kEmbreeMesh)->Apply(Counts);
BENCHMARK_TEMPLATE(BM_Frame, kOsmesa)->Args({10, 0, 0, 640})->Args({100, 0, 0, 640})->Args({1000, 0, 0, 640})
    ->Args({10000, 0, 0, 640})->Unit(benchmark::kMillisecond)->UseRealTime();
// Primary rays only (hit distances, no shading): optimized against Embree's analytic spheres.
BENCHMARK_TEMPLATE(BM_Frame, kOptimized)->Args({1000, 0, 1, 640})->Args({10000, 0, 1, 640})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_TEMPLATE(BM_Frame, kEmbree)->Args({1000, 0, 1, 640})->Args({10000, 0, 1, 640})->Unit(benchmark::kMillisecond)->UseRealTime();
// The reference at 160×90 and 80×45 (its frame at 640×360 takes minutes at 1000 spheres), with
// the optimized tracer at the same sizes for the ratio (the warm-up frame doubles its cost).
BENCHMARK_TEMPLATE(BM_Frame, kReference)->Args({100, 0, 0, 160})->Args({1000, 0, 0, 80})->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(1);
BENCHMARK_TEMPLATE(BM_Frame, kOptimized)->Args({100, 0, 0, 160})->Args({1000, 0, 0, 80})->Unit(benchmark::kMillisecond)->UseRealTime();

// Program pruning (optimized/cpu/sdf_program.h prune): one object of many leaves, a box with
// k³ spherical holes (a subtraction, so the BVH cannot split it), 640×360, shaded, one light;
// args (k, prune on). The same image either way (tests/optimized/raymarch_test.cpp).
Scene cheese_scene(int k) {
  std::string sdf = R"({"op": "subtraction", "rotate_deg": [20, 30, 0], "children": [{"shape": "box", "half_extents": [1, 1, 1]}, {"op": "union", "children": [)";
  const double spacing = 2.0 / k, r = 0.4 * spacing;
  for (int i = 0; i < k * k * k; ++i)
    sdf += (i ? ", " : "") + std::string(R"({"shape": "sphere", "radius": )") + std::to_string(r) + R"(, "translate": [)" +
           std::to_string(-1 + spacing * (0.5 + i % k)) + ", " + std::to_string(-1 + spacing * (0.5 + (i / k) % k)) + ", " +
           std::to_string(-1 + spacing * (0.5 + i / (k * k))) + "]}";
  sdf += "]}]}";
  return parse_scene(R"({"camera": {"eye": [0.6, 1.8, -4], "target": [0, 0, 0], "fov_y_deg": 40, "width": 640, "height": 360},
    "lights": [{"type": "directional", "direction": [-0.5, -1, 0.4], "intensity": 0.85}], "sdf": )" + sdf + "}", "cheese");
}

void BM_Cheese(benchmark::State& st) {
  const Scene s = cheese_scene(static_cast<int>(st.range(0)));
  opt::OptimizedRaymarchOptions o;
  o.prune = st.range(1) != 0;
  const auto r = opt::make_optimized_renderer(s, nullptr, o);
  RenderResult last;
  for (auto _ : st) last = r->render(s.camera, {});
  report(st, last);
}
BENCHMARK(BM_Cheese)->ArgNames({"k", "prune"})->ArgsProduct({{4, 8}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

// Run time against error: 1000 spheres, 640×360, depth only; args (−log10 ε, max_steps, relaxed).
// The error is measured against Embree's analytic hits: mean and max |t − t_Embree| over pixels
// both hit, and the pixels where they disagree on hit/miss (grazing rays and caps).
void BM_Sweep(benchmark::State& st) {
  static const Scene base = random_spheres_scene(1000, 1, 640, 360);
  static const Image truth = [] {
    std::string why;
    Registry r;
    embree::register_render_backends(r);
    RenderOptions o;
    o.depth_only = true;
    return r.render()[0]->prepare(base, &why)->render(base.camera, o).depth;
  }();
  Scene s = base;
  s.render.hit_epsilon = std::pow(10.0, -static_cast<double>(st.range(0)));
  s.render.max_steps = static_cast<int>(st.range(1));
  s.render.relaxed = st.range(2) != 0;
  const auto r = opt::make_optimized_renderer(s);
  RenderOptions o;
  o.depth_only = true;
  RenderResult last;
  for (auto _ : st) last = r->render(s.camera, o);
  report(st, last);
  const DepthDiff d = compare_depth(last.depth, truth, 0.0);
  st.counters["err_mean_m"] = d.mean_abs;
  st.counters["err_max_m"] = d.max_abs;
  st.counters["hit_miss"] = static_cast<double>(d.hit_miss);
}
BENCHMARK(BM_Sweep)
    ->ArgsProduct({{2, 3, 4, 5}, {32, 64, 256}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
