// build_world / add_body: placement, mass lumping, unique edges, boundary surface, and errors that
// name the body (JSON pointer) and the file; the diagnostics CSV.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "test_util.h"

using namespace softmarch;

namespace {
const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";
}

TEST(XpbdWorld, CoarseBunnyFixtureIsTheIssuesSize) {
  const TetMesh m = io::read_tetgen(kBunny);
  // Issue 4: about 300–400 vertices and 1.2–1.6k tets, like the Ten Minute Physics bunny.
  EXPECT_GE(m.vertices.size(), 300u);
  EXPECT_LE(m.vertices.size(), 400u);
  EXPECT_GE(m.tets.size(), 1200u);
  EXPECT_LE(m.tets.size(), 1600u);
}

TEST(XpbdWorld, MassLumpingEdgesAndSurface) {
  const TetMesh m = io::read_tetgen(kBunny);
  Body b;
  b.mesh = kBunny;
  b.scale = 2.0;
  b.density = 500;
  b.translate = Vec3d(1, 2, 3);
  b.rotate_deg = Vec3d(0, 90, 0);
  b.velocity = Vec3d(0, 0, -1);
  SoftBodyWorld w;
  add_body(w, m, b, "/bodies/0");
  double volume = 0, mass = 0;
  for (std::size_t t = 0; t < m.tets.size(); ++t) volume += m.tet_volume(t);
  for (double inv : w.inv_mass) mass += 1 / inv;
  // Scale 2 multiplies volumes by 8; lumping gives density · V to the corners in total.
  EXPECT_NEAR(mass, 500 * 8 * volume, 1e-9 * mass);
  double rest = 0;
  for (double v0 : w.tet_rest_volume) rest += v0;
  EXPECT_NEAR(rest, 8 * volume, 1e-12 * rest);
  // Euler for a tet ball: V − E + F − T = 1, with F = (4T + boundary)/2.
  const long V = static_cast<long>(w.x.size()), E = static_cast<long>(w.edges.size()), T = static_cast<long>(w.tets.size());
  const long B = static_cast<long>(w.bodies[0].surface.size());
  EXPECT_EQ(V - E + (4 * T + B) / 2 - T, 1);
  for (std::size_t e = 0; e < w.edges.size(); ++e) {
    EXPECT_LT(w.edges[e][0], w.edges[e][1]);
    if (e > 0) {
      EXPECT_LT(w.edges[e - 1], w.edges[e]) << "sorted and unique";
    }
  }
  // The boundary is closed and outward: its signed volume is the rest volume.
  Mesh s;
  s.vertices = w.x;
  s.triangles = w.bodies[0].surface;
  EXPECT_NEAR(s.signed_volume(), rest, 1e-9 * rest);
  EXPECT_EQ(w.v[0], Vec3d(0, 0, -1));
  // Placement: x = translate + R (scale p); R for 90° about y maps x to −z.
  const Vec3d p = m.vertices[0];
  EXPECT_NEAR((w.x[0] - (Vec3d(1, 2, 3) + 2 * Vec3d(p.z(), p.y(), -p.x()))).norm(), 0, 1e-12);
}

TEST(XpbdWorld, NeoHookeanBodyGetsLameParametersAndNoEdgeConstraints) {
  Body b;
  b.young_modulus = 1e6;
  b.poisson_ratio = 0.25;
  SoftBodyWorld w;
  add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
  const double mu = 1e6 / 2.5, lambda = 1e6 * 0.25 / (1.25 * 0.5);
  EXPECT_DOUBLE_EQ(w.nh_mu[0], mu);
  EXPECT_DOUBLE_EQ(w.nh_lambda[0], lambda + mu);  // λ' = λ + μ
  EXPECT_LT(w.edge_compliance[0], 0) << "edges off for a Neo-Hookean body";
  EXPECT_LT(w.volume_compliance[0], 0);
}

TEST(XpbdWorld, ErrorsNameTheBodyAndTheProblem) {
  test::TempDir dir;
  const std::string scene = dir.write("s.json", R"({"bodies": [{"mesh": "missing.node"}]})");
  try {
    build_world(load_scene(scene));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/bodies/0/mesh");
    EXPECT_NE(std::string(e.what()).find("missing.node"), std::string::npos) << e.what();
  }
  // A negatively oriented tet.
  dir.write("neg.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n");
  dir.write("neg.ele", "1 4 0\n0 0 2 1 3\n");
  const std::string s2 = dir.write("s2.json", R"({"bodies": [{"mesh": "neg.node"}]})");
  try {
    build_world(load_scene(s2));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tet 0 has rest volume"), std::string::npos) << e.what();
  }
  // Young's modulus without Poisson's ratio is refused at load.
  const std::string s3 = dir.write("s3.json", R"({"bodies": [{"mesh": "neg.node", "young_modulus": 1e5}]})");
  EXPECT_THROW(load_scene(s3), InputError);
}

TEST(XpbdWorld, DiagnosticsOfTheRestStateAndCsv) {
  SoftBodyWorld w;
  w.physics.ground_height = 0.5;
  Body b;
  b.edge_compliance = 1e-3;
  add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
  SimState s{w.x, w.v, 0};
  FrameDiagnostics d = diagnose(w, s, 0, 0);
  EXPECT_EQ(d.volume_ratio, 1.0);
  EXPECT_EQ(d.max_abs_volume_error, 0.0);
  EXPECT_EQ(d.max_edge_strain, 0.0);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_GT(d.max_ground_penetration, 0.0) << "the bunny reaches below y = 0.5";
  s.x[0] = Vec3d(std::nan(""), 0, 0);
  d = diagnose(w, s, 1, 1.0 / 60);
  EXPECT_EQ(d.non_finite, 1);
  const std::string header = diagnostics_csv_header(), row = diagnostics_csv_row(d);
  auto count = [](const std::string& t) { return std::count(t.begin(), t.end(), ','); };
  EXPECT_EQ(count(header), count(row));
  for (const char* col : {"frame", "time", "kinetic_energy", "potential_energy", "volume_ratio", "max_abs_volume_error",
                          "max_edge_strain", "inverted_tets", "contacts", "body_penetrations", "max_body_penetration",
                          "edge_penetrations", "max_edge_penetration", "solver_trouble", "max_attachment_gap"})
    EXPECT_NE(header.find(col), std::string::npos) << col;
  // solver_trouble, as the caller set it, then max_attachment_gap (0: this world has none) last.
  EXPECT_EQ(header.substr(header.rfind(',') + 1), "max_attachment_gap\n");
  EXPECT_EQ(row.substr(row.rfind(',') + 1), "0\n");
  d.solver_trouble = 1;
  const std::string flagged = diagnostics_csv_row(d);
  const std::string upto = flagged.substr(0, flagged.rfind(','));
  EXPECT_EQ(upto.substr(upto.rfind(',') + 1), "1");
  // The body penetration pair, as the caller set it (apps/cmd_simulate.cpp, BodyContacts::overlap),
  // under its two column names.
  d.body_penetrations = 7;
  d.max_body_penetration = 0.25;
  d.edge_penetrations = 3;
  d.max_edge_penetration = 0.125;
  const std::string bodies = diagnostics_csv_row(d);
  const auto column = [&](const std::string& name) { return std::count(header.begin(), header.begin() + header.find(name), ','); };
  auto field = [&](long k) {
    std::size_t at = 0;
    for (long i = 0; i < k; ++i) at = bodies.find(',', at) + 1;
    return bodies.substr(at, bodies.find(',', at) - at);
  };
  EXPECT_EQ(field(column("body_penetrations")), "7");
  EXPECT_EQ(field(column("max_body_penetration")), "0.25");
  EXPECT_EQ(field(column("edge_penetrations")), "3");
  EXPECT_EQ(field(column("max_edge_penetration")), "0.125");
}

TEST(XpbdWorld, SleepKeyParses) {
  const Scene s = parse_scene(R"({"physics": {"sleep": {"speed": 0.01}}})", "s.json");
  EXPECT_EQ(s.physics.sleep_speed, 0.01);
  EXPECT_EQ(s.physics.sleep_frames, 30);
  try {
    parse_scene(R"({"physics": {"sleep": {"speed": -1}}})", "s.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/physics/sleep/speed");
  }
}

