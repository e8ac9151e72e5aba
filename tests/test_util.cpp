#include "test_util.h"

#include "core/io/formats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>

#include <nlohmann/json.hpp>
#include <rapidcheck.h>

namespace softmarch::test {

TempDir::TempDir() {
  std::random_device rd;
  dir_ = std::filesystem::temp_directory_path() / ("softmarch-test-" + std::to_string(rd()) + std::to_string(rd()));
  std::filesystem::create_directories(dir_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& content) const {
  const std::string p = path(name);
  std::ofstream(p, std::ios::binary) << content;
  return p;
}

std::string shared_dir() {
  const std::string d = SOFTMARCH_SHARED_DIR;
  return std::filesystem::is_directory(d) ? d : std::string();
}

TetMesh box_tets(int nx, int ny, int nz, double cell) { return grid_tet_mesh(nx, ny, nz, cell); }

double neo_hookean_bar_sag(int layers, double cell, double density, double mu) {
  const double L = layers * cell;
  double sag = 0;
  for (int e = 0; e < layers; ++e) {
    const double load = density * 9.81 * (L - (e + 0.5) * cell);  // g as the tests and physics.gravity
    double lo = 1, hi = 2;
    for (int it = 0; it < 200; ++it) {
      const double s = 0.5 * (lo + hi);
      (mu * (s - (2 * s - 1) / (s * s * s)) < load ? lo : hi) = s;
    }
    sag += cell * (0.5 * (lo + hi) - 1);
  }
  return sag;
}

double bar_sag(const SoftBodyWorld& w, const std::vector<Vec3d>& x, double L) {
  double bottom = 0;
  int corners = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i)
    if (w.x[i].y() == -L) {
      bottom += x[i].y();
      ++corners;
    }
  return -bottom / corners - L;
}


SoftBodyWorld chain_world(int n, double m, double l0, double alpha) {
  SoftBodyWorld w;
  for (int i = 0; i <= n; ++i) {
    w.x.emplace_back(0, -i * l0, 0);
    w.v.emplace_back(0, 0, 0);
    w.inv_mass.push_back(i == 0 ? 0.0 : 1.0 / m);
  }
  for (int i = 0; i < n; ++i) {
    w.edges.push_back({i, i + 1});
    w.edge_rest.push_back(l0);
    w.edge_compliance.push_back(alpha);
  }
  return w;
}

SoftBodyWorld hanging_neo_hookean_bar(int layers, double cell, double young_modulus, double poisson_ratio) {
  Body b;
  b.mesh = "bar";
  b.density = 1000;
  b.young_modulus = young_modulus;
  b.poisson_ratio = poisson_ratio;
  SoftBodyWorld w;
  add_body(w, box_tets(1, layers, 1, cell), b, "/bodies/0");
  for (std::size_t i = 0; i < w.x.size(); ++i)
    if (w.x[i].y() == 0) w.inv_mass[i] = 0;  // the top face pinned
  return w;
}

SoftBodyWorld released_neo_hookean_world(bool bar, double young_modulus, int substeps) {
  SoftBodyWorld w;
  if (bar) {
    w = hanging_neo_hookean_bar(10, 0.1, young_modulus, 0.3);
  } else {
    Body b;
    b.density = 1000;
    b.young_modulus = young_modulus;
    b.poisson_ratio = 0.3;
    b.mesh = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";
    const TetMesh bunny = io::read_tetgen(b.mesh);
    double ymin = std::numeric_limits<double>::infinity();
    for (const auto& p : bunny.vertices) ymin = std::min(ymin, p.y());
    b.translate = Vec3d(0, 0.1 - ymin, 0);
    w.physics.ground_height = 0;
    add_body(w, bunny, b, "/bodies/0");
  }
  w.physics.substeps = substeps;
  w.physics.damping = 0;
  return w;
}

double free_mass_height(const SoftBodyWorld& w, const std::vector<Vec3d>& x) {
  double y = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (w.inv_mass[i] > 0) y += x[i].y() / w.inv_mass[i];
  return y;
}

SoftBodyWorld block_on_slab_world(double tan_theta, int substeps) {
  const double theta = std::atan(tan_theta);
  SoftBodyWorld w;
  w.physics.gravity = 9.81 * Vec3d(std::sin(theta), -std::cos(theta), 0);
  w.physics.body_contacts = true;
  w.physics.substeps = substeps;
  Body slab;
  slab.mesh = "slab";
  slab.static_friction = 0.5;
  slab.dynamic_friction = 0.3;
  add_body(w, box_tets(8, 1, 4, 0.1), slab, "/bodies/0");
  for (int i = w.bodies[0].vertex_begin; i < w.bodies[0].vertex_end; ++i) w.inv_mass[static_cast<std::size_t>(i)] = 0;
  Body block = slab;
  block.mesh = "block";
  block.translate = Vec3d(0.05, 0.1, 0.15);  // resting on the slab's top, y = 0
  add_body(w, box_tets(1, 1, 1, 0.1), block, "/bodies/1");
  return w;
}

SoftBodyWorld crossed_bars_world(double gap, double speed) {
  SoftBodyWorld w;
  w.physics.gravity = Vec3d::Zero();
  w.physics.body_contacts = true;
  Body lower;
  lower.mesh = "lower";
  lower.rotate_deg = Vec3d(45, 0, 0);  // the edge through the origin on top, the bar below it
  add_body(w, box_tets(5, 1, 1, 0.1), lower, "/bodies/0");
  for (int i = w.bodies[0].vertex_begin; i < w.bodies[0].vertex_end; ++i) w.inv_mass[static_cast<std::size_t>(i)] = 0;
  Body upper;
  upper.mesh = "upper";
  upper.rotate_deg = Vec3d(0, 0, 135);  // the edge through the origin at the bottom, the bar above it
  upper.translate = Vec3d(0.25, gap, -0.25);
  upper.velocity = Vec3d(0, -speed, 0);
  add_body(w, box_tets(1, 1, 5, 0.1), upper, "/bodies/1");
  return w;
}

void expect_block_slide_follows_coulomb(const std::function<double(double)>& slide, double h, const std::string& label) {
  const double t = 0.5, g = 9.81;
  for (double tan_theta : {0.7, 1.0}) {
    const auto [lo, hi] = coulomb_slide(std::atan(tan_theta), 0.3, t, h);
    const double s = slide(tan_theta);
    EXPECT_GE(s, lo) << label << ", tan θ " << tan_theta;
    EXPECT_LE(s, hi) << label << ", tan θ " << tan_theta;
    std::printf("%s, tan θ %.1f: slid %.5f m, Coulomb %.5f, single particle %.5f\n", label.c_str(), tan_theta, s, lo, hi);
  }
  const double theta = std::atan(0.4);
  const double kinetic = 0.5 * g * (std::sin(theta) - 0.3 * std::cos(theta)) * t * t;
  const double frictionless = 0.5 * g * std::sin(theta) * t * t;
  const double s = slide(0.4);
  EXPECT_LE(s, kinetic * 1.01) << label;
  EXPECT_LT(s, 0.5 * frictionless) << label;
  std::printf("%s, tan θ 0.4 (below μ_s): slid %.5f m (μ_d alone %.5f, frictionless %.5f)\n", label.c_str(), s, kinetic,
              frictionless);
}

SoftBodyWorld particle_on_incline_world(double theta, double mu_s, double mu_d) {
  SoftBodyWorld w;
  w.x = {Vec3d::Zero()};
  w.v = {Vec3d::Zero()};
  w.inv_mass = {1.0};
  SoftBodyRange r;
  r.vertex_end = 1;
  r.static_friction = mu_s;
  r.dynamic_friction = mu_d;
  w.bodies.push_back(r);
  SdfNode plane;
  plane.kind = SdfKind::Plane;
  plane.normal = Vec3d(-std::sin(theta), std::cos(theta), 0);
  w.sdf = plane;
  return w;
}

SoftBodyWorld normal_step_in_free_space(SoftBodyWorld w, const SimState& s) {
  w.x = s.x;
  w.v = s.v;
  w.physics.dt = 1.0 / 60;
  w.physics.damping = 2;
  w.physics.gravity = Vec3d::Zero();
  w.physics.ground_height.reset();
  return w;
}

CoulombSlide coulomb_slide(double theta, double mu_d, double t, double h) {
  const double g = 9.81;
  const double a = g * (std::sin(theta) - mu_d * std::cos(theta));
  return {0.5 * a * t * t, 0.5 * a * t * (t - h) + g * std::sin(theta) * h * t};
}

double sweeps_slide_floor(double theta, double mu_s, double mu_d, double t, double h) {
  const double g = 9.81, a = g * (std::sin(theta) - mu_d * std::cos(theta));
  const double late = std::ceil((mu_s - mu_d) / (std::tan(theta) - mu_s) - 1e-9);  // not 2 for 0.2 / 0.19999…
  const double K = std::round(t / h) - late;
  return K > 0 ? 0.5 * a * h * h * K * (K + 1) : 0.0;
}

void expect_slide_inside_the_sweeps_bracket(const std::function<double(double, int)>& slide, const std::string& label) {
  const double t = 0.5, h = 1.0 / 600;
  for (double tan_theta : {0.7, 1.0}) {
    const double theta = std::atan(tan_theta);
    const double lo = sweeps_slide_floor(theta, 0.5, 0.3, t, h), hi = coulomb_slide(theta, 0.3, t, h).discrete;
    for (int iterations : {1, 4, 16}) {
      const double s = slide(tan_theta, iterations);
      EXPECT_GE(s, lo) << label << ", tan " << tan_theta << ", " << iterations << " iterations";
      EXPECT_LE(s, hi) << label << ", tan " << tan_theta << ", " << iterations << " iterations";
      std::printf("%s, tan %.1f, 10 × %d: slid %.5f m in 0.5 s, bracket [%.5f, %.5f]\n", label.c_str(), tan_theta, iterations, s,
                  lo, hi);
    }
  }
}

double mean_x(const std::vector<Vec3d>& x) {
  double c = 0;
  for (const auto& p : x) c += p.x() / static_cast<double>(x.size());
  return c;
}

double mean_x(const std::vector<Vec3d>& x, const SoftBodyRange& body) {
  const int b0 = body.vertex_begin, b1 = body.vertex_end;
  double c = 0;
  for (int i = b0; i < b1; ++i) c += x[static_cast<std::size_t>(i)].x() / (b1 - b0);
  return c;
}

std::string mutated_xpbd_scene(const std::string& key, const std::string& value) {
  nlohmann::json scene = nlohmann::json::parse(R"({
    "bodies": [{"mesh": "", "translate": [0, 1, 0], "rotate_deg": [0, 30, 0], "scale": 1, "velocity": [0, 0, 0],
                "density": 1000, "edge_compliance": 1e-6, "volume_compliance": 0,
                "friction": {"static": 0.5, "dynamic": 0.3}, "young_modulus": 1e5, "poisson_ratio": 0.3,
                "pin": {"vertices": [0], "velocity": [0, 0, 0.1], "angular_velocity": [0, 0.5, 0], "centre": [0, 1, 0],
                        "oscillation": {"amplitude": [0.01, 0, 0], "frequency": 1, "phase_deg": 0}}}],
    "physics": {"dt": 0.016666666666666666, "substeps": 10, "iterations": 1, "gravity": [0, -9.81, 0],
                "ground": {"height": 0}, "damping": 0.1, "sleep": {"speed": 0.01, "frames": 30},
                "body_contacts": false, "edge_contacts": true, "solver": "gauss_seidel"}})");
  scene["bodies"][0]["mesh"] = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse.node";
  scene[nlohmann::json::json_pointer(key)] = nlohmann::json::parse(value);
  return scene.dump();
}

