// XPBD benchmarks (the issue's): frames per second and tet-substeps per second for 1, 10, 100 and
// 1000 coarse bunnies (349 vertices, 1348 tets each) falling onto an SDF landscape, 10 substeps x 1
// iteration, dt 1/60 s, reference, optimized and the Bullet btSoftBody peer in one run; and run
// time against error at equal cost (substeps x iterations = 40).
//
// The landscape (conform::landscape, conformance/simulate_runner.cpp): an SDF plane y = 0 for the
// ground and one hill per 2 x 2 bunnies, a sphere of radius 1.5 m sunk to a 0.2 m high dome,
// centred between four bunnies, so every bunny lands on a hill's flank and the plane. Only
// primitives, so the Bullet peer takes the same world as rigid shapes (oracles/bullet/soft_body.cpp).
// Bunnies on a 1.2 m grid, lowest point 0.3 m up (0.1 m above the hilltops); edge compliance 1e-6,
// volume compliance 0, friction 0.5/0.3.
// One benchmark iteration is one frame, measured after `warmup` frames (30: every bunny has landed
// by frame 20; the reference at 1000 bunnies, about 10 s a frame, starts measuring at frame 0), over
// a fixed number of frames (the registrations below), so every backend measures the same window.
// BM_XpbdOptimizedBodyContacts: the same with physics.body_contacts on (the bunnies slide off the
// hills into each other in this window), optimized only; ...GridSearch finds the same contacts with
// the reference's search (a grid per pair) instead of the optimized one's per-body box hierarchies
// (optimized/cpu/body_contact.h), the same bits, for the speed-up's ratio in one run.
// Counters: fps and tet_substeps_per_s from the wall time of the measured frames; contacts, the
// volume error and inverted tets after them (so they are read after different frame counts on
// different backends), and with body contacts body_depth, the deepest vertex of a body left inside
// another (m, BodyContacts::overlap; one frame: BM_BodyContactOverlap gives its statistics over 60). Quote medians: --benchmark_repetitions=5 --benchmark_report_aggregates_only=true.
// The target: 100 bunnies at >= 60 fps, >= 5x Bullet's and >= 20x the reference's rate.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "conformance/conformance.h"
#include "core/io/formats.h"
#include "core/xpbd.h"
#include "optimized/cpu/body_contact.h"
#include "optimized/cpu/xpbd.h"
#include "oracles/bullet/bullet.h"
#include "reference/xpbd/body_contact.h"
#include "reference/xpbd/xpbd.h"

namespace {

using namespace softmarch;

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";

SoftBodyWorld bunnies_on_landscape(int n, int substeps = 10, int iterations = 1, bool body_contacts = false) {
  return conform::bunnies_on_landscape(kBunny, n, substeps, iterations, body_contacts);
}

std::unique_ptr<Simulation> make(int which, const SoftBodyWorld& w) {
  if (which == 1 || which == 3) return opt::make_optimized_simulation(w);
  if (which == 4) {
    opt::OptimizedXpbdOptions o;
    o.reference_contact_search = true;
    return opt::make_optimized_simulation(w, o);
  }
  if (which == 2) {
    Registry r;
    bullet::register_simulate_backend(r);
    std::string why;
    auto sim = r.simulate()[0]->create(w, &why);
    if (!sim) throw std::runtime_error("bullet peer refused the landscape: " + why);
    return sim;
  }
  return std::make_unique<ref::ReferenceSimulation>(w);
}

template <int Which>
void BM_Landscape(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  SoftBodyWorld w = bunnies_on_landscape(n, 10, 1, /*body_contacts=*/Which >= 3);
  if (Which == 5) w.physics.edge_contacts = false;
  std::unique_ptr<Simulation> sim = make(Which == 5 ? 3 : Which, w);
  const int warmup = (Which == 0 && n >= 1000) ? 0 : 30;
  for (int f = 0; f < warmup; ++f) sim->step_frame();
  double seconds = 0;
  std::int64_t frames = 0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    sim->step_frame();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++frames;
  }
  const FrameDiagnostics d = diagnose(w, sim->state(), 0, 0);
  st.counters["fps"] = static_cast<double>(frames) / seconds;
  st.counters["tet_substeps_per_s"] =
      static_cast<double>(w.tets.size()) * w.physics.substeps * static_cast<double>(frames) / seconds;
  st.counters["objects"] = static_cast<double>(w.sdf->children.size());
  st.counters["volume_err"] = std::abs(d.volume_ratio - 1);
  st.counters["inverted"] = d.inverted_tets;
  st.counters["contacts"] = d.contacts;
  st.counters["non_finite"] = d.non_finite;
  if (w.physics.body_contacts) {  // what the contact pass leaves inside after the last frame (m)
    const ref::BodyContacts::Overlap o = ref::BodyContacts(w).overlap(sim->state().x.data());
    st.counters["body_depth"] = o.max_depth;
    st.counters["edge_depth"] = o.max_edge_depth;
  }
}