// The stiffness number in closed form, for the corner tet (0, e_x, e_y, e_z) · L: D_m = L I, so the
// rest gradients of C_D are e_k / (√3 L) and −(1, 1, 1) / (√3 L), Σ |∇C_D|² = 2 / L²; each corner
// has w = 4 / (ρ V0), V0 = L³/6; s = h² μ V0 w · 2/L² = 8 h² μ / (ρ L²).
TEST(XpbdWorld, NeoHookeanStiffnessNumberInClosedForm) {
  const double L = 0.1, rho = 1000, E = 1e6, nu = 0.3, mu = E / (2 * (1 + nu));
  TetMesh m;
  m.vertices = {Vec3d(0, 0, 0), Vec3d(L, 0, 0), Vec3d(0, L, 0), Vec3d(0, 0, L)};
  m.tets = {{0, 1, 2, 3}};
  Body b;
  b.mesh = "corner";
  b.density = rho;
  b.young_modulus = E;
  b.poisson_ratio = nu;
  SoftBodyWorld w;
  w.physics.substeps = 10;
  add_body(w, m, b, "/bodies/0");
  const double h = w.physics.dt / 10;
  const NeoHookeanStiffness st = neo_hookean_stiffness(w);
  EXPECT_NEAR(st.number, 8 * h * h * mu / (rho * L * L), 1e-12);
  EXPECT_EQ(st.tet, 0);
  EXPECT_EQ(st.body, 0);
  // s ∝ h²: twice the substeps, a quarter of the number.
  w.physics.substeps = 20;
  EXPECT_NEAR(neo_hookean_stiffness(w).number, st.number / 4, 1e-12);
  // Without Neo-Hookean tets: 0.
  Body plain;
  plain.mesh = "corner";
  SoftBodyWorld w2;
  add_body(w2, m, plain, "/bodies/0");
  EXPECT_EQ(neo_hookean_stiffness(w2).number, 0.0);
  EXPECT_EQ(neo_hookean_stiffness(w2).tet, -1);
}

namespace {

// Whether every number a backend reads from the world is finite (and masses, rest lengths and
// volumes positive where they must be).
std::string first_non_finite(const SoftBodyWorld& w) {
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    if (!w.x[i].allFinite() || !w.v[i].allFinite()) return "particle " + std::to_string(i);
    if (!(std::isfinite(w.inv_mass[i]) && w.inv_mass[i] >= 0)) return "inverse mass " + std::to_string(i);
  }
  for (std::size_t e = 0; e < w.edges.size(); ++e)
    if (!(std::isfinite(w.edge_rest[e]) && w.edge_rest[e] > 0 && std::isfinite(w.edge_compliance[e]))) return "edge " + std::to_string(e);
  for (std::size_t t = 0; t < w.tets.size(); ++t)
    if (!(std::isfinite(w.tet_rest_volume[t]) && w.tet_rest_volume[t] > 0 && std::isfinite(w.volume_compliance[t]) &&
          w.tet_inv_rest[t].allFinite() && std::isfinite(w.nh_mu[t]) && std::isfinite(w.nh_lambda[t])))
      return "tet " + std::to_string(t);
  const Physics& p = w.physics;
  if (!(std::isfinite(p.dt) && p.dt > 0 && p.gravity.allFinite() && std::isfinite(p.damping) &&
        (!p.ground_height || std::isfinite(*p.ground_height)) && std::isfinite(p.sleep_speed)))
    return "physics";
  return "";
}

}  // namespace

// A valid scene of one coarse bunny with every body and physics key given, one of them replaced by
// a value of another type or an extreme one (test::mutated_xpbd_scene). Loading and building the world must either throw InputError naming that
// key (its JSON pointer) or give a world whose every number is finite — never another exception,
// and never an infinity or NaN left for the solvers to meet.
namespace {
// The mutated-scene properties' check: `scene` (key `key` mutated) refused with a pointer that names
// the key, or the part of it that is wrong (an element of a vector), or `also_named(ptr)`, or, for
// a substep too long for the moving pin's path, the pin with a message naming physics.dt and
// physics.substeps; or accepted with every number finite and `accepted(w)` holding.
template <class Named, class Accepted>
void refused_by_name_or_finite(const std::string& scene, const std::string& key, Named also_named, Accepted accepted) {
  try {
    const SoftBodyWorld w = build_world(parse_scene(scene, "s.json"));
    const std::string what = first_non_finite(w);
    RC_LOG() << "accepted" << (what.empty() ? "" : ", with a non-finite " + what) << "\n";
    RC_ASSERT(what.empty());
    accepted(w);
    RC_CLASSIFY(true, "accepted");
  } catch (const InputError& e) {
    RC_LOG() << "refused: " << e.what() << "\n";
    const std::string ptr = e.pointer();
    RC_ASSERT(!ptr.empty());
    RC_ASSERT(key.rfind(ptr, 0) == 0 || ptr.rfind(key, 0) == 0 || also_named(ptr) ||
              ((key == "/physics/dt" || key == "/physics/substeps") && ptr.rfind("/bodies/0/pin", 0) == 0 &&
               std::string(e.what()).find("physics.dt / physics.substeps") != std::string::npos));
    RC_CLASSIFY(true, "refused");
  }
}
}  // namespace