const std::vector<std::string>& xpbd_scene_keys() {
  static const std::vector<std::string> keys = {
      "/bodies/0/translate",       "/bodies/0/rotate_deg",        "/bodies/0/scale",         "/bodies/0/velocity",
      "/bodies/0/density",         "/bodies/0/edge_compliance",   "/bodies/0/volume_compliance",
      "/bodies/0/friction/static", "/bodies/0/friction/dynamic",  "/bodies/0/young_modulus", "/bodies/0/poisson_ratio",
      "/bodies/0/translate/1",     "/bodies/0/velocity/0",        "/physics/dt",             "/physics/substeps",
      "/physics/iterations",       "/physics/gravity",            "/physics/gravity/1",      "/physics/ground/height",
      "/physics/damping",          "/physics/sleep/speed",        "/physics/sleep/frames",   "/physics/body_contacts",
      "/physics/edge_contacts",    "/physics/solver",             "/bodies/0/pin",           "/bodies/0/pin/vertices",
      "/bodies/0/pin/vertices/0",  "/bodies/0/pin/velocity",      "/bodies/0/pin/velocity/0", "/bodies/0/pin/angular_velocity",
      "/bodies/0/pin/angular_velocity/1", "/bodies/0/pin/centre",  "/bodies/0/pin/centre/0",
      "/bodies/0/pin/oscillation", "/bodies/0/pin/oscillation/amplitude", "/bodies/0/pin/oscillation/amplitude/0",
      "/bodies/0/pin/oscillation/frequency", "/bodies/0/pin/oscillation/phase_deg"};
  return keys;
}

