// The delaunay cases: a point set (conformance/point_sets.h) through one backend, then one metric:
//   delaunay_invalid    the number of failed checks of cgal::check_delaunay (exact predicates);
//   tet_set_difference  |A △ B| against the reference's or CGAL's tet set (canonical form);
//   shuffle_difference  |A △ B| between the input and a shuffled copy, indices mapped back.
// The backend's time is its triangulate() call alone.
#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "conformance/conformance.h"
#include "conformance/point_sets.h"
#include "oracles/cgal/cgal.h"

namespace softmarch::conform {
namespace {

std::size_t symmetric_difference(const std::vector<std::array<int, 4>>& a, const std::vector<std::array<int, 4>>& b) {
  std::size_t common = 0;
  for (std::size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i] < b[j]) ++i;
    else if (b[j] < a[i]) ++j;
    else ++common, ++i, ++j;
  }
  return a.size() + b.size() - 2 * common;
}

}  // namespace

Result run_delaunay_case(const Case& c, const DelaunayBackend& backend, const std::string& suite, DelaunayContext* shared) {
  PendingResult pending(c, backend.name(), suite);
  Result& r = pending.r;
  auto done = [&](Status st, std::string note) { return pending.done(st, std::move(note)); };
  try {
    if (const std::string why = backend.unavailable_reason(); !why.empty()) return done(Status::Skip, why);
    if (c.metric == Metric::TetSetDifference && backend.name() == c.against)
      return done(Status::Skip, "this backend is the case's truth");
    const Tolerance* found = pending.tolerance(c);
    if (!found)
      return done(Status::Skip, c.metric == Metric::TetSetDifference
                                    ? "degenerate input: this backend breaks ties by another rule (validity is checked instead)"
                                    : "the case states no tolerance for this backend");
    const Tolerance& tol = *found;
    r.tolerance_derivation = tol.derivation;
    r.tolerance = tol.value;
    DelaunayContext local;
    DelaunayContext& ctx = shared ? *shared : local;
    if (!ctx.ready) {
      ctx.points = make_point_set(c.point_kind, c.samples.count(suite) ? c.samples.at(suite) : 1000, c.seed);
      ctx.ready = true;
    }
    r.samples = ctx.points.size();
    const auto b0 = std::chrono::steady_clock::now();
    const DelaunayResult out = backend.triangulate(ctx.points, {});
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    const std::string seed_note = " (points " + c.point_kind + ", seed " + std::to_string(c.seed) + ")";
    double value = 0;
    std::string note = std::to_string(out.tets.size()) + " tets";
    if (c.metric == Metric::DelaunayInvalid) {
      const cgal::DelaunayValidity v = cgal::check_delaunay(ctx.points, out);
      value = static_cast<double>(v.errors());
      note = v.summary();
    } else if (c.metric == Metric::TetSetDifference) {
      auto it = ctx.canonical.find(c.against);
      if (it == ctx.canonical.end()) {
        const DelaunayBackend* truth = Registry::instance().find_delaunay(c.against);
        if (!truth) return done(Status::Skip, "no backend \"" + c.against + "\" in this build");
        it = ctx.canonical.emplace(c.against, canonical_tets(truth->triangulate(ctx.points, {}).tets)).first;
      }
      value = static_cast<double>(symmetric_difference(canonical_tets(out.tets), it->second));
      note += ", " + std::to_string(it->second.size()) + " in " + c.against + "'s";
    } else {
      std::vector<int> perm(ctx.points.size());
      std::iota(perm.begin(), perm.end(), 0);
      std::mt19937_64 rng(c.seed ^ 0x5bd1e995u);
      std::shuffle(perm.begin(), perm.end(), rng);
      std::vector<Vec3d> shuffled(perm.size());
      for (std::size_t k = 0; k < perm.size(); ++k) shuffled[k] = ctx.points[perm[k]];
      DelaunayResult s = backend.triangulate(shuffled, {});
      for (auto& t : s.tets)
        for (int& x : t) x = perm[x];
      value = static_cast<double>(symmetric_difference(canonical_tets(out.tets), canonical_tets(s.tets)));
    }
    r.value = value;
    const bool pass = value <= tol.value;
    return done(pass ? Status::Pass : Status::Fail, note + (pass ? "" : seed_note));
  } catch (const std::exception& e) {
    return done(Status::Fail, std::string("error: ") + e.what() + " (points " + c.point_kind + ", seed " +
                                  std::to_string(c.seed) + ")");
  }
}

}  // namespace softmarch::conform