RC_GTEST_PROP(XpbdWorld, MutatedKeyIsRefusedByNameOrGivesAFiniteWorld, ()) {
  const std::string key = *rc::gen::elementOf(test::xpbd_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_by_name_or_finite(
      test::mutated_xpbd_scene(key, value), key,
      [&](const std::string& ptr) {
        return (key.find("/friction/") != std::string::npos && ptr.rfind("/bodies/0/friction", 0) == 0) ||
               ((key == "/bodies/0/young_modulus" || key == "/bodies/0/poisson_ratio") &&
                (ptr == "/bodies/0/young_modulus" || ptr == "/bodies/0/poisson_ratio"));
      },
      [](const SoftBodyWorld&) {});
}

// The same for a keyframed pin (test::mutated_keyframe_scene): a refusal names the key, or another
// keyframe (times must increase, and a segment's speed and turn rate depend on the keyframe before
// it), or the pin for a substep too long for its turn rate (naming physics.dt and physics.substeps).
// Accepted, the world is finite, and its keyframed path a double can follow: finite at every
// keyframe and halfway to it.
RC_GTEST_PROP(XpbdWorld, MutatedKeyframeIsRefusedByNameOrGivesAFiniteWorld, ()) {
  const std::string key = *rc::gen::elementOf(test::keyframe_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_by_name_or_finite(
      test::mutated_keyframe_scene(key, value), key,
      [&](const std::string& ptr) {
        return key.rfind("/bodies/0/pin/keyframes", 0) == 0 && ptr.rfind("/bodies/0/pin/keyframes", 0) == 0;
      },
      [](const SoftBodyWorld& w) {
        for (const PinMotion& m : w.pin_motions)
          for (int i : m.particles)
            for (const PinKeyframe& k : m.keyframes) {
              RC_ASSERT(pin_path(m, w.x[static_cast<std::size_t>(i)], k.time).allFinite());
              RC_ASSERT(pin_path_velocity(m, w.x[static_cast<std::size_t>(i)], k.time / 2).allFinite());
            }
      });
}

// The same for the attached bodies' scene (test::mutated_attach_scene): a `to` or an index out of
// range, a body moved or scaled so that its vertices leave the other, the direct solver. A refusal
// names the key, or the attach group (a vertex left outside the other body);
// an accepted world's attachments start closed, weights summing to 1.
RC_GTEST_PROP(XpbdWorld, MutatedAttachIsRefusedByNameOrGivesAFiniteWorld, ()) {
  const std::string key = *rc::gen::elementOf(test::attach_scene_keys());
  const std::string value = *rc::gen::elementOf(test::xpbd_scene_values());
  RC_LOG() << key << " = " << value << "\n";
  refused_by_name_or_finite(
      test::mutated_attach_scene(key, value), key, [&](const std::string& ptr) { return ptr.rfind("/bodies/1/attach", 0) == 0; },
      [](const SoftBodyWorld& w) {
        for (const Attachment& a : w.attachments) {
          RC_ASSERT(std::abs(a.weight[0] + a.weight[1] + a.weight[2] + a.weight[3] - 1) < 1e-9);
          // Σ b_k x_k rounds at the size of the tet's corners (weights in [0, 1]): a few ε of it.
          double size = w.x[static_cast<std::size_t>(a.particle)].norm();
          for (int c : a.corner) size = std::max(size, w.x[static_cast<std::size_t>(c)].norm());
          RC_ASSERT((attachment_point(a, w.x) - w.x[static_cast<std::size_t>(a.particle)]).norm() <= 1e-9 * (1 + size));
        }
      });
}

// The scene's "pin": vertices by mesh index, or every vertex the placed body has inside a world
// box, get inverse mass 0 and velocity 0; the other vertices keep their lumped masses.
TEST(XpbdWorld, PinnedVerticesByIndexAndByBox) {
  const std::string mesh = kBunny + ".node";
  const TetMesh m = io::read_tetgen(kBunny);
  const std::string body = R"("mesh": ")" + mesh + R"(", "translate": [0, 1, 0], "velocity": [0, 0, 2])";
  const SoftBodyWorld free = build_world(parse_scene(R"({"bodies": [{)" + body + "}]}", "s.json"));
  const SoftBodyWorld listed = build_world(parse_scene(R"({"bodies": [{)" + body + R"(, "pin": [3, 0, 348]}]})", "s.json"));
  const SoftBodyWorld boxed = build_world(
      parse_scene(R"({"bodies": [{)" + body + R"(, "pin": {"box": {"min": [-1, 1.4, -1], "max": [1, 2, 1]}, "vertices": [3]}}]})", "s.json"));
  ASSERT_EQ(listed.inv_mass.size(), m.vertices.size());
  int in_box = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    const bool by_index = i == 0 || i == 3 || i == 348;
    EXPECT_EQ(listed.inv_mass[i] == 0, by_index) << i;
    EXPECT_EQ(listed.v[i], by_index ? Vec3d::Zero() : Vec3d(0, 0, 2)) << i;
    if (!by_index) {
      EXPECT_EQ(listed.inv_mass[i], free.inv_mass[i]) << i;
    }
    // The box is in world coordinates: the mesh's y ≥ 0.4 once translated up by 1 m.
    const bool boxed_i = m.vertices[i].y() + 1 >= 1.4 || i == 3;
    in_box += m.vertices[i].y() + 1 >= 1.4;
    EXPECT_EQ(boxed.inv_mass[i] == 0, boxed_i) << i;
    EXPECT_EQ(boxed.x[i], free.x[i]) << "pinning moves nothing";
  }
  EXPECT_GT(in_box, 0);
  std::printf("the box y >= 1.4 m pins %d of the bunny's %zu vertices\n", in_box, m.vertices.size());
}

TEST(XpbdWorld, PinErrorsNameTheirPointer) {
  const std::string mesh = kBunny + ".node";
  auto refusal = [&](const std::string& pin) -> std::pair<std::string, std::string> {
    try {
      build_world(parse_scene(R"({"bodies": [{"mesh": ")" + mesh + R"(", "pin": )" + pin + "}]}", "s.json"));
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "s.json") << e.what();
      return {e.pointer(), e.what()};
    }
    return {"(accepted)", ""};
  };
  auto expect = [&](const std::string& pin, const std::string& pointer, const std::string& says) {
    const auto [ptr, what] = refusal(pin);
    EXPECT_EQ(ptr, pointer) << pin << ": " << what;
    EXPECT_NE(what.find(says), std::string::npos) << pin << ": " << what;
  };
  expect("[0, 349]", "/bodies/0/pin/1", "vertex 349 is out of range: the mesh " + mesh + " has 349 vertices");
  expect(R"({"vertices": [5, 7, 5]})", "/bodies/0/pin/vertices/2", "vertex 5 is pinned twice (also at /bodies/0/pin/vertices/0)");
  expect("[-1]", "/bodies/0/pin/0", "expected a vertex index (an integer >= 0), got -1");
  expect("[1.5]", "/bodies/0/pin/0", "got the number 1.5");
  expect("[4294967296]", "/bodies/0/pin/0", "expected a vertex index");
  expect(R"("ears")", "/bodies/0/pin", "expected an array of vertex indices, an object with");
  expect("{}", "/bodies/0/pin", R"(give "vertices")");
  expect(R"({"vertices": 3})", "/bodies/0/pin/vertices", "expected an array of vertex indices");
  expect(R"({"box": {"min": [0, 0, 0], "max": [1, -1, 1]}})", "/bodies/0/pin/box/max/1", "the box's max -1 is below its min 0");
  expect(R"({"box": {"min": [5, 5, 5], "max": [6, 6, 6]}})", "/bodies/0/pin/box", "holds none of the body's 349 vertices");
  expect(R"({"box": {"min": [0, 0, 0]}})", "/bodies/0/pin/box/max", "missing");
  expect(R"({"box": {"min": [0, 0, 0], "max": [1, 1, 1], "size": 1}})", "/bodies/0/pin/box/size", "unknown key");
  expect("[]", "(accepted)", "");  // nothing pinned
  // Groups (an array of objects) and their motion.
  expect(R"([{"vertices": [1]}, 2])", "/bodies/0/pin/1", "expected a pin group object like the first, got the number 2");
  expect(R"([{"vertices": [1]}, {"vertices": [2, 1]}])", "/bodies/0/pin/1",
         "vertex 1 is in two pin groups (also in /bodies/0/pin/0)");
  expect(R"([{"vertices": [1]}, {"box": {"min": [5, 5, 5], "max": [6, 6, 6]}}])", "/bodies/0/pin/1/box", "holds none");
  expect(R"([{"vertices": [1]}, {"vertices": [400]}])", "/bodies/0/pin/1/vertices/0", "vertex 400 is out of range");
  expect(R"({"vertices": [1], "velocity": [1, 0]})", "/bodies/0/pin/velocity", "");
  expect(R"({"vertices": [1], "spin": [1, 0, 0]})", "/bodies/0/pin/spin", "unknown key");
  expect(R"({"vertices": [1], "angular_velocity": "fast"})", "/bodies/0/pin/angular_velocity", "");
  expect(R"({"vertices": [1], "velocity": [0, 1, 0], "centre": [0, 0, 0]})", "(accepted)", "");
  // Oscillations, and the paths the substeps (h = 1/600 s) cannot sample.
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0], "frequency": 2, "phase_deg": 90}})", "(accepted)", "");
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0]}})", "/bodies/0/pin/oscillation/frequency", "missing");
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0], "frequency": 0}})", "/bodies/0/pin/oscillation/frequency",
         "expected a positive number");
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0], "frequency": 2, "period": 1}})",
         "/bodies/0/pin/oscillation/period", "unknown key");
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0], "frequency": 301}})", "/bodies/0/pin/oscillation/frequency",
         "above half the substep rate (600 Hz");
  expect(R"({"vertices": [1], "oscillation": {"amplitude": [0.1, 0, 0], "frequency": 300}})", "(accepted)", "");
  expect(R"({"vertices": [1], "angular_velocity": [0, 1885, 0]})", "/bodies/0/pin/angular_velocity", "more than half a turn");
  expect(R"({"vertices": [1], "angular_velocity": [0, 1884, 0]})", "(accepted)", "");
  // Keyframes.
  expect(R"({"vertices": [1], "keyframes": [{"time": 0.5, "translate": [0, 1, 0], "rotate_deg": [0, 90, 0]}, {"time": 1}]})",
         "(accepted)", "");
  expect(R"({"vertices": [1], "velocity": [1, 0, 0], "keyframes": [{"time": 1}]})", "/bodies/0/pin/velocity",
         "or by \"keyframes\", not both");
  expect(R"({"vertices": [1], "angular_velocity": [0, 1, 0], "keyframes": [{"time": 1}]})", "/bodies/0/pin/angular_velocity",
         "not both");
  expect(R"({"vertices": [1], "keyframes": []})", "/bodies/0/pin/keyframes", "expected a non-empty array of keyframes");
  expect(R"({"vertices": [1], "keyframes": {"time": 1}})", "/bodies/0/pin/keyframes", "expected a non-empty array");
  expect(R"({"vertices": [1], "keyframes": [3]})", "/bodies/0/pin/keyframes/0", "expected a keyframe object, got the number 3");
  expect(R"({"vertices": [1], "keyframes": [{"translate": [1, 0, 0]}]})", "/bodies/0/pin/keyframes/0/time", "missing");
  expect(R"({"vertices": [1], "keyframes": [{"time": 0}]})", "/bodies/0/pin/keyframes/0/time", "expected a positive number");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1}, {"time": 1}]})", "/bodies/0/pin/keyframes/1/time",
         "keyframe times must increase: 1 s after 1 s at /bodies/0/pin/keyframes/0");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1, "scale": 2}]})", "/bodies/0/pin/keyframes/0/scale", "unknown key");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1, "rotate_deg": [0, 1e308, 0]}]})", "/bodies/0/pin/keyframes/0/rotate_deg",
         "more than half a turn");
  expect(R"({"vertices": [1], "angular_velocity": [0, 1, 0], "centre": [1e308, 0, 0]})", "/bodies/0/pin/centre",
         "the pins' centre is too far out");
  expect(R"({"vertices": [1], "angular_velocity": [0, 1, 0], "centre": [2e307, 0, 0]})", "/bodies/0/pin/centre",
         "vertex 1 is 2e+307 m from the pins' centre: its turn about it overflows a double");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1, "translate": [1.7e308, 0, 0]}]})", "/bodies/0/pin/keyframes/0/translate",
         "the pins' path overflows a double");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1e-300, "translate": [1e10, 0, 0]}]})", "/bodies/0/pin/keyframes/0",
         "speed on the way to this keyframe overflows a double: 1e+10 m and 0 rad in 1e-300 s");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1, "translate": [1e308, 0, 0]}, {"time": 2, "translate": [-1e308, 0, 0]}]})",
         "/bodies/0/pin/keyframes/1/translate", "the move from the keyframe before to this one overflows");
  // Half a turn a substep (h = 1/600 s): 0.01 s to the second keyframe is 6 substeps, so a turn
  // of 6π there is π a substep (accepted), a little more is refused at that keyframe.
  expect(R"({"vertices": [1], "keyframes": [{"time": 1}, {"time": 1.01, "rotate_deg": [0, 1079.9, 0]}]})", "(accepted)", "");
  expect(R"({"vertices": [1], "keyframes": [{"time": 1}, {"time": 1.01, "rotate_deg": [0, 1080.5, 0]}]})",
         "/bodies/0/pin/keyframes/1/rotate_deg", "more than half a turn");
  // Smooth keyframes: the bound 1.5 |Δθ|/Δt + the keyframes' rates (here 0 at both ends: the last
  // keyframe and the start), so 4π in 6 substeps is refused where 6π was taken linear.
  expect(R"({"vertices": [1], "interpolation": "smooth", "keyframes": [{"time": 0.01, "rotate_deg": [0, 719, 0]}]})", "(accepted)", "");
  expect(R"({"vertices": [1], "interpolation": "smooth", "keyframes": [{"time": 0.01, "rotate_deg": [0, 721, 0]}]})",
         "/bodies/0/pin/keyframes/0/rotate_deg", "the smooth path's bound");
  expect(R"({"vertices": [1], "interpolation": "linear", "keyframes": [{"time": 1}]})", "(accepted)", "");
  expect(R"({"vertices": [1], "interpolation": "cubic", "keyframes": [{"time": 1}]})", "/bodies/0/pin/interpolation",
         "unknown interpolation \"cubic\" (expected linear or smooth)");
  expect(R"({"vertices": [1], "interpolation": "smooth"})", "/bodies/0/pin/interpolation", "the group has none");
}