// Run time against error at equal cost: substeps s and iterations k with s·k = 40 constraint sweeps
// a frame. Time: one frame of 10 bunnies on the landscape (optimized). Errors, computed once before
// timing, by the optimized solver (chain_err, volume_err) and by the reference in double
// (chain_err_ref, volume_err_ref; the float chain is limited by rounding at many substeps, where
// x += h v moves by h² g = 1.7e-6 m at 40 substeps against float's 6e-8 m at 1 m):
// - chain_err: a chain of 10 masses of 1 kg on springs of compliance 1e-4 m/N hanging 10 s with
//   damping 4/s, its elongation against the closed form α g m N(N+1)/2 (relative);
// - volume_err: the worst |V/V0 − 1| over 2 s while one bunny (volume compliance 0, edges 1e-6)
//   falls 0.5 m onto the ground and bounces.
SoftBodyWorld hanging_chain(int n, int substeps, int iterations) {
  SoftBodyWorld w;
  for (int i = 0; i <= n; ++i) {
    w.x.emplace_back(0, -0.1 * i, 0);
    w.v.emplace_back(0, 0, 0);
    w.inv_mass.push_back(i == 0 ? 0.0 : 1.0);
  }
  for (int i = 0; i < n; ++i) {
    w.edges.push_back({i, i + 1});
    w.edge_rest.push_back(0.1);
    w.edge_compliance.push_back(1e-4);
  }
  w.physics.substeps = substeps;
  w.physics.iterations = iterations;
  w.physics.damping = 4;
  return w;
}

void BM_Sweep(benchmark::State& st) {
  const int s = static_cast<int>(st.range(0)), k = static_cast<int>(st.range(1));
  const int n = 10;
  const SoftBodyWorld chain = hanging_chain(n, s, k);
  auto chain_sim = opt::make_optimized_simulation(chain);
  for (int f = 0; f < 600; ++f) chain_sim->step_frame();
  const double g = -chain.physics.gravity.y();
  const double exact = 1e-4 * g * 1.0 * n * (n + 1) / 2;
  const double elongation = -chain_sim->state().x.back().y() - n * 0.1;
  ref::ReferenceSimulation chain_ref(chain);
  for (int f = 0; f < 600; ++f) chain_ref.step_frame();
  const double elongation_ref = -chain_ref.state().x.back().y() - n * 0.1;

  SoftBodyWorld drop;
  drop.physics.substeps = s;
  drop.physics.iterations = k;
  drop.physics.ground_height = 0;
  Body b;
  b.mesh = kBunny;
  b.translate = Vec3d(0, 1.0, 0);  // lowest point 0.5 m up
  b.edge_compliance = 1e-6;
  b.volume_compliance = 0;
  add_body(drop, io::read_tetgen(kBunny), b, "/bodies/0");
  auto drop_sim = opt::make_optimized_simulation(drop);
  ref::ReferenceSimulation drop_ref(drop);
  double volume_err = 0, volume_err_ref = 0;
  for (int f = 0; f < 120; ++f) {
    drop_sim->step_frame();
    drop_ref.step_frame();
    volume_err = std::max(volume_err, std::abs(diagnose(drop, drop_sim->state(), f, 0).volume_ratio - 1));
    volume_err_ref = std::max(volume_err_ref, std::abs(diagnose(drop, drop_ref.state(), f, 0).volume_ratio - 1));
  }

  const SoftBodyWorld w = bunnies_on_landscape(10, s, k);
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 30; ++f) sim->step_frame();
  for (auto _ : st) sim->step_frame();
  st.counters["chain_err"] = std::abs(elongation / exact - 1);
  st.counters["chain_err_ref"] = std::abs(elongation_ref / exact - 1);
  st.counters["volume_err"] = volume_err;
  st.counters["volume_err_ref"] = volume_err_ref;
}

