// softmarch delaunay: a point set to its Delaunay tetrahedralization (TetGen .ele).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "oracles/cgal/cgal.h"

namespace softmarch::app {

namespace {
const char* kHelp = R"(usage: softmarch delaunay POINTS.xyz -o OUT.ele [--impl NAME] [--threads N] [--check]

Delaunay tetrahedralization of the points in POINTS.xyz (x y z per line, # comments). Writes
OUT.ele (TetGen, 0-based) whose indices refer to the input points in input order; a duplicate point
is merged into its first occurrence, whose index is the one used. Tets are positively oriented:
((p1-p0) x (p2-p0)) . (p3-p0) > 0. On degenerate input (cospherical, coplanar subsets) the reference
and optimized backends break ties by the same symbolic perturbation, so they agree tet for tet;
cgal perturbs differently and agrees in general position. Prints a summary.

  -o OUT.ele      the output (required)
  --impl NAME     reference | optimized | cgal | cgal-parallel (default optimized)
  --threads N     worker threads for backends that use them (default: all cores)
  --check         validate the output with CGAL's exact predicates (orientation, empty spheres,
                  volume = convex hull, Euler characteristic, every point used); exit 1 if invalid

exit codes: 0 success, 1 --check found the output invalid, 2 bad input or usage (including input
whose distinct points are all coplanar: no tetrahedron exists; nothing is written then).
)";
}  // namespace

int parse_int(const std::string& option, const std::string& value, int lo, int hi) {
  char* end = nullptr;
  const long v = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || v < lo || v > hi)
    throw UsageError(option + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + value + "'");
  return static_cast<int>(v);
}

double parse_double(const std::string& option, const std::string& value, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi)
    throw UsageError(option + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + value + "'");
  return v;
}

std::string ArgList::value() {
  if (i_ + 1 >= static_cast<long>(args_.size()))
    throw UsageError(arg() + " needs a value (see softmarch " + command_ + " --help)");
  return args_[static_cast<std::size_t>(++i_)];
}

int ArgList::int_value(int lo, int hi) {
  const std::string option = arg();
  return parse_int(option, value(), lo, hi);
}

double ArgList::double_value(double lo, double hi) {
  const std::string option = arg();
  return parse_double(option, value(), lo, hi);
}

void ArgList::unknown() const {
  throw UsageError(command_ + ": unknown option '" + arg() + "' (see softmarch " + command_ + " --help)");
}

const DelaunayBackend& delaunay_backend(const std::string& impl) {
  conform::register_all_backends();
  const DelaunayBackend* backend = Registry::instance().find_delaunay(impl);
  if (!backend) {
    std::string names;
    for (const auto& b : Registry::instance().delaunay()) names += (names.empty() ? "" : ", ") + b->name();
    throw UsageError("--impl: unknown delaunay backend '" + impl + "' (have: " + names + ")");
  }
  if (const std::string why = backend->unavailable_reason(); !why.empty())
    throw UsageError("--impl " + impl + " cannot run here: " + why);
  return *backend;
}

int cmd_delaunay(const std::vector<std::string>& args) {
  std::string input, output, impl = "optimized";
  DelaunayOptions opts;
  bool check = false;
  ArgList a(args, "delaunay");
  while (a.next()) {
    if (a.is("--help") || a.is("-h")) {
      std::cout << kHelp;
      return 0;
    } else if (a.is("-o")) {
      output = a.value();
    } else if (a.is("--impl")) {
      impl = a.value();
    } else if (a.is("--threads")) {
      opts.threads = a.int_value(1, 1024);
    } else if (a.is("--check")) {
      check = true;
    } else if (!a.positional()) {
      a.unknown();
    } else if (input.empty()) {
      input = a.arg();
    } else {
      throw UsageError("delaunay: one input file expected, got '" + input + "' and '" + a.arg() + "'");
    }
  }
  if (input.empty()) throw UsageError("delaunay: POINTS.xyz is required (see softmarch delaunay --help)");
  if (output.empty()) throw UsageError("delaunay: -o OUT.ele is required");
  const DelaunayBackend* backend = &delaunay_backend(impl);
  const std::vector<Vec3d> points = io::read_xyz(input);
  DelaunayResult r;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    r = backend->triangulate(points, opts);
  } catch (const InputError& e) {
    throw InputError(input, 0, e.message());  // "point N: ..." names the point by input index
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.dimension < 3)
    throw InputError(input, 0, "the " + std::to_string(r.distinct_points) + " distinct points span only " +
                                   std::to_string(std::max(r.dimension, 0)) + " dimension(s): no tetrahedron exists");
  std::printf("delaunay (%s): %zu points, %zu distinct (%zu duplicates merged), %zu tets, %.3f s (%.0f points/s)\n",
              impl.c_str(), r.input_points, r.distinct_points, r.input_points - r.distinct_points, r.tets.size(), seconds,
              seconds > 0 ? static_cast<double>(r.input_points) / seconds : 0.0);
  const DelaunayStats& s = r.stats;
  if (s.orient_calls + s.insphere_calls > 0)
    std::printf("  predicates: orient3d %llu (%llu exact), insphere %llu (%llu exact, %llu ties broken by perturbation); walk %llu steps, cavities %llu tets\n",
                static_cast<unsigned long long>(s.orient_calls), static_cast<unsigned long long>(s.orient_exact),
                static_cast<unsigned long long>(s.insphere_calls), static_cast<unsigned long long>(s.insphere_exact),
                static_cast<unsigned long long>(s.insphere_ties), static_cast<unsigned long long>(s.walk_steps),
                static_cast<unsigned long long>(s.cavity_tets));
  if (s.parallel_points > 0)
    std::printf("  parallel insertion: %d threads inserted %llu points, %llu deferred to the sequential pass\n", s.threads,
                static_cast<unsigned long long>(s.parallel_points), static_cast<unsigned long long>(s.deferred_points));
  int rc = 0;
  if (check) {
    const cgal::DelaunayValidity v = cgal::check_delaunay(points, r);
    std::printf("  check (CGAL exact predicates): %s: %s\n", v.errors() == 0 ? "valid" : "INVALID", v.summary().c_str());
    if (v.errors() != 0) rc = 1;
  }
  io::write_ele(output, r.tets);
  std::printf("wrote %s\n", output.c_str());
  return rc;
}

}  // namespace softmarch::app