std::string mutated_keyframe_scene(const std::string& key, const std::string& value) {
  nlohmann::json scene = nlohmann::json::parse(R"({
    "bodies": [{"mesh": "", "translate": [0, 1, 0], "edge_compliance": 1e-6, "volume_compliance": 0,
                "pin": {"vertices": [0], "centre": [0, 1, 0], "interpolation": "smooth",
                        "keyframes": [{"time": 0.5, "translate": [0, 0.1, 0], "rotate_deg": [0, 30, 0]},
                                      {"time": 1.5, "translate": [0.2, 0.1, 0], "rotate_deg": [10, 90, 0]}]}}],
    "physics": {"dt": 0.016666666666666666, "substeps": 10, "ground": {"height": 0}}})");
  scene["bodies"][0]["mesh"] = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse.node";
  scene[nlohmann::json::json_pointer(key)] = nlohmann::json::parse(value);
  return scene.dump();
}

const std::vector<std::string>& keyframe_scene_keys() {
  static const std::vector<std::string> keys = {
      "/bodies/0/pin/keyframes",          "/bodies/0/pin/keyframes/0",           "/bodies/0/pin/keyframes/1",
      "/bodies/0/pin/keyframes/0/time",   "/bodies/0/pin/keyframes/1/time",      "/bodies/0/pin/keyframes/0/translate",
      "/bodies/0/pin/keyframes/0/translate/1", "/bodies/0/pin/keyframes/1/translate/0", "/bodies/0/pin/keyframes/0/rotate_deg",
      "/bodies/0/pin/keyframes/1/rotate_deg/1", "/bodies/0/pin/centre",         "/bodies/0/pin/centre/1",
      "/bodies/0/pin/velocity",           "/bodies/0/pin/interpolation",          "/physics/dt",
      "/physics/substeps"};
  return keys;
}