namespace {
// x0 moved by T and turned by the rotation vector θ about c, by Eigen's AngleAxis: the keyframes'
// poses, independently of core/xpbd.cpp's Rodrigues.
Vec3d moved_and_turned(const Vec3d& c, const Vec3d& x0, const Vec3d& T, const Vec3d& th) {
  const double a = th.norm();
  const Vec3d r = x0 - c;
  return Vec3d(c + T + (a > 0 ? Eigen::AngleAxisd(a, th / a).toRotationMatrix() * r : r));
}
}  // namespace

// The keyframed path: the pose T(t), θ(t) linear between keyframes from the implicit (0, 0) at
// t = 0, held after the last. Against Eigen's AngleAxis at the keyframes and at a midpoint of a
// turn about a fixed axis (to 1e-15 m: a few roundings of coordinates of size 1), the turn by more
// than half a revolution the keyframes ask for, and the velocity against a central difference
// inside segments (the difference's error: the path's third derivative, at most |ω|³ r = 6³ · 0.37
// = 81 m/s³ on the fastest segment, 3 rad in 0.5 s, times δ²/6 = 1.7e-11 s², 1.4e-9 m/s, plus the
// rounding of coordinates below 4 m, 2 · 4.4e-16 / (2δ) = 4.4e-11 m/s: 5e-9).
TEST(XpbdWorld, PinPathFollowsTheKeyframes) {
  PinMotion m;
  m.centre = Vec3d(1, 2, 3);
  const Vec3d x0 = m.centre + Vec3d(0.3, -0.2, 0.1);
  m.keyframes = {{0.5, Vec3d(0.2, 0, 0), Vec3d(0, kPi / 2, 0)},
                 {1.5, Vec3d(0.2, 0.4, -0.1), Vec3d(0.6, kPi / 2, -0.3)},
                 {2.0, Vec3d(0.2, 0.4, -0.1), Vec3d(0.6, kPi / 2 + 3, -0.3)}};
  auto pose = [&](const Vec3d& T, const Vec3d& th) { return moved_and_turned(m.centre, x0, T, th); };
  EXPECT_EQ(pin_path(m, x0, 0), pose(Vec3d::Zero(), Vec3d::Zero()));
  for (const PinKeyframe& k : m.keyframes) EXPECT_LT((pin_path(m, x0, k.time) - pose(k.translate, k.rotation)).norm(), 1e-15) << k.time;
  // halfway to the first: half the translation, a quarter turn's half about y
  EXPECT_LT((pin_path(m, x0, 0.25) - pose(Vec3d(0.1, 0, 0), Vec3d(0, kPi / 4, 0))).norm(), 1e-15);
  // the last segment turns by 3 rad about y... from a tilted rotation vector: its midpoint is the
  // rotation vector's midpoint, not the shorter way round
  EXPECT_LT((pin_path(m, x0, 1.75) - pose(Vec3d(0.2, 0.4, -0.1), Vec3d(0.6, kPi / 2 + 1.5, -0.3))).norm(), 1e-15);
  // held after the last keyframe, at rest
  for (double t : {2.0, 2.5, 1e6}) {
    EXPECT_EQ(pin_path(m, x0, t), pin_path(m, x0, 2.0)) << t;
    if (t > 2.0) {
      EXPECT_EQ(pin_path_velocity(m, x0, t), Vec3d::Zero()) << t;
    }
  }
  // the velocity: at t = 0 the first segment's, (T1 + θ1 × (x0 − c)) / t1; inside segments the
  // derivative (the left Jacobian's angular velocity where the axis changes)
  EXPECT_LT((pin_path_velocity(m, x0, 0) - (Vec3d(0.2, 0, 0) + Vec3d(0, kPi / 2, 0).cross(x0 - m.centre)) / 0.5).norm(), 1e-15);
  for (double t : {0.1, 0.4, 0.6, 1.0, 1.45, 1.6, 1.9}) {
    const double d = 1e-5;
    const Vec3d fd = (pin_path(m, x0, t + d) - pin_path(m, x0, t - d)) / (2 * d);
    EXPECT_LT((pin_path_velocity(m, x0, t) - fd).norm(), 5e-9) << t;
  }
  // the oscillation adds on top, as on the rigid path
  PinMotion shaken = m;
  shaken.amplitude = Vec3d(0.1, 0, 0);
  shaken.frequency = 2;
  EXPECT_LT((pin_path(shaken, x0, 0.8) - pin_path(m, x0, 0.8) - Vec3d(0.1 * std::sin(2 * kPi * 2 * 0.8), 0, 0)).norm(), 1e-15);
}

// The smooth path (PinMotion::smooth): through every keyframe's pose (to 1e-15 m), at rest at t = 0
// and after the last keyframe, its velocity continuous at the inner keyframes and there the rate
// from the keyframe before to the one after (Catmull–Rom's: the translation's part exactly, the
// whole velocity against one-sided differences on either side, whose error is the acceleration
// times δ/2: below 50 m/s² here (the Hermite's 6 |ΔP| / Δt² and the turn's ω² r), 2.5e-5 m/s,
// plus rounding 4 · 4.4e-16 / δ = 1.8e-9; asserted 1e-4), and a single segment's midpoint halfway
// (the cubic's h01(½) = ½) at 1.5 |ΔT| / Δt.
TEST(XpbdWorld, PinPathThroughSmoothKeyframes) {
  PinMotion m;
  m.centre = Vec3d(1, 2, 3);
  m.smooth = true;
  const Vec3d x0 = m.centre + Vec3d(0.3, -0.2, 0.1);
  m.keyframes = {{0.5, Vec3d(0.2, 0, 0), Vec3d(0, kPi / 2, 0)},
                 {1.5, Vec3d(0.2, 0.4, -0.1), Vec3d(0.6, kPi / 2, -0.3)},
                 {2.0, Vec3d(0.5, 0.4, -0.1), Vec3d(0.6, kPi / 2 + 1, -0.3)}};
  auto pose = [&](const Vec3d& T, const Vec3d& th) { return moved_and_turned(m.centre, x0, T, th); };
  EXPECT_EQ(pin_path(m, x0, 0), x0);
  EXPECT_EQ(pin_path_velocity(m, x0, 0), Vec3d::Zero()) << "the smooth path starts at rest";
  for (const PinKeyframe& k : m.keyframes) EXPECT_LT((pin_path(m, x0, k.time) - pose(k.translate, k.rotation)).norm(), 1e-15) << k.time;
  EXPECT_EQ(pin_path_velocity(m, x0, 2.5), Vec3d::Zero());
  EXPECT_EQ(pin_path(m, x0, 2.5), pin_path(m, x0, 2.0));
  const double d = 1e-6;
  for (std::size_t j = 1; j < m.keyframes.size(); ++j) {
    const double t = m.keyframes[j - 1].time;
    const Vec3d before = (pin_path(m, x0, t) - pin_path(m, x0, t - d)) / d, after = (pin_path(m, x0, t + d) - pin_path(m, x0, t)) / d;
    EXPECT_LT((before - after).norm(), 1e-4) << "a velocity jump at " << t;
    EXPECT_LT((pin_path_velocity(m, x0, t) - after).norm(), 1e-4) << t;
    const KeyframeTangents g = keyframe_tangents(m, j);
    const Vec3d Tprev = j == 1 ? Vec3d::Zero() : m.keyframes[j - 2].translate;
    const double tprev = j == 1 ? 0.0 : m.keyframes[j - 2].time;
    EXPECT_LT((g.T - (m.keyframes[j].translate - Tprev) / (m.keyframes[j].time - tprev)).norm(), 1e-15);
  }
  PinMotion one;
  one.smooth = true;
  one.keyframes = {{2.0, Vec3d(1, 0, 0), Vec3d::Zero()}};
  EXPECT_EQ(pin_path(one, Vec3d::Zero(), 1.0), Vec3d(0.5, 0, 0));
  EXPECT_LT((pin_path_velocity(one, Vec3d::Zero(), 1.0) - Vec3d(0.75, 0, 0)).norm(), 1e-15);  // 1.5 |ΔT| / Δt at the middle
}

