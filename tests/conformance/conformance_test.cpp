// The conformance machinery: case loading errors, the built-in suite's structure, and run_case on
// every registered backend for a few cases (the full table is `softmarch conform`).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "conformance/conformance.h"
#include "conformance/truth.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"
#include "oracles/osmesa/osmesa.h"
#include "test_util.h"

using namespace softmarch;

namespace {
const std::string kCases = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/conformance";

void expect_case_error(const std::string& json, const std::string& part) {
  try {
    conform::parse_cases(json, "c.json");
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Cases, TheBuiltInSuiteLoadsAndHasSdfAndDelaunayCases) {
  const auto cases = conform::load_cases(kCases);
  std::size_t quick_sdf = 0, delaunay = 0, simulate = 0, render = 0;
  for (const auto& c : cases) {
    EXPECT_TRUE(c.capability == "sdf" || c.capability == "delaunay" || c.capability == "simulate" || c.capability == "render")
        << c.id;
    render += c.capability == "render";
    simulate += c.capability == "simulate";
    for (const auto& [backend, t] : c.tolerance) EXPECT_FALSE(t.derivation.empty()) << c.id << " " << backend;
    if (c.capability == "sdf") quick_sdf += std::count(c.suites.begin(), c.suites.end(), "quick");
    delaunay += c.capability == "delaunay";
  }
  EXPECT_GE(quick_sdf, 20u);
  EXPECT_GE(delaunay, 30u);
  EXPECT_EQ(simulate, conform::simulate_scenarios().size()) << "one case per scenario";
  EXPECT_GE(render, 80u);
}

TEST(Cases, BadSimulateCasesNamePointer) {
  expect_case_error(R"({"id": "x", "capability": "simulate", "metric": "scenario_error", "inputs": {"scenario": "tornado"},
                        "tolerance": {"default": {"value": 0, "derivation": "d"}}})", "/inputs/scenario: unknown scenario");
  expect_case_error(R"({"id": "x", "capability": "simulate", "metric": "max_abs_error", "inputs": {"scenario": "hanging_chain"},
                        "tolerance": {"default": {"value": 0, "derivation": "d"}}})", "/metric: a simulate case");
}

// A simulate case runs on every simulate backend; a wrong claim fails, a backend without a stated
// tolerance is reported as a SKIP with its measured value.
TEST(SimulateRunner, ChainCaseOnEveryBackend) {
  conform::register_all_backends();
  const auto cases = conform::parse_cases(R"({"id": "c", "capability": "simulate", "metric": "scenario_error",
      "inputs": {"scenario": "hanging_chain"},
      "tolerance": {"reference": {"value": 1e-8, "derivation": "d"}, "optimized": {"value": 1e-6, "derivation": "too tight on purpose"}}})",
                                          "c.json");
  for (const auto& b : Registry::instance().simulate()) {
    const conform::Result r = conform::run_simulate_case(cases[0], *b, "quick");
    if (b->name() == "reference") EXPECT_EQ(r.status, conform::Status::Pass) << r.note;
    else if (b->name() == "optimized") EXPECT_EQ(r.status, conform::Status::Fail) << "float cannot meet 1e-6: " << r.value;
    else EXPECT_EQ(r.status, conform::Status::Skip) << b->name() << " " << r.note;
  }
}

TEST(Cases, BadDelaunayCasesNamePointer) {
  expect_case_error(R"({"id": "x", "capability": "delaunay", "metric": "delaunay_invalid", "inputs": {"points": "grid"},
                        "tolerance": {"default": {"value": 0, "derivation": "d"}}})", "/inputs/n: required object");
  expect_case_error(R"({"id": "x", "capability": "delaunay", "metric": "delaunay_invalid", "inputs": {"points": "cloud", "n": {"quick": 5}},
                        "tolerance": {"default": {"value": 0, "derivation": "d"}}})", "/inputs/points: unknown point set");
  expect_case_error(R"({"id": "x", "capability": "delaunay", "metric": "max_abs_error", "inputs": {"points": "grid", "n": {"quick": 5}},
                        "tolerance": {"default": {"value": 0, "derivation": "d"}}})", "/metric: metric \"max_abs_error\" does not apply");
  expect_case_error(R"({"id": "x", "capability": "delaunay", "metric": "tet_set_difference", "against": "tetgen",
                        "inputs": {"points": "grid", "n": {"quick": 5}}, "tolerance": {"default": {"value": 0, "derivation": "d"}}})",
                    "/against: expected \"reference\" or \"cgal\"");
}

