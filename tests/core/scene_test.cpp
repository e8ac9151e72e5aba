// The scene reader: the issue's example scene, defaults, and bad input with JSON pointers.
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/scene.h"
#include "test_util.h"

using namespace softmarch;

namespace {

const char* kExample = R"({
  "camera": {"eye": [0, 2, -6], "target": [0, 0.5, 0], "up": [0, 1, 0], "fov_y_deg": 45, "width": 640, "height": 360},
  "lights": [{"type": "directional", "direction": [-0.5, -1, -0.3], "color": [1, 1, 1], "shadow": "soft", "softness": 16}],
  "render": {"max_steps": 256, "hit_epsilon": 1e-4, "max_distance": 100, "ambient_occlusion": true, "background": [0.6, 0.7, 0.9]},
  "sdf": {"op": "union", "children": [
    {"shape": "plane", "normal": [0, 1, 0], "offset": 0},
    {"shape": "sphere", "radius": 0.5, "translate": [0, 0.5, 0], "material": {"color": [0.9, 0.3, 0.2]}},
    {"op": "smooth_union", "k": 0.2, "children": [
      {"shape": "box", "half_extents": [0.4, 0.4, 0.4], "translate": [1, 0.4, 0]},
      {"shape": "torus", "major_radius": 0.5, "minor_radius": 0.15, "translate": [1, 0.8, 0], "rotate_deg": [90, 0, 0]}]}]},
  "bodies": [{"mesh": "bunny.node", "translate": [0, 1, 0], "density": 1000, "edge_compliance": 1e-6, "volume_compliance": 0, "friction": {"static": 0.5, "dynamic": 0.3}}],
  "physics": {"dt": 0.016666666666666666, "substeps": 10, "iterations": 1, "gravity": [0, -9.81, 0], "ground": {"height": 0}}
})";

// Expects parse_scene(text) to fail with a message containing `part`.
void expect_error(const std::string& text, const std::string& part) {
  try {
    parse_scene(text, "s.json");
    ADD_FAILURE() << "expected an InputError for: " << text;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << "message: " << e.what() << "\nexpected: " << part;
  }
}

}  // namespace

TEST(Scene, ReadsTheIssueExample) {
  const Scene s = parse_scene(kExample, "/tmp/x/scene.json");
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_DOUBLE_EQ(s.camera.fov_y_deg, 45);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].shadow, Light::Shadow::Soft);
  EXPECT_NEAR(s.lights[0].direction.norm(), 1.0, 1e-15);
  EXPECT_TRUE(s.render.ambient_occlusion);
  ASSERT_TRUE(s.sdf.has_value());
  EXPECT_EQ(s.sdf->kind, SdfKind::Union);
  ASSERT_EQ(s.sdf->children.size(), 3u);
  EXPECT_EQ(s.sdf->children[1].color.value(), Vec3d(0.9, 0.3, 0.2));
  EXPECT_EQ(s.sdf->children[2].children[1].pointer, "/sdf/children/2/children/1");
  ASSERT_EQ(s.bodies.size(), 1u);
  EXPECT_EQ(s.bodies[0].mesh_path, "/tmp/x/bunny.node");
  EXPECT_DOUBLE_EQ(s.bodies[0].static_friction, 0.5);
  EXPECT_EQ(s.physics.substeps, 10);
  EXPECT_DOUBLE_EQ(s.physics.ground_height.value(), 0.0);
  EXPECT_FALSE(s.physics.body_contacts) << "off unless asked";
  EXPECT_TRUE(parse_scene(R"({"physics": {"body_contacts": true}})", "s.json").physics.body_contacts);
  EXPECT_TRUE(s.physics.edge_contacts) << "with body contacts, edges too unless asked";
  EXPECT_FALSE(parse_scene(R"({"physics": {"edge_contacts": false}})", "s.json").physics.edge_contacts);
  EXPECT_EQ(s.physics.solver, Physics::Solver::GaussSeidel) << "the sweeps unless asked";
  EXPECT_EQ(parse_scene(R"({"physics": {"solver": "direct"}})", "s.json").physics.solver, Physics::Solver::Direct);
}

