// softmarch/conformance/conformance.h — conformance cases, the runner, and its results.
//
// A case (a JSON file under fixtures/conformance/, format in docs/conformance.md) names a
// capability, its inputs, a metric, and for each backend a tolerance with a one-line derivation.
// The runner executes every selected case on every registered backend of its capability, times
// it, compares the metric with the tolerance, and records PASS, FAIL or SKIP (with the reason).
#pragma once

#include <array>
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/delaunay.h"
#include "core/scene.h"
#include "core/sdf_node.h"

namespace softmarch::conform {

enum class Metric {
  MaxAbsError,       // max |f_backend − f_truth|; truth "closed_form" or "cgal" (mesh distance)
  SignDisagreements, // points off the band |f| ≤ band whose sign differs from CGAL's side test
  LipschitzRatio,    // max |f(a) − f(b)| / (L |a − b|) over random pairs, L the declared bound
  BoundExcess,       // max (|f(q)| / L − dist(q, zero set)): > 0 means the bound is violated
  BoundsEscapes,     // zero-set samples outside the declared box + points outside it with f ≤ 0
  // delaunay:
  DelaunayInvalid,   // failed checks of oracles/cgal check_delaunay (orientation, empty spheres, ...)
  TetSetDifference,  // |A △ B| of the canonical tet sets, against "reference" or "cgal"
  ShuffleDifference, // |A △ B| between the input and a shuffled copy (indices mapped back)
  // simulate:
  ScenarioError,     // the scenario's own error measure (conformance/simulate_runner.cpp)
  // render (conformance/render_runner.cpp):
  ColorDifference,   // fraction of compared pixels with a channel differing by more than `pixel`
  DepthDifference,   // fraction of compared pixels with hit/miss disagreement or |Δt| > `pixel`
  DepthBracket,      // pixels whose t is outside [t_Embree(r + ε) − pixel, t_Embree(r) + pixel]
  NormalAngle,       // fraction of compared pixels whose normals differ by more than `pixel` radians
};
const char* to_string(Metric m);

struct Tolerance {
  double value = 0;              // the metric must be ≤ value (LipschitzRatio: ≤ 1 + value)
  bool plus_surface_error = false;  // add the backend's stated surface_error (tessellations)
  double surface_error_factor = 1;  // ... times this (2 for signed comparisons, see docs)
  double band = 0;               // SignDisagreements: also exclude |f| ≤ band + surface_error
  double pixel = 0;              // render: the per-pixel tolerance (colour channel or metres)
  std::string derivation;
};

struct Case {
  std::string id, capability, description, file;
  std::vector<std::string> suites;   // "quick", "full"
  SdfNode sdf;
  Metric metric = Metric::MaxAbsError;
  std::string against = "closed_form";  // MaxAbsError: "closed_form" or "cgal"; TetSetDifference:
                                        // "reference" or "cgal"
  std::string point_kind;               // delaunay: conformance/point_sets.h; samples = its n
  std::string scenario;                 // simulate: conformance/simulate_runner.cpp
  std::shared_ptr<const Scene> scene;   // render: the scene (inline, a file, or random spheres)
  std::string golden;                   // render: the golden image's name under fixtures/golden
  bool exclude_creases = false;         // render: depth and colour compared away from creases too
  std::map<std::string, std::string> skip;  // render: backends not run on this case, and why
  std::map<std::string, std::size_t> samples;  // per suite
  std::uint64_t seed = 1;
  std::optional<Aabb> region;  // where to sample; default: the bounds grown by half their size
  std::map<std::string, Tolerance> tolerance;  // by backend name, or "default"
};

// Loads every *.json under `dir` (recursively, sorted by path). A file holds one case object or
// {"cases": [ ... ]}. Throws InputError (file and JSON pointer) on any bad case.
std::vector<Case> load_cases(const std::string& dir);
std::vector<Case> parse_cases(const std::string& json_text, const std::string& source);

enum class Status { Pass, Fail, Skip };
const char* to_string(Status s);

struct Result {
  std::string case_id, backend, metric, suite;
  Status status = Status::Skip;
  double value = 0, tolerance = 0;
  std::string tolerance_derivation, note;
  double seconds = 0;
  std::size_t samples = 0;
  std::uint64_t seed = 0;
};

// A result being filled in for one case on one backend (what every runner starts with):
// done() sets the status and note and, unless the runner measured its own time, the time since
// construction; tolerance() is the backend's, or the case's "default", or null.
class PendingResult {
 public:
  PendingResult(const Case& c, const std::string& backend, const std::string& suite);
  Result r;
  Result done(Status st, std::string note);
  const Tolerance* tolerance(const Case& c) const;