// A keyframed group becomes a PinMotion with its keyframes (degrees to radians), its vertices
// starting at the first segment's velocity.
TEST(XpbdWorld, KeyframedPinGroupBecomesAPinMotion) {
  const std::string mesh = kBunny + ".node";
  const SoftBodyWorld w = build_world(parse_scene(R"({"bodies": [{"mesh": ")" + mesh + R"(", "pin": [
      {"vertices": [0]},
      {"vertices": [2, 3], "keyframes": [{"time": 0.5, "translate": [0.1, 0, 0], "rotate_deg": [0, 90, 0]}, {"time": 2}]}]}]})",
                                                  "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 1u);
  const PinMotion& m = w.pin_motions[0];
  EXPECT_EQ(m.particles, (std::vector<int>{2, 3}));
  ASSERT_EQ(m.keyframes.size(), 2u);
  EXPECT_EQ(m.keyframes[0].time, 0.5);
  EXPECT_EQ(m.keyframes[0].translate, Vec3d(0.1, 0, 0));
  EXPECT_DOUBLE_EQ(m.keyframes[0].rotation.y(), kPi / 2);
  EXPECT_EQ(m.keyframes[1].translate, Vec3d::Zero());  // not given: 0, so the group goes back
  EXPECT_EQ(m.centre, (w.x[2] + w.x[3]) / 2);
  for (int i : {2, 3}) {
    EXPECT_EQ(w.inv_mass[static_cast<std::size_t>(i)], 0);
    EXPECT_EQ(w.v[static_cast<std::size_t>(i)], pin_path_velocity(m, w.x[static_cast<std::size_t>(i)], 0));
    EXPECT_GT(w.v[static_cast<std::size_t>(i)].norm(), 0.2);  // 0.1 m in 0.5 s, and the turn
  }
}

// The rigid path of a moving pin group: x(t) = c + v t + R(ω t)(x(0) − c), against the closed
// form of a turn about z and a turn about a tilted axis taken as a matrix (Eigen's AngleAxis), to
// 1e-15 and 1e-14 m (a few roundings of coordinates of size 1 to 3).
TEST(XpbdWorld, PinPathIsTheRigidMotion) {
  PinMotion m;
  m.centre = Vec3d(1, 2, 3);
  m.velocity = Vec3d(0.5, 0, -0.25);
  m.angular_velocity = Vec3d(0, 0, 2.0);  // rad/s about z
  const Vec3d x0 = m.centre + Vec3d(0.3, 0, 0.1);
  for (double t : {0.0, 0.1, 0.75, 3.0}) {
    const Vec3d want = m.centre + m.velocity * t + Vec3d(0.3 * std::cos(2 * t), 0.3 * std::sin(2 * t), 0.1);
    EXPECT_LT((pin_path(m, x0, t) - want).norm(), 1e-14) << t;
    const Vec3d want_v = m.velocity + Vec3d(-0.6 * std::sin(2 * t), 0.6 * std::cos(2 * t), 0);
    EXPECT_LT((pin_path_velocity(m, x0, t) - want_v).norm(), 1e-14) << t;
  }
  m.angular_velocity = Vec3d(0.3, -1.1, 0.7);
  const Vec3d y0(-0.4, 0.9, 2.2);
  for (double t : {0.2, 1.3}) {
    const Eigen::AngleAxisd turn(m.angular_velocity.norm() * t, m.angular_velocity.normalized());
    const Vec3d want = m.centre + m.velocity * t + turn.toRotationMatrix() * (y0 - m.centre);
    EXPECT_LT((pin_path(m, y0, t) - want).norm(), 1e-14) << t;
    // The velocity is the path's derivative: against a central difference, whose error is the
    // third derivative's |ω|³ r times δ²/6 = 2.8 · 1.6 · 1e-8 / 6 ≈ 7.5e-9 m/s, plus rounding
    // 1e-16 / δ = 1e-12.
    const double d = 1e-4;
    const Vec3d fd = (pin_path(m, y0, t + d) - pin_path(m, y0, t - d)) / (2 * d);
    EXPECT_LT((pin_path_velocity(m, y0, t) - fd).norm(), 2e-8) << t;
  }
}

// The oscillation added to a path: A (sin(2π f t + φ) − sin φ), so the path starts at x(0), and its
// derivative 2π f A cos(2π f t + φ), on top of a moving, turning path (to 1e-15 m; and against a
// central difference, whose error is the third derivative's (2π f)³ |A| = 2e2 m/s³ times δ²/6,
// 3.3e-7 m/s, plus the turn's 7.5e-9 m/s).
TEST(XpbdWorld, PinPathOscillates) {
  PinMotion m;
  m.centre = Vec3d(1, 2, 3);
  m.velocity = Vec3d(0.5, 0, -0.25);
  m.angular_velocity = Vec3d(0.3, -1.1, 0.7);
  const Vec3d x0(-0.4, 0.9, 2.2);
  PinMotion shaken = m;
  shaken.amplitude = Vec3d(0.1, -0.05, 0.02);
  shaken.frequency = 2;
  shaken.phase = 0.7;
  EXPECT_LT((pin_path(shaken, x0, 0) - x0).norm(), 1e-15);
  for (double t : {0.1, 0.37, 1.3}) {
    const double a = 2 * kPi * 2 * t + 0.7;
    EXPECT_LT((pin_path(shaken, x0, t) - pin_path(m, x0, t) - shaken.amplitude * (std::sin(a) - std::sin(0.7))).norm(), 1e-15) << t;
    EXPECT_LT((pin_path_velocity(shaken, x0, t) - pin_path_velocity(m, x0, t) - shaken.amplitude * (4 * kPi * std::cos(a))).norm(),
              1e-14)
        << t;
    const double d = 1e-4;
    const Vec3d fd = (pin_path(shaken, x0, t + d) - pin_path(shaken, x0, t - d)) / (2 * d);
    EXPECT_LT((pin_path_velocity(shaken, x0, t) - fd).norm(), 1e-6) << t;
  }
}

