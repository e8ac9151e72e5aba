// XPBD frame time: n coarse bunnies (349 vertices, 1348 tets each) in a grid, dropped 0.1 m onto
// the ground, edge compliance 1e-6, volume compliance 0, friction 0.5/0.3, 10 substeps x 1
// iteration, dt 1/60 s. One benchmark iteration is one frame; the world is stepped 30 frames
// first so that every body is in contact. The target: 100 bunnies in 16.7 ms (60 fps).
// Reference, optimized and the Bullet peer are measured in the same run; compare their ratio, quote medians
// (--benchmark_repetitions=5 --benchmark_report_aggregates_only=true).
#include <benchmark/benchmark.h>

#include <cmath>

#include "core/io/formats.h"
#include "core/xpbd.h"
#include "optimized/cpu/xpbd.h"
#include "oracles/bullet/bullet.h"
#include "reference/xpbd/xpbd.h"

namespace {

softmarch::SoftBodyWorld grid_of_bunnies(int n) {
  using namespace softmarch;
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  const std::string path = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";
  const TetMesh mesh = io::read_tetgen(path);
  const int side = static_cast<int>(std::ceil(std::sqrt(n)));
  for (int i = 0; i < n; ++i) {
    Body b;
    b.mesh = path;
    b.translate = Vec3d(1.2 * (i % side), 0.6, 1.2 * (i / side));  // lowest point 0.1 m up
    b.edge_compliance = 1e-6;
    b.volume_compliance = 0;
    b.static_friction = 0.5;
    b.dynamic_friction = 0.3;
    add_body(w, mesh, b, "/bodies/" + std::to_string(i));
  }
  return w;
}

std::unique_ptr<softmarch::Simulation> make(int which, const softmarch::SoftBodyWorld& w) {
  if (which == 1) return softmarch::opt::make_optimized_simulation(w);
  if (which == 2) {
    softmarch::Registry r;
    softmarch::bullet::register_simulate_backend(r);
    return r.simulate()[0]->create(w, nullptr);
  }
  return std::make_unique<softmarch::ref::ReferenceSimulation>(w);
}

template <int Which>
void BM_Xpbd(benchmark::State& st) {
  const softmarch::SoftBodyWorld w = grid_of_bunnies(static_cast<int>(st.range(0)));
  std::unique_ptr<softmarch::Simulation> sim = make(Which, w);
  for (int f = 0; f < 30; ++f) sim->step_frame();
  for (auto _ : st) sim->step_frame();
  const softmarch::FrameDiagnostics d = softmarch::diagnose(w, sim->state(), 0, 0);
  st.counters["volume_err"] = std::abs(d.volume_ratio - 1);
  st.counters["inverted"] = d.inverted_tets;
  st.counters["contacts"] = d.contacts;
}

}  // namespace

BENCHMARK(BM_Xpbd<0>)->Name("BM_XpbdReference")->Arg(10)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Xpbd<1>)->Name("BM_XpbdOptimized")->Arg(10)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
// The peer: Bullet's btSoftBody on the same meshes, substeps and iterations (oracles/bullet).
BENCHMARK(BM_Xpbd<2>)->Name("BM_XpbdBullet")->Arg(10)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