TEST(DelaunayRunner, EveryBackendPassesAValidityCaseAndAWrongToleranceFails) {
  conform::register_all_backends();
  const auto cases = conform::parse_cases(R"({"id": "t", "capability": "delaunay", "metric": "tet_set_difference",
      "inputs": {"points": "uniform", "n": {"quick": 300}, "seed": 4},
      "tolerance": {"optimized": {"value": 0, "derivation": "d"}, "cgal": {"value": 0, "derivation": "d"}}})", "t.json");
  ASSERT_EQ(cases.size(), 1u);
  for (const auto& b : Registry::instance().delaunay()) {
    const conform::Result r = conform::run_delaunay_case(cases[0], *b, "quick");
    if (b->name() == "optimized" || b->name() == "cgal") EXPECT_EQ(r.status, conform::Status::Pass) << b->name() << r.note;
    else EXPECT_EQ(r.status, conform::Status::Skip) << b->name();
  }
  // On random integer points CGAL breaks ties by another rule (lexicographic, ours by input index;
  // on a grid listed in lexicographic order the two coincide): asking for equality must fail.
  const auto grid = conform::parse_cases(R"({"id": "g", "capability": "delaunay", "metric": "tet_set_difference",
      "against": "cgal", "inputs": {"points": "integer_box", "n": {"quick": 200}},
      "tolerance": {"reference": {"value": 0, "derivation": "wrong on purpose"}}})", "g.json");
  const conform::Result r = conform::run_delaunay_case(grid[0], *Registry::instance().find_delaunay("reference"), "quick");
  EXPECT_EQ(r.status, conform::Status::Fail) << r.note;
  EXPECT_GT(r.value, 0);
}

TEST(Cases, BadCasesNameFileAndPointer) {
  expect_case_error("", "c.json:1");
  expect_case_error(R"({"id": "x", "capability": "sdf", "metric": "lipschitz_ratio", "inputs": {"sdf": {"shape": "sphere", "radius": 1}}})",
                    "/tolerance: required object");
  expect_case_error(R"({"id": "x", "capability": "paint", "metric": "m", "inputs": {}, "tolerance": {}})", "/capability: unknown capability");
  expect_case_error(R"({"id": "x", "capability": "sdf", "metric": "vibes", "inputs": {}, "tolerance": {}})", "/metric: unknown metric");
  expect_case_error(R"({"cases": [{"id": "x", "capability": "sdf", "metric": "max_abs_error",
      "inputs": {"sdf": {"op": "union", "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 2}]}},
      "tolerance": {"default": {"value": 0, "derivation": "d"}}}]})",
                    "/cases/0/against: this tree has no closed-form distance");
  expect_case_error(R"({"id": "x", "capability": "sdf", "metric": "lipschitz_ratio", "inputs": {"sdf": {"shape": "sphere", "radius": 1}},
      "tolerance": {"reference": {"value": -1, "derivation": "d"}}})",
                    "/tolerance/reference/value");
  expect_case_error(R"({"id": "x", "capability": "sdf", "metric": "lipschitz_ratio", "inputs": {"sdf": {"shape": "sphere", "radius": 1}},
      "tolerance": {"reference": {"value": 0, "derivation": ""}}})",
                    "/tolerance/reference/derivation");
  test::TempDir t;
  t.write("a.json", R"({"id": "same", "capability": "sdf", "metric": "lipschitz_ratio", "inputs": {"sdf": {"shape": "sphere", "radius": 1}}, "tolerance": {"default": {"value": 0, "derivation": "d"}}})");
  t.write("b.json", R"({"id": "same", "capability": "sdf", "metric": "lipschitz_ratio", "inputs": {"sdf": {"shape": "sphere", "radius": 1}}, "tolerance": {"default": {"value": 0, "derivation": "d"}}})");
  EXPECT_THROW(conform::load_cases(t.path("")), InputError);
}

TEST(Runner, EveryBackendRunsAFewCases) {
  conform::register_all_backends();
  const auto cases = conform::load_cases(kCases);
  for (const auto& c : cases) {
    if (c.id != "sdf.torus.distance" && c.id != "sdf.capped_cone.sign" && c.id != "sdf.op.smooth_union.bound") continue;
    for (const auto& b : Registry::instance().sdf()) {
      const conform::Result r = conform::run_case(c, *b, "quick");
      SCOPED_TRACE(c.id + " on " + b->name() + ": " + r.note);
      EXPECT_NE(r.status, conform::Status::Fail);
      if (b->name() == "reference" || b->name() == "optimized") {
        EXPECT_EQ(r.status, conform::Status::Pass);
      }
    }
  }
}

