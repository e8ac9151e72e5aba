// Loading conformance cases from JSON, strictly: unknown keys and bad values are errors that name
// the file and the JSON pointer.
#include <algorithm>
#include <filesystem>

#include "conformance/conformance.h"
#include "core/render.h"
#include "conformance/point_sets.h"
#include "conformance/truth.h"
#include "core/io/text_reader.h"
#include "core/json_util.h"
#include "core/scene_json.h"

namespace softmarch::conform {

PendingResult::PendingResult(const Case& c, const std::string& backend, const std::string& suite)
    : t0_(std::chrono::steady_clock::now()) {
  r.case_id = c.id;
  r.backend = backend;
  r.metric = to_string(c.metric);
  r.suite = suite;
  r.seed = c.seed;
}

Result PendingResult::done(Status st, std::string note) {
  r.status = st;
  r.note = std::move(note);
  if (r.seconds == 0) r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  return r;
}

const Tolerance* PendingResult::tolerance(const Case& c) const {
  auto it = c.tolerance.find(r.backend);
  if (it == c.tolerance.end()) it = c.tolerance.find("default");
  return it == c.tolerance.end() ? nullptr : &it->second;
}

const char* to_string(Metric m) {
  switch (m) {
    case Metric::MaxAbsError: return "max_abs_error";
    case Metric::SignDisagreements: return "sign_disagreements";
    case Metric::LipschitzRatio: return "lipschitz_ratio";
    case Metric::BoundExcess: return "bound_excess";
    case Metric::BoundsEscapes: return "bounds_escapes";
    case Metric::DelaunayInvalid: return "delaunay_invalid";
    case Metric::ScenarioError: return "scenario_error";
    case Metric::TetSetDifference: return "tet_set_difference";
    case Metric::ShuffleDifference: return "shuffle_difference";
    case Metric::ColorDifference: return "color_difference";
    case Metric::DepthDifference: return "depth_difference";
    case Metric::DepthBracket: return "depth_bracket";
    case Metric::NormalAngle: return "normal_angle";
  }
  return "?";
}

const char* to_string(Status s) {
  switch (s) {
    case Status::Pass: return "PASS";
    case Status::Fail: return "FAIL";
    case Status::Skip: return "SKIP";
  }
  return "?";
}

namespace {

using json::Object;

void read_tolerances(const Object& o, const std::string& src, Case& c) {
  if (!o.has("tolerance")) o.fail("tolerance", "required object {backend: {value, derivation}} is missing");
  const Object tol(o.raw("tolerance"), src, o.child("tolerance"));
  for (auto it = tol.self().begin(); it != tol.self().end(); ++it) {
    const Object t(it.value(), src, tol.child(it.key()));
    t.only({"value", "plus_surface_error", "surface_error_factor", "band", "pixel", "derivation"});
    Tolerance x;
    x.value = t.number("value");
    if (x.value < 0) t.fail("value", "a tolerance must be ≥ 0");
    x.plus_surface_error = t.boolean("plus_surface_error", false);
    x.band = t.non_negative("band", 0.0);
    x.pixel = t.non_negative("pixel", 0.0);
    x.surface_error_factor = t.positive("surface_error_factor", 1.0);
    x.derivation = t.string("derivation");
    if (x.derivation.empty()) t.fail("derivation", "state how the tolerance was derived");
    c.tolerance[it.key()] = x;
  }
  if (c.tolerance.empty()) o.fail("tolerance", "give at least one backend's tolerance (or \"default\")");
}

Case read_case(const nlohmann::json& j, const std::string& src, const std::string& ptr) {
  const Object o(j, src, ptr);
  o.only({"id", "capability", "description", "suites", "inputs", "metric", "against", "tolerance"});
  Case c;
  c.file = src;
  c.id = o.string("id");
  if (c.id.empty()) o.fail("id", "the id must not be empty");
  c.capability = o.string("capability");
  if (c.capability != "sdf" && c.capability != "delaunay" && c.capability != "simulate" && c.capability != "render")
    o.fail("capability", "unknown capability \"" + c.capability + "\" (this build runs: sdf, delaunay, simulate, render)");
  const bool dt = c.capability == "delaunay";
  c.description = o.string("description", "");
  if (o.has("suites")) {
    const auto& s = o.raw("suites");
    if (!s.is_array() || s.empty()) o.fail("suites", "expected a non-empty array of \"quick\" / \"full\"");
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (!s[i].is_string() || (s[i] != "quick" && s[i] != "full"))
        throw InputError(src, 0, o.child("suites") + "/" + std::to_string(i), "expected \"quick\" or \"full\"");
      c.suites.push_back(s[i].get<std::string>());
    }
  } else {
    c.suites = {"quick", "full"};
  }
  if (c.capability == "render") {
    const std::string metric = o.string("metric");
    if (metric == "color_difference") c.metric = Metric::ColorDifference;
    else if (metric == "depth_difference") c.metric = Metric::DepthDifference;
    else if (metric == "depth_bracket") c.metric = Metric::DepthBracket;
    else if (metric == "normal_angle") c.metric = Metric::NormalAngle;
    else o.fail("metric", "unknown render metric \"" + metric + "\" (expected color_difference, depth_difference, depth_bracket or normal_angle)");
    c.against = o.string("against", "reference");
    if (c.against != "reference" && c.against != "embree" && c.against != "golden")
      o.fail("against", "expected \"reference\", \"embree\" or \"golden\"");
    if (!o.has("inputs")) o.fail("inputs", "required object is missing");
    const Object in(o.raw("inputs"), src, o.child("inputs"));
    in.only({"scene", "spheres", "seed", "width", "height", "golden", "skip", "exclude_creases"});
    if (in.has("skip")) {
      const Object sk(in.raw("skip"), src, in.child("skip"));
      for (auto it = sk.self().begin(); it != sk.self().end(); ++it) c.skip[it.key()] = sk.string(it.key());
    }
    if (in.has("scene") == in.has("spheres")) in.fail_here("give exactly one of \"scene\" (an object or a file) or \"spheres\"");
    if (in.has("spheres")) {
      const int n = in.integer("spheres", 10, 1, 1000000);
      c.seed = static_cast<std::uint64_t>(in.integer("seed", 1, 0, 2147483647));
      c.scene = std::make_shared<Scene>(random_spheres_scene(n, c.seed, in.integer("width", 160, 1, 4096),
                                                             in.integer("height", 90, 1, 4096)));
    } else {
      const auto& sj = in.raw("scene");
      if (sj.is_string()) {
        const std::string path = (std::filesystem::path(src).parent_path() / sj.get<std::string>()).string();
        c.scene = std::make_shared<Scene>(load_scene(path));
      } else {
        c.scene = std::make_shared<Scene>(parse_scene(sj.dump(), src + " " + in.child("scene")));
      }
      if (in.has("width") || in.has("height")) in.fail_here("width and height go in the scene's camera");
    }
    c.golden = in.string("golden", "");
    c.exclude_creases = in.boolean("exclude_creases", false);
    if ((c.against == "golden") != !c.golden.empty()) in.fail("golden", "a golden name is given exactly when \"against\" is \"golden\"");
    if (c.metric == Metric::DepthBracket && c.against != "embree") o.fail("against", "depth_bracket is measured against \"embree\"");
    if (c.metric == Metric::NormalAngle && c.against == "golden") o.fail("against", "the goldens hold no normals");
    read_tolerances(o, src, c);
    return c;
  }
  if (c.capability == "simulate") {
    if (o.string("metric") != "scenario_error") o.fail("metric", "a simulate case's metric is \"scenario_error\"");
    c.metric = Metric::ScenarioError;
    if (!o.has("inputs")) o.fail("inputs", "required object is missing");
    const Object in(o.raw("inputs"), src, o.child("inputs"));
    in.only({"scenario"});
    c.scenario = in.string("scenario");
    const auto& all = simulate_scenarios();
    if (std::find(all.begin(), all.end(), c.scenario) == all.end()) {
      std::string names;
      for (const auto& n : all) names += (names.empty() ? "" : ", ") + n;
      in.fail("scenario", "unknown scenario \"" + c.scenario + "\" (expected one of: " + names + ")");
    }
    read_tolerances(o, src, c);
    return c;
  }
  const std::string metric = o.string("metric");
  if (metric == "max_abs_error") c.metric = Metric::MaxAbsError;
  else if (metric == "sign_disagreements") c.metric = Metric::SignDisagreements;
  else if (metric == "lipschitz_ratio") c.metric = Metric::LipschitzRatio;
  else if (metric == "bound_excess") c.metric = Metric::BoundExcess;
  else if (metric == "bounds_escapes") c.metric = Metric::BoundsEscapes;
  else if (metric == "delaunay_invalid") c.metric = Metric::DelaunayInvalid;
  else if (metric == "tet_set_difference") c.metric = Metric::TetSetDifference;
  else if (metric == "shuffle_difference") c.metric = Metric::ShuffleDifference;
  else
    o.fail("metric", "unknown metric \"" + metric +
                         "\" (expected max_abs_error, sign_disagreements, lipschitz_ratio, bound_excess, bounds_escapes, "
                         "delaunay_invalid, tet_set_difference or shuffle_difference)");
  const bool dt_metric = c.metric == Metric::DelaunayInvalid || c.metric == Metric::TetSetDifference ||
                         c.metric == Metric::ShuffleDifference;
  if (dt != dt_metric) o.fail("metric", "metric \"" + metric + "\" does not apply to capability \"" + c.capability + "\"");
  c.against = o.string("against", dt ? "reference" : "closed_form");
  if (dt ? (c.against != "reference" && c.against != "cgal") : (c.against != "closed_form" && c.against != "cgal"))
    o.fail("against", dt ? "expected \"reference\" or \"cgal\"" : "expected \"closed_form\" or \"cgal\"");
  if (!o.has("inputs")) o.fail("inputs", "required object is missing");
  const Object in(o.raw("inputs"), src, o.child("inputs"));
  if (dt) {
    in.only({"points", "n", "seed"});
    c.point_kind = in.string("points");
    const auto& kinds = point_set_kinds();
    if (std::find(kinds.begin(), kinds.end(), c.point_kind) == kinds.end()) {
      std::string all;
      for (const auto& k : kinds) all += (all.empty() ? "" : ", ") + k;
      in.fail("points", "unknown point set \"" + c.point_kind + "\" (expected one of: " + all + ")");
    }
    if (!in.has("n")) in.fail("n", "required object {quick, full} is missing");
    const Object s(in.raw("n"), src, in.child("n"));
    s.only({"quick", "full"});
    c.samples["quick"] = static_cast<std::size_t>(s.integer("quick", 1000, 1, 10000000));
    c.samples["full"] = static_cast<std::size_t>(s.integer("full", static_cast<int>(c.samples["quick"]), 1, 10000000));
    c.seed = static_cast<std::uint64_t>(in.integer("seed", 1, 0, 2147483647));
    read_tolerances(o, src, c);
    return c;
  }
  in.only({"sdf", "samples", "seed", "region"});
  if (!in.has("sdf")) in.fail("sdf", "required SDF node is missing");
  c.sdf = sdf_from_json(in.raw("sdf"), src, in.child("sdf"));
  if (in.has("samples")) {
    const Object s(in.raw("samples"), src, in.child("samples"));
    s.only({"quick", "full"});
    c.samples["quick"] = static_cast<std::size_t>(s.integer("quick", 20000, 1, 100000000));
    c.samples["full"] = static_cast<std::size_t>(s.integer("full", static_cast<int>(c.samples["quick"]) * 10, 1, 100000000));
  } else {
    c.samples = {{"quick", 20000}, {"full", 200000}};
  }
  c.seed = static_cast<std::uint64_t>(in.integer("seed", 1, 0, 2147483647));
  if (in.has("region")) {
    const Object r(in.raw("region"), src, in.child("region"));
    r.only({"min", "max"});
    Aabb box{r.vec3("min"), r.vec3("max")};
    if ((box.lo.array() >= box.hi.array()).any()) r.fail("max", "every max must exceed its min");
    c.region = box;
  }
  if ((c.metric == Metric::MaxAbsError && c.against == "closed_form") && !has_closed_form(c.sdf))
    o.fail("against", "this tree has no closed-form distance (only primitives, with round, onion and transforms)");

