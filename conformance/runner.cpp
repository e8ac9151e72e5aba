// The conformance runner: sampling, the metrics, and the loop over cases × backends.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <random>
#include <sstream>

#include "conformance/conformance.h"
#include "core/error.h"
#include "conformance/truth.h"
#include "core/tessellate.h"
#include "oracles/cgal/cgal.h"
#include "reference/sdf/sdf.h"

namespace softmarch::conform {
namespace {

// The tessellation that stands for the true surface where a metric needs CGAL.
constexpr double kTruthMeshRelativeError = 2e-4;

struct Sampling {
  Aabb region;
  double scale = 1;                 // size of the shape (largest extent of its bounds)
  std::vector<Vec3d> zero;          // points on the reference's zero set (bisection to 1e-13)
  std::vector<Vec3d> queries;       // the mixture described in docs/conformance.md
};

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}
std::string point_str(const Vec3d& p) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

Vec3d uniform_in(const Aabb& b, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return {b.lo.x() + u(rng) * (b.hi.x() - b.lo.x()), b.lo.y() + u(rng) * (b.hi.y() - b.lo.y()),
          b.lo.z() + u(rng) * (b.hi.z() - b.lo.z())};
}

// Builds the sample set; throws std::runtime_error with a message when the case cannot be sampled.
Sampling make_sampling(const Case& c, std::size_t n, std::mt19937_64& rng) {
  Sampling s;
  const Aabb b = ref::bounds(c.sdf);
  if (c.region) {
    s.region = *c.region;
  } else {
    if (!b.bounded() || b.empty()) throw std::runtime_error("the shape is unbounded: the case must give inputs/region");
    const double grow = 0.5 * b.extent().maxCoeff();
    s.region = b.expanded(grow);
  }
  s.scale = (b.bounded() && !b.empty()) ? b.extent().maxCoeff() : s.region.extent().maxCoeff() / 3;

  // Zero set: bisection between random inside and outside points of the region.
  std::vector<Vec3d> in, out;
  for (std::size_t i = 0; i < 8 * n + 1000 && (in.size() < n || out.size() < n); ++i) {
    const Vec3d p = uniform_in(s.region, rng);
    (ref::distance(c.sdf, p) < 0 ? in : out).push_back(p);
  }
  if (in.empty() || out.empty()) throw std::runtime_error("the sampling region holds no inside or no outside point");
  const std::size_t nz = std::min<std::size_t>(n, 20000);
  std::uniform_int_distribution<std::size_t> pi(0, in.size() - 1), po(0, out.size() - 1);
  for (std::size_t i = 0; i < nz; ++i) {
    Vec3d a = in[pi(rng)], bb = out[po(rng)];
    for (int it = 0; it < 200 && (a - bb).norm() > 1e-13 * s.scale; ++it) {
      const Vec3d m = 0.5 * (a + bb);
      (ref::distance(c.sdf, m) < 0 ? a : bb) = m;
    }
    s.zero.push_back(0.5 * (a + bb));
  }

  // Queries: 40% uniform in the region, 40% near the zero set (σ = 0.02 scale), 10% very near
  // (σ = 1e-3 scale), 10% near the corners and edges of the bounding box (σ = 0.05 scale).
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<std::size_t> pz(0, s.zero.size() - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Aabb corners_box = (b.bounded() && !b.empty()) ? b : s.region;
  for (std::size_t i = 0; i < n; ++i) {
    const double pick = u(rng);
    Vec3d p;
    if (pick < 0.4) {
      p = uniform_in(s.region, rng);
    } else if (pick < 0.9) {
      const double sigma = (pick < 0.8 ? 0.02 : 1e-3) * s.scale;
      p = s.zero[pz(rng)] + sigma * Vec3d(g(rng), g(rng), g(rng));
    } else {
      // a corner, or a point on an edge: two coordinates at lo/hi, one free
      Vec3d q;
      const int free_axis = static_cast<int>(u(rng) * 4);  // 3 = a corner
      for (int k = 0; k < 3; ++k)
        q[k] = k == free_axis ? corners_box.lo[k] + u(rng) * (corners_box.hi[k] - corners_box.lo[k])
                              : (u(rng) < 0.5 ? corners_box.lo[k] : corners_box.hi[k]);
      p = q + 0.05 * s.scale * Vec3d(g(rng), g(rng), g(rng));
    }
    s.queries.push_back(p);
  }
  return s;
}

struct Evaluated {
  std::vector<double> f;
  bool nan = false;
  Vec3d nan_at = Vec3d::Zero();
};

Evaluated eval(const SdfField& field, const std::vector<Vec3d>& pts) {
  Evaluated e;
  e.f.resize(pts.size());
  field.distance(pts, e.f);
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!std::isfinite(e.f[i])) {
      e.nan = true;
      e.nan_at = pts[i];
      break;
    }
  return e;
}

}  // namespace