TEST(Scene, EmptyObjectGivesDefaults) {
  const Scene s = parse_scene("{}", "s.json");
  EXPECT_FALSE(s.sdf.has_value());
  EXPECT_EQ(s.render.max_steps, 256);
}

TEST(Scene, EveryPrimitiveAndOperatorParses) {
  const Scene s = parse_scene(R"({"sdf": {"op": "union", "children": [
    {"shape": "sphere", "radius": 1}, {"shape": "box", "half_extents": [1, 1, 1]},
    {"shape": "round_box", "half_extents": [1, 1, 1], "radius": 0.1}, {"shape": "plane", "normal": [0, 2, 0]},
    {"shape": "torus", "major_radius": 1, "minor_radius": 0.2}, {"shape": "capsule", "a": [0, 0, 0], "b": [0, 1, 0], "radius": 0.1},
    {"shape": "capped_cylinder", "radius": 1, "half_height": 1},
    {"shape": "capped_cone", "half_height": 1, "radius_bottom": 1, "radius_top": 0},
    {"shape": "ellipsoid", "radii": [1, 2, 3]}, {"shape": "octahedron", "size": 1, "scale": 2},
    {"op": "subtraction", "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 0.5}]},
    {"op": "intersection", "children": [{"shape": "sphere", "radius": 1}]},
    {"op": "smooth_subtraction", "k": 0.1, "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 0.5}]},
    {"op": "smooth_intersection", "k": 0.1, "children": [{"shape": "sphere", "radius": 1}, {"shape": "sphere", "radius": 0.5}]},
    {"op": "round", "radius": 0.1, "children": [{"shape": "box", "half_extents": [1, 1, 1]}]},
    {"op": "onion", "thickness": 0.1, "children": [{"shape": "sphere", "radius": 1}]},
    {"op": "mask", "children": [{"shape": "sphere", "radius": 1}, {"shape": "box", "half_extents": [1, 1, 1]}]},
    {"op": "clip", "normal": [0, 1, 0], "offset": 0.2, "children": [{"shape": "sphere", "radius": 1}]}]}})",
                              "s.json");
  ASSERT_EQ(s.sdf->children.size(), 18u);
  EXPECT_NEAR(s.sdf->children[3].normal.norm(), 1.0, 1e-15);  // normalized at load
}

