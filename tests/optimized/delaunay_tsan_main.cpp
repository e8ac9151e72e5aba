// ThreadSanitizer driver for the optimized Delaunay's parallel insertion: scripts/tsan-delaunay.sh
// builds it with -fsanitize=thread and runs it. Exit 0 when every thread count gave the same tets
// (and ThreadSanitizer, which exits 66 on a report, found no race).
#include <tbb/global_control.h>
#include <cstdio>
#include "conformance/point_sets.h"
#include "optimized/cpu/delaunay.h"
using namespace softmarch;
int main() {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);  // TBB is not instrumented
  int bad = 0;
  for (const char* kind : {"uniform", "clustered", "grid"}) {
    const int threads = kind[0] == 'g' ? 2 : 3;
    const auto p = conform::make_point_set(kind, kind[0] == 'g' ? 26 : 30000, 3);
    const auto a = opt::delaunay(p, {.threads = 1}), b = opt::delaunay(p, {.threads = threads});
    std::printf("%s: %zu tets, parallel %llu deferred %llu, same %d\n", kind, b.tets.size(),
                (unsigned long long)b.stats.parallel_points, (unsigned long long)b.stats.deferred_points, a.tets == b.tets);
    bad += a.tets != b.tets;
  }
  return bad;
}