// Pin groups: each group's vertices pinned; a group with a velocity or an angular velocity becomes
// a PinMotion about its centroid (or the centre given), its vertices starting at its path's
// velocity; a static group none.
TEST(XpbdWorld, MovingPinGroupsBecomePinMotions) {
  const std::string mesh = kBunny + ".node";
  const SoftBodyWorld w = build_world(parse_scene(R"({"bodies": [{"mesh": ")" + mesh + R"(", "velocity": [0, 0, 2], "pin": [
      {"vertices": [0, 1]},
      {"vertices": [2, 3], "velocity": [1, 0, 0]},
      {"vertices": [4], "box": {"min": [-1, 0.4, -1], "max": [1, 1, 1]}, "angular_velocity": [0, 3, 0]},
      {"vertices": [5], "angular_velocity": [0, 0, 1], "centre": [0, 0, 0]}]}]})",
                                                  "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 3u);
  for (std::size_t i : {0u, 1u}) {
    EXPECT_EQ(w.inv_mass[i], 0);
    EXPECT_EQ(w.v[i], Vec3d::Zero());
  }
  EXPECT_EQ(w.pin_motions[0].particles, (std::vector<int>{2, 3}));
  EXPECT_EQ(w.pin_motions[0].centre, (w.x[2] + w.x[3]) / 2);
  EXPECT_EQ(w.v[2], Vec3d(1, 0, 0));
  const PinMotion& spin = w.pin_motions[1];
  ASSERT_FALSE(spin.particles.empty());
  EXPECT_EQ(spin.particles.front(), 4);
  EXPECT_GT(spin.particles.size(), 1u) << "the box adds the vertices above y = 0.4";
  Vec3d c = Vec3d::Zero();
  for (int i : spin.particles) {
    const auto k = static_cast<std::size_t>(i);
    c += w.x[k];
    EXPECT_EQ(w.inv_mass[k], 0);
    EXPECT_LT((w.v[k] - Vec3d(0, 3, 0).cross(w.x[k] - spin.centre)).norm(), 1e-14);
  }
  EXPECT_LT((c / static_cast<double>(spin.particles.size()) - spin.centre).norm(), 1e-15);
  EXPECT_EQ(w.pin_motions[2].centre, Vec3d::Zero());
  EXPECT_LT((w.v[5] - Vec3d(-w.x[5].y(), w.x[5].x(), 0)).norm(), 1e-15);
  int held = 0;
  for (double wi : w.inv_mass) held += wi == 0;
  EXPECT_EQ(static_cast<std::size_t>(held), 5 + spin.particles.size());  // 0-3, the spinning group, 5
  for (std::size_t i = 6; i < w.x.size(); ++i)
    if (w.inv_mass[i] > 0) {
      EXPECT_EQ(w.v[i], Vec3d(0, 0, 2)) << i;
    }
}


// Found by MutatedKeyIsRefusedByNameOrGivesAFiniteWorld: a sound mesh placed where rounding
// flattens its tets was refused as "/bodies/0/mesh: tet 0 has rest volume 0", and a density that
// underflows the lumped masses as "vertex 0 is in no tet"; each now names the key to change.
TEST(XpbdWorld, PlacementAndDensityErrorsNameTheirKey) {
  auto pointer_of = [](const std::string& key, const std::string& value) {
    try {
      build_world(parse_scene(test::mutated_xpbd_scene(key, value), "s.json"));
    } catch (const InputError& e) {
      std::printf("%s = %s: %s\n", key.c_str(), value.c_str(), e.what());
      return e.pointer();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(pointer_of("/bodies/0/translate/1", "1e308"), "/bodies/0/translate");
  EXPECT_EQ(pointer_of("/bodies/0/scale", "1e-30"), "/bodies/0/scale");
  EXPECT_EQ(pointer_of("/bodies/0/scale", "1e-320"), "/bodies/0/scale");
  EXPECT_EQ(pointer_of("/bodies/0/density", "1e-320"), "/bodies/0/density");
  EXPECT_EQ(pointer_of("/bodies/0/density", "1e308"), "(accepted)") << "a large but finite mass is the float twin's to refuse";
}

namespace {
// Two positive tets (0, 1, 2, 3) and (1, 2, 3, 4), one on each side of their common face
// (1, 2, 3), vertex 4 at `far`, and whatever tets `more` adds: the InputError's message (its
// pointer checked), or "" when the mesh is taken.
std::string refusal_of_two_tets_and(const std::vector<std::array<int, 4>>& more, const Vec3d& far = Vec3d(1, 1, 1),
                                    const std::vector<Vec3d>& more_vertices = {}) {
  TetMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, far};
  for (const Vec3d& v : more_vertices) m.vertices.push_back(v);
  m.tets = {{0, 1, 2, 3}, {1, 2, 3, 4}};
  for (const auto& t : more) m.tets.push_back(t);
  Body b;
  b.mesh = "two.node";
  SoftBodyWorld w;
  try {
    add_body(w, m, b, "/bodies/0/mesh");
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/bodies/0/mesh");
    return e.what();
  }
  return "";
}
bool says(const std::string& message, const std::string& part) { return message.find(part) != std::string::npos; }
}  // namespace

// Found by fuzzing `softmarch simulate` with mutated meshes: a tet listed twice was taken, its mass
// counted twice and its faces dropped from the boundary surface (each then appeared three times
// or more), so body contacts tested vertices against a surface with holes. Refused now, as is a
// face in three tets; two tets on one side of a face are counted instead.
TEST(XpbdWorld, OverlappingTetsAreRefusedOrCounted) {
  EXPECT_EQ(refusal_of_two_tets_and({}), "");
  // The same tet twice, the second time in another order of the same orientation.
  const std::string twice = refusal_of_two_tets_and({{1, 0, 3, 2}});
  EXPECT_TRUE(says(twice, "tets 0 and 2 have the same four vertices; a tet mesh lists each tet once")) << twice;
  // A third tet on face (1, 2, 3), vertex 5 beyond it as vertex 4 is.
  const std::string three = refusal_of_two_tets_and({{1, 2, 3, 5}}, Vec3d(1, 1, 1), {Vec3d(2, 2, 2)});
  EXPECT_TRUE(says(three, "face (1, 2, 3) belongs to three tets or more")) << three;
  // Vertex 4 inside tet 0 and tet (2, 1, 3, 4), positive, on tet 0's side of face (1, 2, 3): taken
  // (the surface stays closed; public meshes have such pairs) and counted, for `simulate` to warn.
  TetMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.1, 0.1, 0.1}};
  m.tets = {{0, 1, 2, 3}, {2, 1, 3, 4}};
  Body b;
  b.mesh = "inside.node";
  SoftBodyWorld w;
  add_body(w, m, b, "/bodies/0/mesh");
  EXPECT_EQ(w.bodies[0].overlapping_pairs, 1);
  EXPECT_EQ(w.bodies[0].first_overlap, (std::array<int, 2>{0, 1}));
  EXPECT_EQ(w.bodies[0].first_overlap_face, (std::array<int, 3>{1, 2, 3}));
  SoftBodyWorld sound;
  m.tets = {{0, 1, 2, 3}};
  m.vertices.pop_back();
  add_body(sound, m, b, "/bodies/0/mesh");
  EXPECT_EQ(sound.bodies[0].overlapping_pairs, 0);
}

// Found by the same fuzzing: a mesh vertex at 1e300 m kept its tets' volumes finite (about 1e299
// m³), but its edges' rest lengths overflowed to inf, and the reference stepped the body to NaN
// energies with exit code 0. It was refused then for its edge (1, 4), whose length has no finite
// square; since the tets' rounding check (TetFlatWithinRoundingIsRefused), which comes first, it is
// refused for tet 1, a needle 1e300 m long and about 1 m wide, as is the same needle at 1e150 m,
// whose edge's square is a double: rounding a coordinate there moves by 1e134 m.
TEST(XpbdWorld, EdgeLengthBeyondDoublesIsRefused) {
  for (double at : {1e300, 1e150}) {
    const std::string far = refusal_of_two_tets_and({}, Vec3d(at, 1, 1));
    EXPECT_TRUE(says(far, "tet 1 (volume ")) << far;
    EXPECT_TRUE(says(far, "is flat within rounding")) << far;
    EXPECT_TRUE(says(far, "remesh it")) << far;
  }
  EXPECT_EQ(refusal_of_two_tets_and({}, Vec3d(1e3, 1, 1)), "");  // a needle 1000 m long is taken
}

// rounding_share_of_volume in closed form: the corner tet (0, e_x, e_y, e_z) moved by (0, 0, 10)
// has V = 1/6 and gradients −(1, 1, 1)/6, e_x/6, e_y/6, e_z/6 (1-norms 1/2 and three of 1/6), and
// its largest coordinate is X = 11, so the share is u · 11 · 1 / (1/6) = 66 u (u = 2⁻⁵³); a flat
// tet's is infinite. Scaling the tet about the origin leaves it unchanged (X, the gradients and V
// scale as s, s² and s³).
TEST(XpbdWorld, RoundingShareOfVolumeInClosedForm) {
  const double u = std::numeric_limits<double>::epsilon() / 2;
  const Vec3d o(0, 0, 10);
  EXPECT_NEAR(rounding_share_of_volume(o, o + Vec3d(1, 0, 0), o + Vec3d(0, 1, 0), o + Vec3d(0, 0, 1)) / u, 66, 1e-12);
  EXPECT_NEAR(rounding_share_of_volume(8.0 * o, 8.0 * (o + Vec3d(1, 0, 0)), 8.0 * (o + Vec3d(0, 1, 0)), 8.0 * (o + Vec3d(0, 0, 1))) / u,
              66, 1e-12);
  EXPECT_EQ(rounding_share_of_volume(o, o + Vec3d(1, 0, 0), o + Vec3d(0, 1, 0), o + Vec3d(1, 1, 0)),
            std::numeric_limits<double>::infinity());
  // The coarse bunny fixture where the benchmark drops it (1 m up): far from kRoundingShare.
  const TetMesh m = io::read_tetgen(kBunny);
  double worst = 0;
  for (const auto& t : m.tets) {
    Vec3d c[4];
    for (int k = 0; k < 4; ++k) c[k] = m.vertices[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])] + Vec3d(0, 1, 0);
    worst = std::max(worst, rounding_share_of_volume(c[0], c[1], c[2], c[3]));
  }
  std::printf("coarse bunny at 1 m: worst rounding share of a tet's volume %.3g\n", worst);
  EXPECT_LT(worst, 1e-11);
}