// One contact pass alone: every ordered pair of bodies whose boxes overlap, in body order, on the
// positions of BM_XpbdOptimizedBodyContacts/100 after 35 frames (its timed window), started from
// those positions each iteration; Fast = 0: the reference's grid per pair, 1: the optimized
// backend's box hierarchies (which then grow their boxes from the last iteration's, as between
// substeps). The two must push the same bits (checked before timing; `pushed` counts the contacts).
// Edges = 1: vertex then edge contacts, each pair in one call (Part::Both); 0: vertex contacts only.
template <int Fast, int Edges = 1>
void BM_BodyContactPass(benchmark::State& st) {
  const auto part = Edges == 1 ? ref::BodyContacts::Part::Both : ref::BodyContacts::Part::Vertices;
  const int n = static_cast<int>(st.range(0));
  const SoftBodyWorld w = bunnies_on_landscape(n, 10, 1, true);
  auto sim = opt::make_optimized_simulation(w);
  for (int f = 0; f < 35; ++f) sim->step_frame();
  const SimState s0 = sim->state();
  const ref::BodyContacts rule(w);
  opt::ContactSearch fast(rule, w.x);
  std::vector<double> inv_mass = w.inv_mass;
  std::vector<char> touched(w.x.size());
  std::vector<Aabb> boxes(static_cast<std::size_t>(rule.bodies()));
  auto pass = [&](std::vector<Vec3d>& x, bool use_fast) {
    for (int b = 0; b < rule.bodies(); ++b) {
      boxes[static_cast<std::size_t>(b)] = rule.box(b, x.data());
      fast.invalidate(b);
    }
    int pushed = 0;
    for (int a = 0; a < rule.bodies(); ++a)
      for (int b = 0; b < rule.bodies(); ++b) {
        const Aabb& ba = boxes[static_cast<std::size_t>(a)];
        const Aabb& bb = boxes[static_cast<std::size_t>(b)];
        if (a == b || Aabb::intersect(ba, bb).empty()) continue;
        pushed += use_fast ? fast.resolve(a, b, ba, bb, x.data(), inv_mass.data(), touched.data(), s0.x.data(), nullptr,
                                          true, part)
                           : rule.resolve(a, b, ba, bb, x.data(), inv_mass.data(), touched.data(), s0.x.data(), nullptr,
                                          true, part);
      }
    return pushed;
  };
  std::vector<Vec3d> x_ref = s0.x, x_fast = s0.x;
  const int pushed = pass(x_ref, false);
  if (pass(x_fast, true) != pushed || x_ref != x_fast) {
    st.SkipWithError("the two searches pushed different contacts");
    return;
  }
  std::vector<Vec3d> x;
  for (auto _ : st) {
    x = s0.x;
    benchmark::DoNotOptimize(pass(x, Fast == 1));
  }
  st.counters["pushed"] = pushed;
}