std::string mutated_attach_scene(const std::string& key, const std::string& value) {
  nlohmann::json scene = nlohmann::json::parse(R"({
    "bodies": [{"mesh": "", "translate": [0, 1, 0], "edge_compliance": 1e-6, "volume_compliance": 0, "pin": [5]},
               {"mesh": "", "translate": [0, 1, 0], "scale": 0.3, "edge_compliance": 1e-6,
                "attach": {"to": 0, "vertices": [0, 1], "box": {"min": [-0.1, 1, -0.1], "max": [0.1, 1.2, 0.1]},
                           "compliance": 1e-7}}],
    "physics": {"dt": 0.016666666666666666, "substeps": 10, "ground": {"height": 0}, "body_contacts": true}})");
  for (auto& b : scene["bodies"]) b["mesh"] = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse.node";
  scene[nlohmann::json::json_pointer(key)] = nlohmann::json::parse(value);
  return scene.dump();
}

const std::vector<std::string>& attach_scene_keys() {
  static const std::vector<std::string> keys = {
      "/bodies/1/attach",           "/bodies/1/attach/to",         "/bodies/1/attach/vertices", "/bodies/1/attach/vertices/0",
      "/bodies/1/attach/box",       "/bodies/1/attach/box/min",    "/bodies/1/attach/box/max/1", "/bodies/1/attach/compliance",
      "/bodies/1/scale",            "/bodies/1/translate/0",       "/bodies/0/scale",           "/bodies/0/pin",
      "/physics/solver",            "/physics/body_contacts",      "/physics/substeps"};
  return keys;
}