// Found by fuzzing `softmarch simulate` with hand-made meshes: a tet 1 m wide and 1e-20 m high at
// the origin was taken (its volume, 1.7e-21 m³, is positive), and once the body fell its edge of
// 1e-20 m was rounding: the reference reported an edge strain of 8.8e15 with exit code 0 and no
// word of why. A tet whose volume a rounding of its coordinates can move by more than 0.1% is now
// refused: for its shape (the mesh's pointer) or, where the same tet about its first corner would
// be taken, for where it is placed (translate). The corner tet at 1e13 m: 6 u · 1e13 = 6.66e-3.
TEST(XpbdWorld, TetFlatWithinRoundingIsRefused) {
  auto refusal = [](const std::vector<Vec3d>& v, const Vec3d& translate) {
    TetMesh m;
    m.vertices = v;
    m.tets = {{0, 1, 2, 3}};
    Body b;
    b.mesh = "thin.node";
    b.translate = translate;
    SoftBodyWorld w;
    try {
      add_body(w, m, b, "/bodies/0/mesh");
    } catch (const InputError& e) {
      return e.pointer() + ": " + e.what();
    }
    return std::string();
  };
  const std::vector<Vec3d> unit = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::string thin = refusal({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1e-20}}, Vec3d::Zero());
  EXPECT_TRUE(says(thin, "/bodies/0/mesh: thin.node: /bodies/0/mesh: tet 0 (volume 1.67e-21 m^3) is flat within rounding")) << thin;
  EXPECT_TRUE(says(thin, "remesh it")) << thin;
  EXPECT_EQ(refusal({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1e-11}}, Vec3d::Zero()), "");  // 2 u · 1e11 = 2.2e-5 of itself
  const std::string far = refusal(unit, Vec3d(1e13, 0, 0));
  EXPECT_TRUE(says(far, "/bodies/0/translate: ")) << far;
  EXPECT_TRUE(says(far, "at 1e+13 m from the origin can change its volume by 0.00666 of itself")) << far;
  EXPECT_TRUE(says(far, "place the body nearer the origin")) << far;
  EXPECT_EQ(refusal(unit, Vec3d(1e11, 0, 0)), "");
}