 private:
  std::chrono::steady_clock::time_point t0_;
};

struct RunOptions {
  std::string suite = "quick";
  std::optional<std::regex> only;    // case ids to run (std::regex_search)
  std::string only_text;
  std::vector<std::string> impls;    // empty: every registered backend
  bool progress = false;             // print a line per case to stderr
  std::string artifacts_dir;         // render: where a failing comparison writes its images ("" none)
};

struct RunSummary {
  std::vector<Result> results;
  std::size_t pass = 0, fail = 0, skip = 0;
  double seconds = 0;
};

// Registers every backend this build has (reference, optimized, cuda when a GPU is there,
// and the oracles).
void register_all_backends();

RunSummary run(const std::vector<Case>& cases, const RunOptions& opts);

// What one case prepares once and shares between its backends: the samples, the generator's
// state after sampling, and the truth (closed-form values, or the CGAL mesh's signed distances
// and sides). Built by the first run_case that is given it.
class CaseContext {
 public:
  CaseContext();
  ~CaseContext();
  CaseContext(const CaseContext&) = delete;
  CaseContext& operator=(const CaseContext&) = delete;
  struct Impl;
  std::unique_ptr<Impl> impl;
};

// One case on one backend (the unit the tests use). `shared`, when given, must belong to this
// case and suite; results are the same with or without it.
Result run_case(const Case& c, const SdfBackend& backend, const std::string& suite, CaseContext* shared = nullptr);

// One delaunay case on one backend. `shared` holds the point set and the results other backends
// are compared with, computed once per case.
struct DelaunayContext {
  bool ready = false;
  std::vector<Vec3d> points;
  std::map<std::string, std::vector<std::array<int, 4>>> canonical;  // by backend name
};
Result run_delaunay_case(const Case& c, const DelaunayBackend& backend, const std::string& suite,
                         DelaunayContext* shared = nullptr);

// One simulate case on one backend: the scenario built, stepped, and its error measured.
Result run_simulate_case(const Case& c, const SimulateBackend& backend, const std::string& suite);
// The scenarios a simulate case may name.
const std::vector<std::string>& simulate_scenarios();
// The world of scenario bunny_on_slab, with the bunny (a TetGen path) and its drop given: a 1.2 ×
// 0.2 × 1.2 m slab of 0.1 m cells lying on the ground (body 0, top at y = 0.2, friction 0.5/0.3),
// the bunny above the slab's centre with its lowest point `gap` above the slab's top (body 1);
// edges 1e-6 m/N, volume compliance 0, damping 2/s, physics.body_contacts on. The tests' too.
SoftBodyWorld bunny_on_slab_world(const std::string& bunny, double gap);
// The same with the bunny 1 mm above the slab, no ground, and the slab pinned whole and lifted at
// 0.5 m/s (a PinMotion): the moving-pin contact tests (XpbdBodies.MovingSlabCarriesTheBunny).
SoftBodyWorld lifted_slab_world(const std::string& bunny);
// The head-on collision (simulate.head_on_collision and XpbdBodies.HeadOnCollisionConservesMomentum):
// two copies of the tet mesh `bunny` (edges 1e-6 m/N, volumes 0) at x = ∓0.7 m (the second 2 cm
// off in z), thrown at each other at ±1 m/s along x and ±0.5 m/s along y, zero gravity, body
// contacts on; friction μ_s 0.5, μ_d 0.3 when `friction`, else none.
SoftBodyWorld head_on_collision_world(const std::string& bunny, bool friction);
// The benchmark's landscape (bench/bench_xpbd.cpp) for n bunnies: an SDF union of the plane y = 0
// and one hill per 2 x 2 bunnies (a sphere of radius 1.5 m sunk to a 0.2 m high dome, centred
// between four bunnies).
SdfNode landscape(int n);
// n copies of the tet mesh `bunny` on a 1.2 m grid, lowest point 0.3 m up, over landscape(n):
// edges 1e-6 m/N, volumes 0, friction 0.5 / 0.3; `substeps` x `iterations`, body contacts as given.
SoftBodyWorld bunnies_on_landscape(const std::string& bunny, int n, int substeps, int iterations, bool body_contacts);
// A 0.1 m block (one cube of core/mesh.h's grid_tet_mesh: 8 particles, 6 tets, compliance 0,
// μ_s 0.5, μ_d 0.3) resting on the ground y = 0, with gravity tilted by θ = atan(tan_theta) about
// z (so it pulls along +x), 10 substeps × `iterations` (the scenarios block_friction_iterations and
// block_static_friction, and the friction tests).
SoftBodyWorld block_on_incline_world(double tan_theta, int iterations);
// Attachments: body 0, one tet (corners at 0 and 0.1 m along each axis, density 1000 kg/m³) pinned
// whole; body 1 the same tet at the same place, each corner attached to body 0's (weight 1 at its
// corner) with compliance `alpha` (m/N). Each corner has the mass m = ρ V / 4
// (attached_tet_corner_mass), so all four sag alike and body 1's edges and volume stay at rest: at
// rest each attachment carries m g alone (tests/reference/xpbd_test.cpp, AttachedTetHangsByAlphaMG).
SoftBodyWorld attached_tet_world(double alpha);
double attached_tet_corner_mass();
// A chain of attachments: attached_tet_world's two tets and a third at the same place, each corner
// attached to body 1's with the same compliance, its density `ratio` times theirs. At rest body 1's
// attachments carry (1 + ratio) m g each and body 2's ratio m g: body 1 sags α (1 + ratio) m g
// below body 0, body 2 α ratio m g below body 1 (tests/reference/xpbd_direct_test.cpp,
// HeavyTetHungFromALightOneHangsByAlphaMG).
SoftBodyWorld attached_chain_world(double alpha, double ratio);
// Its corners' offsets in state s: [4 b + k] is corner k of body b + 1 less the same corner of body
// b (b = 0, 1), to be compared with (0, −sag_b, 0).
std::array<Vec3d, 8> attached_chain_offsets(const SimState& s);

// One render case on every selected render backend (the truth is rendered once per case).
std::vector<Result> run_render_case(const Case& c, const std::vector<const RenderBackend*>& backends,
                                    const std::string& suite, const std::string& artifacts_dir);
// Rewrites the golden images (PNG, PFM and a JSON note of what they depend on) of the given
// render cases from the osmesa backend, into `golden_dir`. Returns the names written.
std::vector<std::string> update_goldens(const std::vector<Case>& cases, const std::string& golden_dir);
// fixtures/golden of the source tree.
std::string default_golden_dir();

// results.json: {"softmarch": version, "suite", "machine", "backends": [...], "results": [...]}.
std::string results_json(const RunSummary& s, const RunOptions& opts);
// The table printed by `softmarch conform`.
std::string results_table(const RunSummary& s);
// Writes DIR/results.json and DIR/index.html (a plain table); creates DIR.
void write_report(const std::string& dir, const RunSummary& s, const RunOptions& opts);

}  // namespace softmarch::conform