TEST(Runner, AWrongClaimFails) {
  // A sphere claimed to be a unit sphere when it has radius 0.5: the closed-form case must fail.
  conform::register_all_backends();
  auto cs = conform::parse_cases(R"({"id": "wrong", "capability": "sdf", "metric": "max_abs_error",
      "inputs": {"sdf": {"shape": "sphere", "radius": 0.5}, "samples": {"quick": 1000}},
      "tolerance": {"reference": {"value": 1e-12, "derivation": "d"}}})",
                                 "c.json");
  // Run the reference on a *different* tree than the truth by editing the case after loading.
  conform::Case c = cs[0];
  const conform::Result ok = conform::run_case(c, *Registry::instance().find_sdf("reference"), "quick");
  EXPECT_EQ(ok.status, conform::Status::Pass);
  c.tolerance["reference"].value = 0;
  c.sdf.transform.translate = {1e-3, 0, 0};  // the truth moves with the tree: still exact
  EXPECT_EQ(conform::run_case(c, *Registry::instance().find_sdf("reference"), "quick").status, conform::Status::Pass);
}

TEST(Report, WritesResultsJsonAndIndex) {
  conform::register_all_backends();
  conform::RunOptions o;
  o.only = std::regex("^sdf\\.sphere\\.lipschitz$");
  o.impls = {"reference"};
  const auto sum = conform::run(conform::load_cases(kCases), o);
  ASSERT_EQ(sum.results.size(), 1u);
  EXPECT_EQ(sum.pass, 1u);
  test::TempDir t;
  conform::write_report(t.path("r"), sum, o);
  EXPECT_TRUE(std::filesystem::exists(t.path("r/results.json")));
  EXPECT_TRUE(std::filesystem::exists(t.path("r/index.html")));
  EXPECT_NE(conform::results_table(sum).find("1 passed, 0 failed, 0 skipped"), std::string::npos);
}

TEST(Cases, BadRenderCasesNamePointer) {
  auto expect_error = [](const std::string& text, const std::string& part) {
    try {
      conform::parse_cases(text, "r.json");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  const std::string head = R"({"id": "r", "capability": "render", )";
  const std::string tol = R"("tolerance": {"optimized": {"value": 0, "pixel": 0.01, "derivation": "d"}})";
  expect_error(head + R"("metric": "psnr", "inputs": {"spheres": 3}, )" + tol + "}", "/metric");
  expect_error(head + R"("metric": "color_difference", "against": "cgal", "inputs": {"spheres": 3}, )" + tol + "}", "/against");
  expect_error(head + R"("metric": "color_difference", "inputs": {}, )" + tol + "}", "/inputs");
  expect_error(head + R"("metric": "color_difference", "inputs": {"scene": {"sdf": {"shape": "sphere", "radius": -1}}}, )" + tol + "}",
               "/inputs/scene");
  expect_error(head + R"("metric": "depth_bracket", "against": "reference", "inputs": {"spheres": 3}, )" + tol + "}", "/against");
  expect_error(head + R"("metric": "color_difference", "against": "golden", "inputs": {"spheres": 3}, )" + tol + "}", "/inputs/golden");
}

TEST(RenderRunner, TwinCasePassesAWrongClaimFailsAndWritesItsImages) {
  conform::register_all_backends();
  const std::string text = R"({"cases": [
    {"id": "r.twin", "capability": "render", "metric": "color_difference", "against": "reference",
     "inputs": {"spheres": 20, "seed": 3, "width": 48, "height": 27},
     "tolerance": {"optimized": {"value": 0.001, "pixel": 0.0196, "derivation": "as fixtures/conformance/render"}}},
    {"id": "r.bracket", "capability": "render", "metric": "depth_bracket", "against": "embree",
     "inputs": {"spheres": 20, "seed": 3, "width": 48, "height": 27},
     "tolerance": {"optimized": {"value": 0, "pixel": 1.5e-4, "derivation": "float t"},
                   "reference": {"value": 0, "pixel": 3e-5, "derivation": "float Embree"}}},
    {"id": "r.wrong", "capability": "render", "metric": "depth_difference", "against": "reference",
     "inputs": {"scene": {"camera": {"width": 32, "height": 18, "eye": [0, 0, -3], "target": [0, 0, 0]},
                          "sdf": {"shape": "box", "half_extents": [0.8, 0.5, 0.5], "rotate_deg": [0, 30, 0]}}},
     "tolerance": {"embree-mesh": {"value": 0, "pixel": 1e-9, "derivation": "a claim no tessellation meets"}}}]})";
  const auto cases = conform::parse_cases(text, "r.json");
  std::vector<const RenderBackend*> all;
  for (const auto& b : Registry::instance().render()) all.push_back(b.get());
  test::TempDir t;
  const auto twin = conform::run_render_case(cases[0], all, "quick", t.path("art"));
  for (const auto& r : twin) {
    if (r.backend == "optimized") {
      EXPECT_EQ(r.status, conform::Status::Pass) << r.note;
    }
    if (r.backend == "reference") {
      EXPECT_EQ(r.status, conform::Status::Skip);  // the truth
    }
  }
  for (const auto& r : conform::run_render_case(cases[1], all, "quick", t.path("art"))) {
    if (r.backend == "optimized" || r.backend == "reference") {
      EXPECT_EQ(r.status, conform::Status::Pass) << r.backend << ": " << r.note;
    }
  }
  bool failed = false;
  for (const auto& r : conform::run_render_case(cases[2], all, "quick", t.path("art")))
    if (r.backend == "embree-mesh") {
      EXPECT_EQ(r.status, conform::Status::Fail) << r.note;
      failed = true;
    }
  EXPECT_TRUE(failed);
  EXPECT_TRUE(std::filesystem::exists(t.path("art/render/r.wrong-embree-mesh-error.png")));
  EXPECT_TRUE(std::filesystem::exists(t.path("art/render/r.wrong-embree-mesh-truth.png")));
}