const std::vector<std::string>& xpbd_scene_values() {
  static const std::vector<std::string> values = {"null",   "true",  "\"x\"",   "-1",      "0",     "1",        "-1e308",
                                                  "1e308",  "1e-320", "0.5",    "2.5",     "[]",    "{}",       "[1, 2]",
                                                  "[1e308, 1e308, 1e308]", "[\"a\", 0, 0]", "1e20", "-1e20", "100000000000",
                                                  "1e-30",  "\"direct\""};
  return values;
}

int pick(int lo, int hi) { return *rc::gen::resize(100, rc::gen::inRange(lo, hi)); }
bool coin() { return *rc::gen::element(false, true); }


// One random body: a block of nx × ny × nz Kuhn-split cubes of side 5–20 cm, each vertex jittered
// by up to 15% of the cell before the rest state is taken (so it starts at rest shape), turned,
// with a velocity, a density, compliances and friction drawn at random.
namespace {
void add_random_body(SoftBodyWorld& w, int k, double x0, double y0, int max_cubes, std::mt19937& rng) {
  const int nx = pick(1, max_cubes + 1), ny = pick(1, max_cubes + 1), nz = pick(1, max_cubes + 1);
  const double cell = pick(5, 21) * 0.01;
  const double jitter = pick(0, 16) * 0.01 * cell;
  TetMesh m = grid_tet_mesh(nx, ny, nz, cell);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Vec3d& v : m.vertices) v += jitter * Vec3d{u(rng), u(rng), u(rng)};
  Body b;
  b.mesh = "block " + std::to_string(k);
  b.translate = Vec3d(x0, y0, 0);
  b.rotate_deg = Vec3d{double(pick(0, 360)), double(pick(0, 360)), double(pick(0, 360))};  // braces: drawn x, y, z
  b.velocity = Vec3d{pick(-20, 21) * 0.1, pick(-20, 21) * 0.1, pick(-20, 21) * 0.1};
  b.density = *rc::gen::element(100.0, 1000.0, 5000.0);
  b.edge_compliance = *rc::gen::element(0.0, 1e-6, 1e-3);
  b.volume_compliance = *rc::gen::element(-1.0, 0.0, 1e-8, 1e-5);
  if (pick(0, 4) == 0) {
    b.young_modulus = *rc::gen::element(1e4, 1e5);
    b.poisson_ratio = *rc::gen::element(0.0, 0.3, 0.45);
  }
  if (coin()) {
    b.static_friction = *rc::gen::element(0.3, 0.5, 1.0);
    b.dynamic_friction = 0.6 * b.static_friction;
  }
  add_body(w, m, b, "/bodies/" + std::to_string(k));
}

}  // namespace