// Found by the same fuzzing: physics.dt 1e-300 s made h² 0, α / h² inf, and the reference's first
// sweep NaN (exit code 1, "numerical failure") where the input is what is wrong.
TEST(XpbdWorld, SubstepWhoseSquareIsNotANormalDoubleIsRefused) {
  auto pointer_of = [](const std::string& physics) {
    try {
      parse_scene(R"({"bodies": [{"mesh": "b.node"}], "physics": )" + physics + "}", "s.json");
    } catch (const InputError& e) {
      EXPECT_TRUE(says(e.what(), "outside the normal doubles")) << e.what();
      return e.pointer();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(pointer_of(R"({"dt": 1e-300})"), "/physics/dt");
  EXPECT_EQ(pointer_of(R"({"dt": 1e300})"), "/physics/dt");
  EXPECT_EQ(pointer_of(R"({"dt": 1e-150, "substeps": 100})"), "(accepted)");  // h² = 1e-304, a normal double
}

// Found by the same fuzzing: an edge_compliance of 1e-320 (a subnormal, whose stiffness 1 / α is
// inf) was taken, and the diagnostics' elastic energy C² / (2 α) was inf at rest.
TEST(XpbdWorld, ComplianceWithoutAFiniteStiffnessIsRefused) {
  for (const char* key : {"edge_compliance", "volume_compliance"}) {
    SCOPED_TRACE(key);
    const std::string scene = R"({"bodies": [{"mesh": "b.node", ")" + std::string(key) + R"(": 1e-320}]})";
    try {
      parse_scene(scene, "s.json");
      ADD_FAILURE() << "taken";
    } catch (const InputError& e) {
      EXPECT_EQ(e.pointer(), "/bodies/0/" + std::string(key));
      EXPECT_TRUE(says(e.what(), "stiffness 1 / compliance overflows a double")) << e.what();
    }
    EXPECT_NO_THROW(parse_scene(R"({"bodies": [{"mesh": "b.node", ")" + std::string(key) + R"(": 1e-300}]})", "s.json"));
    EXPECT_NO_THROW(parse_scene(R"({"bodies": [{"mesh": "b.node", ")" + std::string(key) + R"(": 0}]})", "s.json"));
  }
}

// Found by hand (`softmarch simulate` on extreme scenes): an edge or volume compliance of 1e308 m/N,
// a young_modulus of 1e-300 Pa (its pair's compliances 1 / (μ V0) and 1 / (λ' V0)) and an attach
// compliance of 1e308 were each taken, and every backend that took them stepped to NaN in frame 1
// (exit code 1): over h² they overflow a double, and the sweeps' α̃ λ is then inf · 0. Refused
// now, naming the key; 1e300 over h² = 2.8e-6 s² is 3.6e305, a double, and taken.
TEST(XpbdWorld, ComplianceOverTheSubstepSquaredMustBeADouble) {
  auto refusal = [](const std::string& scene) {
    try {
      build_world(parse_scene(scene, "s.json"));
    } catch (const InputError& e) {
      return e.pointer() + ": " + e.what();
    }
    return std::string("(accepted)");
  };
  for (const char* key : {"/bodies/0/edge_compliance", "/bodies/0/volume_compliance", "/bodies/1/attach/compliance"}) {
    const std::string no = refusal(test::mutated_attach_scene(key, "1e308"));
    EXPECT_EQ(no.rfind(std::string(key) + ": ", 0), 0u) << no;
    EXPECT_TRUE(says(no, "1e+308 m")) << no;
    EXPECT_TRUE(says(no, "over the substep squared (h = 0.00167 s) overflows a double")) << no;
    EXPECT_EQ(refusal(test::mutated_attach_scene(key, "1e300")), "(accepted)") << key;
  }
  const std::string soft = refusal(test::mutated_xpbd_scene("/bodies/0/young_modulus", "1e-300"));
  EXPECT_EQ(soft.rfind("/bodies/0/young_modulus: ", 0), 0u) << soft;
  EXPECT_TRUE(says(soft, "young_modulus 1e-300 Pa gives tet 0 (volume ")) << soft;
  EXPECT_EQ(refusal(test::mutated_xpbd_scene("/bodies/0/young_modulus", "1e-290")), "(accepted)");
}

// Found by the same fuzzing: the diagnostics' Neo-Hookean energy subtracted μ² / λ', which
// overflows from μ ≈ 1e154 Pa, so a body of young_modulus 1e300 had a NaN elastic energy at rest.
TEST(XpbdWorld, StiffNeoHookeanRestEnergyIsFinite) {
  Body b;
  b.mesh = kBunny;
  b.young_modulus = 1e300;
  b.poisson_ratio = 0.3;
  SoftBodyWorld w;
  add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
  SimState s;
  s.x = w.x;
  s.v = w.v;
  const FrameDiagnostics d = diagnose(w, s, 0, 0);
  EXPECT_TRUE(std::isfinite(d.elastic_energy)) << d.elastic_energy;
}

// A 2 × 2 × 1 block of Kuhn-split cubes (test::box_tets) with one to three of these mutations,
// the kinds `softmarch simulate` was fuzzed with: a tet corner renumbered to another vertex (a
// repeated vertex, an inversion, a duplicate or overlapping tet), a tet appended again in a
// rotated order, a tet's orientation swapped, a vertex moved to an extreme coordinate (1e300 m,
// 1e150 m) or onto another vertex. add_body must either refuse with an InputError naming the body,
// or give a world whose every number is finite, with no set of four vertices twice and no face in
// more than two tets (counted here independently).
RC_GTEST_PROP(XpbdWorld, MutatedMeshIsRefusedOrGivesASoundWorld, ()) {
  TetMesh m = test::box_tets(2, 2, 1, 0.1);
  const int mutations = *rc::gen::inRange(1, 4);
  for (int k = 0; k < mutations; ++k) {
    const auto t = static_cast<std::size_t>(*rc::gen::inRange<std::size_t>(0, m.tets.size()));
    const auto v = static_cast<std::size_t>(*rc::gen::inRange<std::size_t>(0, m.vertices.size()));
    const int corner = *rc::gen::inRange(0, 4);
    switch (*rc::gen::inRange(0, 6)) {
      case 0: m.tets[t][static_cast<std::size_t>(corner)] = static_cast<int>(v); RC_LOG() << "tet " << t << " corner " << corner << " -> " << v << "\n"; break;
      case 1: {
        const auto& q = m.tets[t];
        m.tets.push_back({q[1], q[2], q[0], q[3]});  // an even permutation: the same orientation
        RC_LOG() << "tet " << t << " appended again\n";
        break;
      }
      case 2: std::swap(m.tets[t][0], m.tets[t][1]); RC_LOG() << "tet " << t << " swapped\n"; break;
      case 3: m.vertices[v].x() = 1e300; RC_LOG() << "vertex " << v << " at 1e300\n"; break;
      case 4: m.vertices[v].x() = 1e150; RC_LOG() << "vertex " << v << " at 1e150\n"; break;
      default: {
        const auto u = static_cast<std::size_t>(*rc::gen::inRange<std::size_t>(0, m.vertices.size()));
        m.vertices[v] = m.vertices[u];
        RC_LOG() << "vertex " << v << " onto " << u << "\n";
      }
    }
  }
  Body b;
  b.mesh = "block.node";
  SoftBodyWorld w;
  try {
    add_body(w, m, b, "/bodies/0/mesh");
  } catch (const InputError& e) {
    RC_LOG() << "refused: " << e.what() << "\n";
    RC_ASSERT(e.pointer().rfind("/bodies/0", 0) == 0);
    RC_CLASSIFY(true, "refused");
    return;
  }
  RC_ASSERT(first_non_finite(w).empty());
  std::map<std::array<int, 4>, int> sets;
  std::map<std::array<int, 3>, int> faces;
  for (const auto& q : w.tets) {
    std::array<int, 4> s = q;
    std::sort(s.begin(), s.end());
    RC_ASSERT(++sets[s] == 1);
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f{};
      for (int j = 0, o = 0; j < 4; ++j)
        if (j != skip) f[static_cast<std::size_t>(o++)] = s[static_cast<std::size_t>(j)];
      RC_ASSERT(++faces[f] <= 2);
    }
  }
  RC_CLASSIFY(true, "taken");
}

// The scene's "attach": fixtures/scenes/bunny-glued.json ties the half-size bunny's vertices in a
// box over its head to the big bunny, each to the tet of the big bunny that holds it, the box's
// vertices outside the big bunny left free. Each attachment starts closed (its point is where its
// vertex is, to rounding), its weights sum to 1 and none is below −1e-9 (the vertex inside the
// tet, faces included); its tet is the big bunny's and its particle the small one's.
TEST(XpbdWorld, AttachGroupTiesTheBoxsVerticesInsideTheOtherBody) {
  const SoftBodyWorld w = build_world(load_scene(std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/scenes/bunny-glued.json"));
  ASSERT_EQ(w.bodies.size(), 2u);
  const SoftBodyRange &big = w.bodies[0], &small = w.bodies[1];
  int in_box = 0;
  for (int i = small.vertex_begin; i < small.vertex_end; ++i) in_box += w.x[static_cast<std::size_t>(i)].y() >= 0.72;
  EXPECT_GT(w.attachments.size(), 10u);
  EXPECT_LE(static_cast<int>(w.attachments.size()), in_box);
  for (const Attachment& a : w.attachments) {
    EXPECT_GE(a.particle, small.vertex_begin);
    EXPECT_LT(a.particle, small.vertex_end);
    double sum = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      EXPECT_GE(a.corner[k], big.vertex_begin);
      EXPECT_LT(a.corner[k], big.vertex_end);
      EXPECT_GE(a.weight[k], -1e-9);
      sum += a.weight[k];
    }
    EXPECT_NEAR(sum, 1, 1e-12);
    EXPECT_LT((attachment_point(a, w.x) - w.x[static_cast<std::size_t>(a.particle)]).norm(), 1e-12);
  }
  std::printf("bunny-glued: %zu of the %d vertices in the box attached\n", w.attachments.size(), in_box);
}

TEST(XpbdWorld, AttachErrorsNameTheirPointer) {
  const std::string mesh = kBunny + ".node";
  // Two bunnies: body 1 half size inside body 0's belly, so that its vertices lie in body 0.
  auto refusal = [&](const std::string& attach, const std::string& physics = "{}") -> std::pair<std::string, std::string> {
    try {
      build_world(parse_scene(R"({"bodies": [{"mesh": ")" + mesh + R"("}, {"mesh": ")" + mesh +
                                  R"(", "scale": 0.3, "attach": )" + attach + R"(}], "physics": )" + physics + "}",
                              "s.json"));
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "s.json") << e.what();
      return {e.pointer(), e.what()};
    }
    return {"(accepted)", ""};
  };
  auto expect = [&](const std::string& attach, const std::string& pointer, const std::string& says, const std::string& physics = "{}") {
    const auto [ptr, what] = refusal(attach, physics);
    EXPECT_EQ(ptr, pointer) << attach << ": " << what;
    EXPECT_NE(what.find(says), std::string::npos) << attach << ": " << what;
  };
  expect(R"({"to": 0, "vertices": [0, 1]})", "(accepted)", "");
  expect(R"({"to": 0, "box": {"min": [-1, -1, -1], "max": [1, 1, 1]}})", "(accepted)", "");
  expect(R"([{"to": 0, "vertices": [0]}, {"to": 0, "vertices": [1], "compliance": 1e-6}])", "(accepted)", "");
  expect(R"({"vertices": [0]})", "/bodies/1/attach", R"(give "to")");
  expect(R"({"to": 2, "vertices": [0]})", "/bodies/1/attach/to", "body 2 does not exist: the scene has 2 bodies");
  expect(R"({"to": 1, "vertices": [0]})", "/bodies/1/attach/to", "a body cannot be attached to itself");
  expect(R"({"to": -1, "vertices": [0]})", "/bodies/1/attach/to", "expected an integer in [0,");
  expect(R"({"to": 0})", "/bodies/1/attach", R"(give "vertices")");
  expect(R"({"to": 0, "vertices": [349]})", "/bodies/1/attach/vertices/0", "vertex 349 is out of range");
  expect(R"({"to": 0, "vertices": [3, 3]})", "/bodies/1/attach/vertices/1", "vertex 3 is attached twice");
  expect(R"([{"to": 0, "vertices": [3]}, {"to": 0, "vertices": [3]}])", "/bodies/1/attach/1", "vertex 3 is in two attach groups");
  expect(R"({"to": 0, "vertices": [0], "compliance": -1})", "/bodies/1/attach/compliance", "");
  expect(R"({"to": 0, "vertices": [0], "compliance": 1e-320})", "/bodies/1/attach/compliance", "overflows a double");
  expect(R"({"to": 0, "vertices": [0], "glue": 1})", "/bodies/1/attach/glue", "unknown key");
  expect(R"({"to": 0, "box": {"min": [5, 5, 5], "max": [6, 6, 6]}})", "/bodies/1/attach/box", "holds none of the body's 349 vertices");
  expect(R"([])", "/bodies/1/attach", "expected an attach group object or a non-empty array");
  expect(R"([{"to": 0, "vertices": [0]}, 3])", "/bodies/1/attach/1", "expected an attach group");
  expect(R"({"to": 0, "vertices": [0]})", "(accepted)", "", R"({"solver": "direct"})");  // three rows each of its system
  // Body 1 moved out of body 0: a listed vertex outside is refused, a box with none inside too.
  const std::string apart = R"(", "scale": 0.3, "translate": [3, 0, 0], "attach": )";
  auto apart_refusal = [&](const std::string& attach) -> std::pair<std::string, std::string> {
    try {
      build_world(parse_scene(R"({"bodies": [{"mesh": ")" + mesh + R"("}, {"mesh": ")" + mesh + apart + attach + "}]}", "s.json"));
    } catch (const InputError& e) {
      return {e.pointer(), e.what()};
    }
    return {"(accepted)", ""};
  };
  auto [p1, w1] = apart_refusal(R"({"to": 0, "vertices": [7]})");
  EXPECT_EQ(p1, "/bodies/1/attach") << w1;
  EXPECT_NE(w1.find("vertex 7, at (2.99902, 0.14922, -0.0415659)"), std::string::npos) << w1;
  EXPECT_NE(w1.find("lies in no tet of body 0"), std::string::npos) << w1;
  auto [p2, w2] = apart_refusal(R"({"to": 0, "box": {"min": [2, -1, -1], "max": [4, 1, 1]}})");
  EXPECT_EQ(p2, "/bodies/1/attach/box") << w2;
  EXPECT_NE(w2.find("none of the 349 vertices in the box lies inside body 0"), std::string::npos) << w2;
}