TEST(Scene, BadInputsNameTheJsonPointer) {
  expect_error("", "s.json:1: column 1: invalid JSON: empty file");
  expect_error("{\n  \"camera\": {\n    \"eye\": [0, 0,\n", "s.json:4");
  expect_error("[1, 2]", "/: expected an object");
  expect_error(R"({"cameras": {}})", "/cameras: unknown key \"cameras\"");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": -1}})", "s.json: /sdf/radius: expected a positive number, got -1");
  expect_error(R"({"sdf": {"shape": "sphere"}})", "/sdf/radius: required number is missing");
  expect_error(R"({"sdf": {"shape": "blob", "radius": 1}})", "/sdf/shape: unknown shape \"blob\"");
  expect_error(R"({"sdf": {"op": "xor", "children": []}})", "/sdf/op: unknown op \"xor\"");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1, "colour": [1, 0, 0]}})", "/sdf/colour: unknown key");
  expect_error(R"({"sdf": {"shape": "sphere", "op": "union", "radius": 1}})", "exactly one of");
  expect_error(R"({"sdf": {"op": "union", "children": [{"shape": "sphere", "radius": 1}, {"shape": "box", "half_extents": [1, 0, 1]}]}})",
               "/sdf/children/1/half_extents: every half extent must be positive");
  expect_error(R"({"sdf": {"op": "smooth_union", "k": 0.1, "children": [{"shape": "sphere", "radius": 1}]}})",
               "/sdf/children: smooth_union takes 2 children, got 1");
  expect_error(R"({"sdf": {"op": "smooth_union", "k": 0, "children": []}})", "/sdf/k: expected a positive number");
  expect_error(R"({"sdf": {"shape": "torus", "major_radius": 0.2, "minor_radius": 0.5}})", "/sdf/minor_radius");
  expect_error(R"({"sdf": {"shape": "round_box", "half_extents": [1, 1, 0.1], "radius": 0.2}})", "/sdf/radius");
  expect_error(R"({"sdf": {"shape": "plane", "normal": [0, 0, 0]}})", "/sdf/normal: the normal must not be zero");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1, "translate": [0, "a", 0]}})", "/sdf/translate/1: expected a number");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1, "translate": [0, 0]}})", "/sdf/translate: expected an array of 3");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1e999}})", "number overflow");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1, "scale": 0}})", "/sdf/scale");
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1, "material": {"color": [2, 0, 0]}}})", "/sdf/material/color/0");
  expect_error(R"({"camera": {"eye": [0, 0, 0], "target": [0, 0, 0]}})", "/camera/target: eye and target coincide");
  expect_error(R"({"camera": {"eye": [0, 0, 0], "target": [0, 1, 0], "up": [0, 1, 0]}})", "/camera/up");
  expect_error(R"({"camera": {"width": 0}})", "/camera/width: expected an integer in [1, 16384], got 0");
  expect_error(R"({"camera": {"width": 2.5}})", "/camera/width: expected an integer");
  expect_error(R"({"camera": {"fov_y_deg": 180}})", "/camera/fov_y_deg");
  expect_error(R"({"lights": [{"type": "spot"}]})", "/lights/0/type: unknown light type \"spot\"");
  expect_error(R"({"lights": [{"shadow": "fuzzy"}]})", "/lights/0/shadow");
  expect_error(R"({"lights": {}})", "/lights: expected an array");
  expect_error(R"({"render": {"hit_epsilon": -1}})", "/render/hit_epsilon");
  expect_error(R"({"render": {"ambient_occlusion": 1}})", "/render/ambient_occlusion: expected true or false");
  expect_error(R"({"bodies": [{"density": 1}]})", "/bodies/0/mesh: required string is missing");
  expect_error(R"({"bodies": [{"mesh": "b.node", "friction": {"static": 0.1, "dynamic": 0.2}}]})", "/bodies/0/friction/dynamic");
  expect_error(R"({"bodies": [{"mesh": "b.node", "poisson_ratio": 0.5}]})", "/bodies/0/poisson_ratio");
  expect_error(R"({"physics": {"substeps": 0}})", "/physics/substeps");
  expect_error(R"({"physics": {"body_contacts": 1}})", "/physics/body_contacts");
  expect_error(R"({"physics": {"edge_contacts": "yes"}})", "/physics/edge_contacts");
  expect_error(R"({"physics": {"solver": "jacobi"}})", "/physics/solver: unknown solver \"jacobi\" (expected gauss_seidel or direct)");
  expect_error(R"({"physics": {"ground": {"level": 0}}})", "/physics/ground/level: unknown key");
}

TEST(Scene, DeepTreesAreRefusedNotOverflowed) {
  std::string s = R"({"sdf": )";
  for (int i = 0; i < 200; ++i) s += R"({"op": "round", "radius": 0.01, "children": [)";
  s += R"({"shape": "sphere", "radius": 1})";
  for (int i = 0; i < 200; ++i) s += "]}";
  s += "}";
  expect_error(s, "deeper than 64 levels");
}

TEST(Scene, FileErrors) {
  test::TempDir t;
  EXPECT_THROW(load_scene(t.path("missing.json")), InputError);
  EXPECT_THROW(load_scene(t.path("")), InputError);  // a directory
  try {
    load_scene(t.write("bad.json", "{\"sdf\": {\"shape\": \"sphere\", \"radius\": -2}}"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), t.path("bad.json") + ": /sdf/radius: expected a positive number, got -2");
    EXPECT_EQ(e.pointer(), "/sdf/radius");
  }
}