// A random world as `c` allows. Per particle: pinned with probability 1/20 (inverse mass 0) and a
// velocity perturbation of up to 0.2 m/s, so that the constraints have work from the first substep.
SoftBodyWorld random_world(const RandomWorld& c) {
  std::mt19937 rng(*rc::gen::resize(100, rc::gen::arbitrary<std::uint32_t>()));
  SoftBodyWorld w;
  w.physics.substeps = pick(1, 11);
  w.physics.iterations = pick(1, 4);
  w.physics.damping = *rc::gen::element(0.0, 0.5, 5.0);
  if (!c.gravity) w.physics.gravity = Vec3d::Zero();
  if (c.ground) w.physics.ground_height = 0.0;
  w.physics.body_contacts = c.body_contacts;
  if (c.body_contacts) w.physics.edge_contacts = coin();
  if (c.sleep) {
    w.physics.sleep_speed = 0.05;
    w.physics.sleep_frames = 3;
  }
  const int n = pick(1, c.max_bodies + 1);
  for (int k = 0; k < n; ++k) add_random_body(w, k, k * c.spacing, 0.15 + 0.05 * k, c.max_cubes, rng);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pin(0, 19);
  for (std::size_t i = 0; i < w.x.size(); ++i) {
    if (c.pins && pin(rng) == 0) {
      w.inv_mass[i] = 0;
      w.v[i] = Vec3d::Zero();
    } else {
      w.v[i] += 0.2 * Vec3d{u(rng), u(rng), u(rng)};
    }
  }
  if (c.sdf) {
    // A union of objects along the bodies' path: a sphere (closed form), a box and a capsule
    // (programs), a tilted plane (closed form), each present or not; culling sees several parts.
    SdfNode root;
    root.kind = SdfKind::Union;
    if (coin()) {
      SdfNode s;
      s.kind = SdfKind::Sphere;
      s.radius = pick(10, 40) * 0.01;
      s.transform.translate = Vec3d(pick(0, 30) * 0.1, -0.1, 0.1);  // one draw: any order
      root.children.push_back(s);
    }
    if (coin()) {
      SdfNode s;
      s.kind = SdfKind::Box;
      s.half_extents = Vec3d(0.4, 0.05, 0.4);
      s.transform.translate = Vec3d(pick(0, 30) * 0.1, 0.05, 0);
      s.transform.rotate_deg = Vec3d{0.0, double(pick(0, 90)), double(pick(-20, 21))};
      root.children.push_back(s);
    }
    if (coin()) {
      SdfNode s;
      s.kind = SdfKind::Capsule;
      s.a = Vec3d(-1, 0.1, 0.2);
      s.b = Vec3d(3, 0.0, -0.2);
      s.radius = 0.08;
      root.children.push_back(s);
    }
    if (coin()) {
      SdfNode s;
      s.kind = SdfKind::Plane;
      const double t = pick(-30, 31) * (M_PI / 180);
      s.normal = Vec3d(std::sin(t), std::cos(t), 0);
      s.offset = -0.3;
      root.children.push_back(s);
    }
    if (!root.children.empty()) w.sdf = root;
  }
  return w;
}


void stress_start(SoftBodyWorld& w, int start) {
  for (const SoftBodyRange& b : w.bodies) {
    Vec3d centre = Vec3d::Zero();
    for (int i = b.vertex_begin; i < b.vertex_end; ++i) centre += w.x[static_cast<std::size_t>(i)];
    centre /= b.vertex_end - b.vertex_begin;
    for (int i = b.vertex_begin; i < b.vertex_end; ++i) {
      Vec3d& x = w.x[static_cast<std::size_t>(i)];
      if (start == 1) x.x() = 2 * centre.x() - x.x();
      if (start == 2) x.y() = centre.y();
      if (start == 3) x = centre;
    }
  }
}

}  // namespace softmarch::test
