// Delaunay throughput and peak memory: reference, optimized, CGAL sequential and CGAL parallel on
// the same inputs in one run — 10^4, 10^5 and 10^6 uniform points in the unit cube and a 100³
// integer grid (every cube's eight corners cospherical). Counters: points/s (items_per_second),
// tets, peak_MB (the peak resident memory of a fresh process that makes the input and runs the
// same triangulation alone, `bench_delaunay --peak BACKEND INPUT N` re-executed, less base_MB:
// that process's resident memory before it made the input, i.e. the binary and its libraries).
//
//   bench_delaunay --benchmark_filter='uniform/1000000'    bench_delaunay --benchmark_repetitions=5
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "conformance/conformance.h"
#include "core/backend.h"

namespace {

using softmarch::Vec3d;

std::vector<Vec3d> make_input(const std::string& kind, long n) {
  std::vector<Vec3d> p;
  if (kind == "grid") {  // n per side, integer coordinates
    for (long i = 0; i < n; ++i)
      for (long j = 0; j < n; ++j)
        for (long k = 0; k < n; ++k) p.emplace_back(double(i), double(j), double(k));
    return p;
  }
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  p.resize(static_cast<std::size_t>(n));
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

const softmarch::DelaunayBackend& backend(const std::string& name) {
  softmarch::conform::register_all_backends();
  const auto* b = softmarch::Registry::instance().find_delaunay(name);
  if (!b) {
    std::fprintf(stderr, "no delaunay backend '%s'\n", name.c_str());
    std::exit(2);
  }
  return *b;
}

// This process's resident set now, in MB (VmRSS).
double rss_mb() {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  double kb = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "VmRSS: %lf kB", &kb) == 1) break;
  std::fclose(f);
  return kb / 1024.0;
}

// Runs the triangulation in a fresh process and returns its peak RSS in MB above the process's
// own before the input was made (−1 on failure); *base gets that baseline.
double peak_mb(const std::string& name, const std::string& kind, long n, double* base) {
  char self[4096] = {};
  if (readlink("/proc/self/exe", self, sizeof self - 1) <= 0) return -1;
  const std::string cmd = std::string(self) + " --peak " + name + " " + kind + " " + std::to_string(n);
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return -1;
  double mb = -1;
  if (std::fscanf(f, "%lf %lf", &mb, base) != 2) mb = -1;
  pclose(f);
  return mb;
}

void BM_Delaunay(benchmark::State& st, const std::string& name, const std::string& kind, long n) {
  const auto& b = backend(name);
  const auto pts = make_input(kind, n);
  std::size_t tets = 0;
  for (auto _ : st) {
    auto r = b.triangulate(pts, {});
    tets = r.tets.size();
    benchmark::DoNotOptimize(r.tets.data());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations()) * static_cast<int64_t>(pts.size()));
  st.counters["tets"] = static_cast<double>(tets);
  double base = 0;
  st.counters["peak_MB"] = peak_mb(name, kind, n, &base);
  st.counters["base_MB"] = base;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::strcmp(argv[1], "--peak") == 0) {
    // The process's resident memory before the input is made is this binary and its libraries
    // (all of softmarch's backends, Mesa's LLVM included: ≈ 55 MB); it is subtracted, so the
    // figure is what a program that makes the input and triangulates it adds to its own.
    const auto& b = backend(argv[2]);
    const double base = rss_mb();
    const auto pts = make_input(argv[3], std::atol(argv[4]));
    auto r = b.triangulate(pts, {});
    benchmark::DoNotOptimize(r.tets.data());
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    std::printf("%.1f %.1f\n", static_cast<double>(u.ru_maxrss) / 1024.0 - base, base);
    return 0;
  }
  for (const char* name : {"reference", "optimized", "cgal", "cgal-parallel"}) {
    for (long n : {10000L, 100000L, 1000000L}) {
      auto* bm = benchmark::RegisterBenchmark(("delaunay/" + std::string(name) + "/uniform/" + std::to_string(n)).c_str(),
                                              BM_Delaunay, std::string(name), std::string("uniform"), n);
      bm->Unit(benchmark::kMillisecond)->UseRealTime();
      if (n >= 100000) bm->Iterations(1);
    }
    benchmark::RegisterBenchmark(("delaunay/" + std::string(name) + "/grid/100").c_str(), BM_Delaunay, std::string(name),
                                 std::string("grid"), 100L)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Iterations(1);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