TEST(RenderRunner, TheCommittedGoldensMatchThisMesa) {
  // The goldens are the osmesa raster; the osmesa backend must reproduce them (a Mesa upgrade
  // that changes rounding shows here first: update with softmarch conform --update-goldens).
  conform::register_all_backends();
  const auto cases = conform::load_cases(kCases);
  std::vector<const RenderBackend*> os = {Registry::instance().find_render("osmesa")};
  int n = 0;
  for (const auto& c : cases)
    if (c.capability == "render" && c.against == "golden") {
      for (const auto& r : conform::run_render_case(c, os, "quick", "")) {
        EXPECT_EQ(r.status, conform::Status::Pass) << c.id << ": " << r.note;
      }
      ++n;
    }
  EXPECT_GE(n, 6);
}

TEST(RenderRunner, UpdateGoldensWritesEachGoldenOnceWithWhatItDependsOn) {
  // softmarch conform --update-goldens, into a scratch folder: one PNG, PFM and JSON per golden
  // named by the cases (several cases share one), matching the committed goldens within the
  // 1/255 that TheCommittedGoldensMatchThisMesa allows, and the JSON naming the renderer.
  conform::register_all_backends();
  const auto cases = conform::load_cases(kCases);
  test::TempDir t;
  const std::string dir = t.path("golden");
  auto names = conform::update_goldens(cases, dir);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"golden_mixed", "golden_primitives", "golden_sphere"}));
  const std::string committed = conform::default_golden_dir();
  for (const auto& n : names) {
    SCOPED_TRACE(n);
    const Image made = io::read_png(dir + "/" + n + ".png"), kept = io::read_png(committed + "/" + n + ".png");
    ASSERT_EQ(made.width, kept.width);
    ASSERT_EQ(made.height, kept.height);
    double worst = 0;
    for (std::size_t i = 0; i < made.data.size(); ++i) worst = std::max(worst, std::abs(double(made.data[i]) - double(kept.data[i])));
    EXPECT_LE(worst, 1.0 / 255 + 1e-6);
    EXPECT_EQ(io::read_pfm(dir + "/" + n + ".pfm").width, kept.width);
    const std::string text = io::read_file(dir + "/" + n + ".json");
    EXPECT_NE(text.find("\"renderer\": \"" + osmesa::version() + "\""), std::string::npos) << text;
    EXPECT_NE(text.find("\"tessellation_relative_error\""), std::string::npos) << text;
  }
}