struct CaseContext::Impl {
  bool prepared = false;
  std::string sampling_error, truth_skip;
  Sampling sampling;
  std::mt19937_64 rng_after_sampling;
  double truth_h = 0;          // Hausdorff bound of the truth mesh (0 without one)
  std::vector<double> truth;   // per query: closed form, or the mesh's signed distance
  std::vector<int> sides;      // per query: CGAL's side of the truth mesh (sign cases)
};

CaseContext::CaseContext() : impl(std::make_unique<Impl>()) {}
CaseContext::~CaseContext() = default;

namespace {

// Whether the case's truth is the CGAL mesh of its tessellation (sign cases, distance vs cgal).
bool needs_mesh_truth(const Case& c) {
  return c.metric == Metric::SignDisagreements || (c.metric == Metric::MaxAbsError && c.against == "cgal");
}

void prepare(CaseContext::Impl& ctx, const Case& c, std::size_t n) {
  ctx.prepared = true;
  std::mt19937_64 rng(c.seed);
  try {
    ctx.sampling = make_sampling(c, n, rng);
  } catch (const std::exception& e) {
    ctx.sampling_error = e.what();
    return;
  }
  ctx.rng_after_sampling = rng;
  const auto& q = ctx.sampling.queries;
  if (needs_mesh_truth(c)) {  // a CGAL mesh stands for the true surface
    std::string why;
    auto t = tessellate(c.sdf, kTruthMeshRelativeError, &why);
    if (!t) {
      ctx.truth_skip = "no tessellation for the truth: " + why;
      return;
    }
    ctx.truth_h = t->hausdorff_bound;
    const cgal::TriangleMeshOracle mesh(t->mesh);
    ctx.sides.resize(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) ctx.sides[i] = mesh.side(q[i]);
    if (c.metric == Metric::MaxAbsError) {
      ctx.truth.resize(q.size());
      for (std::size_t i = 0; i < q.size(); ++i) ctx.truth[i] = ctx.sides[i] * mesh.unsigned_distance(q[i]);
    }
  } else if (has_closed_form(c.sdf) && (c.metric == Metric::MaxAbsError || c.metric == Metric::BoundExcess)) {
    ctx.truth.resize(q.size());
    for (std::size_t i = 0; i < q.size(); ++i) ctx.truth[i] = *closed_form_distance(c.sdf, q[i]);
  }
}

// The body of run_case; run_case turns its exceptions into a FAIL.
Result run_case_unguarded(const Case& c, const SdfBackend& backend, const std::string& suite, Result& r,
                          CaseContext* shared) {
  r.case_id = c.id;
  r.backend = backend.name();
  r.metric = to_string(c.metric);
  r.suite = suite;
  r.seed = c.seed;
  auto t0 = std::chrono::steady_clock::now();
  auto done = [&](Status st, std::string note) {
    r.status = st;
    r.note = std::move(note);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  if (const std::string why = backend.unavailable_reason(); !why.empty()) return done(Status::Skip, why);
  if (needs_mesh_truth(c) &&
      backend.name() == "cgal")
    return done(Status::Skip, "the truth of this case is the cgal oracle itself");
  auto tol_it = c.tolerance.find(backend.name());
  if (tol_it == c.tolerance.end()) tol_it = c.tolerance.find("default");
  if (tol_it == c.tolerance.end()) return done(Status::Skip, "the case states no tolerance for this backend");
  const Tolerance& tol = tol_it->second;
  r.tolerance_derivation = tol.derivation;


  std::string why;
  std::unique_ptr<SdfField> field = backend.compile(c.sdf, &why);
  if (!field) return done(Status::Skip, "unsupported: " + why);
  const SdfFieldInfo info = field->info();

  const std::size_t n = c.samples.count(suite) ? c.samples.at(suite) : 20000;
  r.samples = n;
  CaseContext local;
  CaseContext::Impl& ctx = *(shared ? shared : &local)->impl;
  if (!ctx.prepared) {
    prepare(ctx, c, n);
    t0 = std::chrono::steady_clock::now();  // the time column is the backend's own work
  }
  if (!ctx.sampling_error.empty()) return done(Status::Fail, "cannot sample the case: " + ctx.sampling_error);
  if (!ctx.truth_skip.empty()) return done(Status::Skip, ctx.truth_skip);
  const Sampling& s = ctx.sampling;
  std::mt19937_64 rng = ctx.rng_after_sampling;
  const std::string seed_note = " (seed " + std::to_string(c.seed) + ")";
  const double truth_h = ctx.truth_h;

  const Evaluated e = eval(*field, s.queries);
  if (e.nan) return done(Status::Fail, "non-finite distance at " + point_str(e.nan_at) + seed_note);

  double value = 0, limit = tol.value;
  std::string note;
  switch (c.metric) {
    case Metric::MaxAbsError: {
      if (tol.plus_surface_error) limit += tol.surface_error_factor * info.surface_error;
      // Against the CGAL mesh: where the two surfaces disagree on a point's side, the point lies
      // between them, so |f_true| <= h and d_mesh <= h: a signed error of up to 2h.
      if (c.against == "cgal") limit += 2 * truth_h;
      std::size_t worst = 0;
      for (std::size_t i = 0; i < s.queries.size(); ++i) {
        const double err = std::abs(e.f[i] - ctx.truth[i]);
        if (err > value) value = err, worst = i;
      }
      note = "worst at " + point_str(s.queries[worst]);
      break;
    }
    case Metric::SignDisagreements: {
      const double band = tol.band + truth_h + info.surface_error;
      std::size_t checked = 0, bad = 0, first = 0;
      for (std::size_t i = 0; i < s.queries.size(); ++i) {
        if (std::abs(e.f[i]) <= band) continue;
        const int side = ctx.sides[i];
        if (side == 0) continue;
        ++checked;
        if ((e.f[i] < 0) != (side < 0)) {
          if (bad++ == 0) first = i;
        }
      }
      value = static_cast<double>(bad);
      note = std::to_string(checked) + " points off the band |f| <= " + fmt(band) + " checked";
      if (bad) note += "; first at " + point_str(s.queries[first]);
      break;
    }
    case Metric::LipschitzRatio: {
      std::uniform_real_distribution<double> u(-3.0, -0.3);
      std::normal_distribution<double> g(0.0, 1.0);
      std::vector<Vec3d> b(s.queries.size());
      for (std::size_t i = 0; i < b.size(); ++i) {
        Vec3d d(g(rng), g(rng), g(rng));
        b[i] = s.queries[i] + d.normalized() * (s.scale * std::pow(10.0, u(rng)));
      }
      const Evaluated eb = eval(*field, b);
      if (eb.nan) return done(Status::Fail, "non-finite distance at " + point_str(eb.nan_at) + seed_note);
      std::size_t worst = 0;
      for (std::size_t i = 0; i < b.size(); ++i) {
        const double ratio = std::abs(e.f[i] - eb.f[i]) / (info.lipschitz * (s.queries[i] - b[i]).norm());
        if (ratio > value) value = ratio, worst = i;
      }
      limit = 1.0 + tol.value;
      note = "L = " + fmt(info.lipschitz) + "; worst pair " + point_str(s.queries[worst]) + " " + point_str(b[worst]);
      break;
    }
    case Metric::BoundExcess: {
      const bool exact_truth = has_closed_form(c.sdf);
      value = -kInf;
      std::size_t worst = 0;
      for (std::size_t i = 0; i < s.queries.size(); ++i) {
        double dist;
        if (exact_truth) {
          dist = std::abs(ctx.truth[i]);
        } else {  // an upper bound of the distance to the zero set: the nearest zero sample
          dist = kInf;
          for (const Vec3d& z : s.zero) dist = std::min(dist, (s.queries[i] - z).squaredNorm());
          dist = std::sqrt(dist);
        }
        const double excess = std::abs(e.f[i]) / info.lipschitz - dist;
        if (excess > value) value = excess, worst = i;
      }
      if (tol.plus_surface_error) limit += tol.surface_error_factor * info.surface_error;
      note = std::string(exact_truth ? "against the closed-form distance" : "against the nearest of " +
                                                                                std::to_string(s.zero.size()) + " zero-set samples") +
             "; worst at " + point_str(s.queries[worst]);
      break;
    }
    case Metric::BoundsEscapes: {
      const Aabb& box = info.bounds;
      const double slack = 1e-9 * s.scale + tol.value;
      std::size_t zero_out = 0, solid_out = 0;
      for (const Vec3d& z : s.zero)
        if (!box.contains(z, slack + info.surface_error)) ++zero_out;
      const Aabb wide = s.region.expanded(0.5 * s.region.extent().maxCoeff());
      std::vector<Vec3d> far;
      for (std::size_t i = 0; i < n; ++i) {
        const Vec3d p = uniform_in(wide, rng);
        if (!box.contains(p, slack)) far.push_back(p);
      }
      const Evaluated ef = eval(*field, far);
      for (double v : ef.f)
        if (v <= 0) ++solid_out;
      value = static_cast<double>(zero_out + solid_out);
      limit = 0;
      note = std::to_string(zero_out) + " of " + std::to_string(s.zero.size()) + " zero-set samples and " +
             std::to_string(solid_out) + " of " + std::to_string(far.size()) + " points outside the box with f <= 0";
      break;
    }
    case Metric::ScenarioError:
    case Metric::ColorDifference:
    case Metric::DepthDifference:
    case Metric::DepthBracket:
    case Metric::NormalAngle:
    case Metric::DelaunayInvalid:
    case Metric::TetSetDifference:
    case Metric::ShuffleDifference:
      return done(Status::Skip, "a delaunay metric on an sdf backend (run_delaunay_case runs these)");
  }
  r.value = value;
  r.tolerance = limit;
  const bool pass = value <= limit;
  return done(pass ? Status::Pass : Status::Fail, note + (pass ? "" : seed_note));
}

}  // namespace

Result run_case(const Case& c, const SdfBackend& backend, const std::string& suite, CaseContext* shared) {
  Result r;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    return run_case_unguarded(c, backend, suite, r, shared);
  } catch (const std::exception& e) {
    // A backend or oracle that throws fails the case; the run goes on.
    r.status = Status::Fail;
    r.note = std::string("error: ") + e.what() + " (seed " + std::to_string(c.seed) + ")";
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
}


RunSummary run(const std::vector<Case>& cases, const RunOptions& opts) {
  RunSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  const auto& backends = Registry::instance().sdf();
  const auto& dt_backends = Registry::instance().delaunay();
  const auto& sim_backends = Registry::instance().simulate();
  const auto& render_backends = Registry::instance().render();
  for (const std::string& name : opts.impls)
    if (!Registry::instance().find_sdf(name) && !Registry::instance().find_delaunay(name) &&
        !Registry::instance().find_simulate(name) && !Registry::instance().find_render(name)) {
      std::string known;
      for (const auto& b : backends) known += (known.empty() ? "" : ", ") + b->name();
      for (const auto& b : dt_backends)
        if (!Registry::instance().find_sdf(b->name())) known += ", " + b->name();
      for (const auto& b : sim_backends)
        if (!Registry::instance().find_sdf(b->name()) && !Registry::instance().find_delaunay(b->name())) known += ", " + b->name();
      for (const auto& b : render_backends)
        if (!Registry::instance().find_sdf(b->name()) && !Registry::instance().find_delaunay(b->name()) &&
            !Registry::instance().find_simulate(b->name()))
          known += ", " + b->name();
      throw UsageError("--impl: unknown backend '" + name + "' (this build has: " + known + ")");
    }
  auto selected = [&](const std::string& name) {
    return opts.impls.empty() || std::find(opts.impls.begin(), opts.impls.end(), name) != opts.impls.end();
  };
  std::size_t k = 0, total = 0;
  for (const Case& c : cases)
    if (std::find(c.suites.begin(), c.suites.end(), opts.suite) != c.suites.end() &&
        (!opts.only || std::regex_search(c.id, *opts.only)))
      ++total;
  for (const Case& c : cases) {
    if (std::find(c.suites.begin(), c.suites.end(), opts.suite) == c.suites.end()) continue;
    if (opts.only && !std::regex_search(c.id, *opts.only)) continue;
    ++k;
    if (opts.progress) std::cerr << "\r[" << k << "/" << total << "] " << c.id << "            " << std::flush;
    if (c.capability == "render") {
      std::vector<const RenderBackend*> chosen;
      for (const auto& b : render_backends)
        if (selected(b->name())) chosen.push_back(b.get());
      for (Result& r : run_render_case(c, chosen, opts.suite, opts.artifacts_dir)) {
        (r.status == Status::Pass ? sum.pass : r.status == Status::Fail ? sum.fail : sum.skip)++;
        sum.results.push_back(std::move(r));
      }
      continue;
    }
    if (c.capability == "simulate") {
      for (const auto& b : sim_backends) {
        if (!selected(b->name())) continue;
        Result r = run_simulate_case(c, *b, opts.suite);
        (r.status == Status::Pass ? sum.pass : r.status == Status::Fail ? sum.fail : sum.skip)++;
        sum.results.push_back(std::move(r));
      }
      continue;
    }
    if (c.capability == "delaunay") {
      DelaunayContext shared;
      for (const auto& b : dt_backends) {
        if (!selected(b->name())) continue;
        Result r = run_delaunay_case(c, *b, opts.suite, &shared);
        (r.status == Status::Pass ? sum.pass : r.status == Status::Fail ? sum.fail : sum.skip)++;
        sum.results.push_back(std::move(r));
      }
      continue;
    }
    CaseContext shared;  // samples and truth, computed once for all backends of this case
    for (const auto& b : backends) {
      if (!selected(b->name())) continue;
      Result r = run_case(c, *b, opts.suite, &shared);
      (r.status == Status::Pass ? sum.pass : r.status == Status::Fail ? sum.fail : sum.skip)++;
      sum.results.push_back(std::move(r));
    }
  }
  if (opts.progress && total) std::cerr << "\r" << std::string(60, ' ') << "\r";
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace softmarch::conform