// What the body pass leaves inside, as a quality measure beside the timings: the 100 bunnies of
// BM_XpbdOptimizedBodyContacts (second argument 1) or BM_XpbdOptimizedVertexContacts (0), frames 31
// to 90, after each frame (BodyContacts::overlap): the boundary vertices of a body inside another,
// their mean count and the median and worst over the frames of the deepest one (m); and the
// boundary edges through another with neither end inside, the same. One iteration of 90 frames;
// the time is not a benchmark.
void BM_BodyContactOverlap(benchmark::State& st) {
  SoftBodyWorld w = bunnies_on_landscape(static_cast<int>(st.range(0)), 10, 1, true);
  w.physics.edge_contacts = st.range(1) != 0;
  const ref::BodyContacts rule(w);
  std::vector<double> deepest, deepest_edge;
  long inside = 0, edges = 0;
  for (auto _ : st) {
    auto sim = opt::make_optimized_simulation(w);
    for (int f = 1; f <= 90; ++f) {
      sim->step_frame();
      if (f <= 30) continue;
      const ref::BodyContacts::Overlap o = rule.overlap(sim->state().x.data());
      deepest.push_back(o.max_depth);
      deepest_edge.push_back(o.max_edge_depth);
      inside += o.vertices;
      edges += o.edges;
    }
  }
  std::sort(deepest.begin(), deepest.end());
  std::sort(deepest_edge.begin(), deepest_edge.end());
  const double n = static_cast<double>(deepest.size());
  st.counters["inside_per_frame"] = static_cast<double>(inside) / n;
  st.counters["median_depth"] = deepest[deepest.size() / 2];
  st.counters["worst_depth"] = deepest.back();
  st.counters["edges_per_frame"] = static_cast<double>(edges) / n;
  st.counters["median_edge_depth"] = deepest_edge[deepest_edge.size() / 2];
  st.counters["worst_edge_depth"] = deepest_edge.back();
}

}  // namespace

// Every backend measures the same window, frames 31 to 40 (10 iterations), at 1, 10 and 100
// bunnies. At 1000: optimized the same; Bullet frames 31 to 35, once (about 2.5 s a frame); the
// reference frame 1, once (about 10 s a frame). Repetitions given here override
// --benchmark_repetitions.
BENCHMARK(BM_Landscape<0>)->Name("BM_XpbdReference")->Arg(1)->Arg(10)->Arg(100)->Iterations(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Landscape<0>)->Name("BM_XpbdReference")->Arg(1000)->Iterations(1)->Repetitions(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Landscape<1>)
    ->Name("BM_XpbdOptimized")
    ->Arg(1)
    ->Arg(2)
    ->Arg(4)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Body against body on (optimized): the contact pass between the halves of each substep.
BENCHMARK(BM_Landscape<3>)->Name("BM_XpbdOptimizedBodyContacts")->Arg(10)->Arg(100)->Iterations(10)->Unit(benchmark::kMillisecond)->UseRealTime();
// The same with physics.edge_contacts off: vertex contacts only.
BENCHMARK(BM_Landscape<5>)->Name("BM_XpbdOptimizedVertexContacts")->Arg(10)->Arg(100)->Iterations(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Landscape<4>)->Name("BM_XpbdOptimizedBodyContactsGridSearch")->Arg(10)->Arg(100)->Iterations(10)->Unit(benchmark::kMillisecond)->UseRealTime();
// The peer: Bullet's btSoftBody on the same meshes, substeps, iterations and landscape (oracles/bullet).
BENCHMARK(BM_Landscape<2>)->Name("BM_XpbdBullet")->Arg(1)->Arg(10)->Arg(100)->Iterations(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Landscape<2>)->Name("BM_XpbdBullet")->Arg(1000)->Iterations(5)->Repetitions(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BodyContactPass<0>)->Name("BM_BodyContactPassGrid")->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BodyContactPass<1>)->Name("BM_BodyContactPassHierarchy")->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BodyContactPass<1, 0>)->Name("BM_BodyContactPassHierarchyVertices")->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BodyContactOverlap)->Args({10, 1})->Args({20, 1})->Args({40, 1})->Args({100, 1})->Args({100, 0})->Iterations(1)->Repetitions(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sweep)
    ->ArgNames({"substeps", "iterations"})
    ->Args({1, 40})
    ->Args({2, 20})
    ->Args({4, 10})
    ->Args({5, 8})
    ->Args({8, 5})
    ->Args({10, 4})
    ->Args({20, 2})
    ->Args({40, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_MAIN();