  read_tolerances(o, src, c);
  return c;
}

}  // namespace

std::vector<Case> parse_cases(const std::string& text, const std::string& source) {
  const nlohmann::json j = json::parse(text, source);
  std::vector<Case> out;
  if (j.is_object() && j.contains("cases")) {
    const Object o(j, source, "");
    o.only({"cases"});
    const auto& arr = o.raw("cases");
    if (!arr.is_array()) o.fail("cases", "expected an array of cases");
    for (std::size_t i = 0; i < arr.size(); ++i) out.push_back(read_case(arr[i], source, "/cases/" + std::to_string(i)));
  } else {
    out.push_back(read_case(j, source, ""));
  }
  return out;
}

std::vector<Case> load_cases(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError(dir, 0, "the case folder does not exist");
  if (!fs::is_directory(dir, ec)) throw InputError(dir, 0, "is not a folder of case files");
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<Case> cases;
  for (const std::string& f : files) {
    auto cs = parse_cases(io::read_file(f), f);
    for (auto& c : cs) {
      for (const Case& prev : cases)
        if (prev.id == c.id) throw InputError(f, 0, "/id", "duplicate case id \"" + c.id + "\" (also in " + prev.file + ")");
      cases.push_back(std::move(c));
    }
  }
  if (cases.empty()) throw InputError(dir, 0, "no case files (*.json) found");
  return cases;
}

}  // namespace softmarch::conform
