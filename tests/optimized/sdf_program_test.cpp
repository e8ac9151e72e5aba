// The optimized SDF program against the reference: the same trees, float against double within
// the derived tolerance, and bitwise the same output for 1, 2 and 8 threads. Run in both builds:
// SIMD on (AVX2) and off (scalar fallback).
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>
#include <tbb/global_control.h>

#include <cstring>
#include <random>

#include "core/scene.h"
#include "optimized/cpu/sdf_program.h"
#include "reference/sdf/sdf.h"

using namespace softmarch;

namespace {

SdfNode every_node_tree() {
  return parse_sdf_json(R"({"op": "union", "children": [
    {"shape": "plane", "normal": [0, 1, 0.1], "offset": -1},
    {"op": "smooth_union", "k": 0.2, "translate": [0.5, 0, 0], "rotate_deg": [10, 20, 30], "scale": 1.2, "children": [
      {"shape": "box", "half_extents": [0.3, 0.2, 0.4]},
      {"shape": "torus", "major_radius": 0.5, "minor_radius": 0.15, "rotate_deg": [90, 0, 0]}]},
    {"op": "smooth_subtraction", "k": 0.1, "children": [
      {"shape": "round_box", "half_extents": [0.4, 0.4, 0.4], "radius": 0.1, "translate": [-1, 0, 0]},
      {"shape": "capsule", "a": [-1, -1, 0], "b": [-1, 1, 0], "radius": 0.15}]},
    {"op": "smooth_intersection", "k": 0.1, "translate": [0, 1, 0], "children": [
      {"shape": "capped_cylinder", "radius": 0.3, "half_height": 0.5}, {"shape": "capped_cone", "half_height": 0.4, "radius_bottom": 0.4, "radius_top": 0.1}]},
    {"op": "subtraction", "children": [{"shape": "ellipsoid", "radii": [0.5, 0.3, 0.2], "translate": [0, -1, 1]},
      {"shape": "octahedron", "size": 0.3, "translate": [0, -1, 1]}]},
    {"op": "intersection", "children": [{"shape": "sphere", "radius": 0.4, "translate": [1, 1, 1]}]},
    {"op": "round", "radius": 0.05, "children": [{"shape": "octahedron", "size": 0.3, "translate": [-1, 1, -1]}]},
    {"op": "onion", "thickness": 0.02, "children": [{"shape": "sphere", "radius": 0.3, "translate": [1, -1, -1]}]},
    {"op": "mask", "children": [{"shape": "torus", "major_radius": 0.4, "minor_radius": 0.1, "translate": [-1, -1, 1]},
      {"shape": "box", "half_extents": [0.3, 0.3, 0.3], "translate": [-0.8, -1, 1]}]},
    {"op": "clip", "normal": [1, 1, 0], "offset": 0.3, "children": [{"shape": "sphere", "radius": 0.3, "translate": [1, 0, -1]}]}]})",
                        "test", "");
}

std::vector<Vec3d> points(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-2, 2);
  std::vector<Vec3d> p(n);
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

}  // namespace

TEST(SdfProgram, MatchesTheReferenceOnEveryNodeKind) {
  const SdfNode tree = every_node_tree();
  const opt::SdfProgram prog(tree);
  const auto p = points(20001, 11);  // not a multiple of 8: the padded last batch is exercised
  std::vector<double> out(p.size());
  prog.distance(p, out);
  double worst = 0;
  for (std::size_t i = 0; i < p.size(); ++i) worst = std::max(worst, std::abs(out[i] - ref::distance(tree, p[i])));
  // float: query rounding 2^-24 |p| (|p| ≤ 3.5) + ~30 float operations × 2^-24 × 4 → < 1e-5; 3e-5 stated
  EXPECT_LT(worst, 3e-5) << "seed 11";
}

// The code relative to an origin (the soft bodies' float positions, optimized/cpu/xpbd.cpp): the
// every-node tree moved to T = (1000, 2000, −500) m and evaluated at points given relative to T
// agrees with the reference at the world points within the tolerance of the tree at the origin
// (3e-5: the translation T − origin is taken in double and rounded once). The plain program at the
// world points rounds them to float's step there (measured 6.5e-5 m off at 2000 m). The unmoved
// tree's root plane, its capsule and its clip read the query point with no transform above them,
// so their code reads the world point (world set) and still agrees; the first version redirected
// primitives only, and the clip, reading the point relative to the origin, was 0.18 m off.
TEST(SdfProgram, CodeRelativeToAnOriginKeepsTheLocalPrecision) {
  const Vec3d T(1000, 2000, -500);
  SdfNode moved;
  moved.kind = SdfKind::Union;
  moved.transform.translate = T;
  moved.children = {every_node_tree()};
  const auto p = points(4001, 13);
  for (const bool far : {true, false}) {
    const SdfNode tree = far ? moved : every_node_tree();
    const opt::SdfProgram prog(tree);
    const double o[3] = {far ? T.x() : 0.25, far ? T.y() : -0.5, far ? T.z() : 0.125};
    bool world = true;
    const std::vector<opt::Instr> code = prog.relative_to(o, &world);
    EXPECT_EQ(world, !far);
    double worst = 0, worst_plain = 0;
    for (std::size_t i = 0; i + 8 <= p.size(); i += 8) {
      alignas(32) float x[8], y[8], z[8], xw[8], yw[8], zw[8], d[8], dw[8];
      for (int l = 0; l < 8; ++l) {
        const Vec3d pw = p[i + static_cast<std::size_t>(l)] + Vec3d(o[0], o[1], o[2]);
        x[l] = static_cast<float>(p[i + static_cast<std::size_t>(l)].x());
        y[l] = static_cast<float>(p[i + static_cast<std::size_t>(l)].y());
        z[l] = static_cast<float>(p[i + static_cast<std::size_t>(l)].z());
        xw[l] = static_cast<float>(pw.x());
        yw[l] = static_cast<float>(pw.y());
        zw[l] = static_cast<float>(pw.z());
      }
      prog.distance8(code, x, y, z, xw, yw, zw, d);
      prog.distance8(xw, yw, zw, dw);
      for (int l = 0; l < 8; ++l) {
        const Vec3d pw = Vec3d(x[l], y[l], z[l]) + Vec3d(o[0], o[1], o[2]);
        const double truth = ref::distance(tree, pw);
        worst = std::max(worst, std::abs(double{d[l]} - truth));
        worst_plain = std::max(worst_plain, std::abs(double{dw[l]} - truth));
      }
    }
    std::printf("%s: worst |d - d_ref| %.3g relative to the origin, %.3g at world points\n", far ? "at 2000 m" : "at the origin",
                worst, worst_plain);
    EXPECT_LE(worst, 3e-5);
  }
}

TEST(SdfProgram, BitwiseIdenticalForAnyThreadCount) {
  const opt::SdfProgram prog(every_node_tree());
  const auto p = points(50000, 5);
  std::vector<std::vector<double>> outs;
  for (int threads : {1, 2, 8}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
    outs.emplace_back(p.size());
    prog.distance(p, outs.back());
  }
  EXPECT_EQ(0, std::memcmp(outs[0].data(), outs[1].data(), outs[0].size() * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(outs[0].data(), outs[2].data(), outs[0].size() * sizeof(double)));
}

TEST(SdfProgram, LanesGiveTheBitsOfTheScalarInterpreter) {
  // The 8-lane path (AVX2, or the scalar fallback when SIMD is off) against the same interpreter
  // instantiated for plain float, one point at a time (the code CUDA runs): every IEEE operation
  // used is correctly rounded and min/max/select follow one convention, so the bits must agree.
  const opt::SdfProgram prog(every_node_tree());
  const auto p = points(4096, 9);
  std::vector<double> lanes(p.size());
  prog.distance(p, lanes);
  std::vector<opt::Pt<float>> P(static_cast<std::size_t>(prog.point_registers()));
  std::vector<float> D(static_cast<std::size_t>(prog.distance_registers()));
  for (std::size_t i = 0; i < p.size(); ++i) {
    P[0] = {static_cast<float>(p[i].x()), static_cast<float>(p[i].y()), static_cast<float>(p[i].z())};
    opt::interpret<float, bool>(prog.code().data(), static_cast<int>(prog.code().size()), P.data(), D.data());
    const float scalar = D[static_cast<std::size_t>(prog.root())];
    ASSERT_EQ(static_cast<float>(lanes[i]), scalar) << "point " << i << " " << p[i].transpose() << " (seed 9)";
  }
}

RC_GTEST_PROP(SdfProgram, AgreesWithReferenceOnRandomPrimitives, ()) {
  SdfNode n;
  n.kind = static_cast<SdfKind>(*rc::gen::inRange(0, 10));
  n.radius = *rc::gen::inRange(5, 60) * 0.01;
  n.half_extents = Vec3d(*rc::gen::inRange(5, 60), *rc::gen::inRange(5, 60), *rc::gen::inRange(5, 60)) * 0.01;
  n.radius = std::min(n.radius, n.half_extents.minCoeff());
  n.major_radius = 0.6, n.minor_radius = 0.2, n.half_height = 0.4, n.radius_bottom = 0.3, n.radius_top = 0.1;
  n.radii = Vec3d(0.5, 0.2, 0.3), n.size = 0.4, n.b = Vec3d(0.2, 0.5, 0);
  const Vec3d p(*rc::gen::inRange(-1500, 1500) * 1e-3, *rc::gen::inRange(-1500, 1500) * 1e-3, *rc::gen::inRange(-1500, 1500) * 1e-3);
  const opt::SdfProgram prog(n);
  double out = 0;
  prog.distance(std::span<const Vec3d>(&p, 1), std::span<double>(&out, 1));
  RC_ASSERT(std::abs(out - ref::distance(n, p)) < 3e-5);
}

namespace {

// A box with 64 holes: one object (a subtraction), so the BVH cannot split it; a ball near one
// hole reaches few of the 64 spheres, and pruning drops the rest.
SdfNode cheese() {
  std::string s = R"({"op": "subtraction", "children": [{"shape": "box", "half_extents": [1, 1, 1]}, {"op": "union", "children": [)";
  for (int i = 0; i < 64; ++i) {
    const double x = -0.75 + 0.5 * (i % 4), y = -0.75 + 0.5 * ((i / 4) % 4), z = -0.75 + 0.5 * (i / 16);
    s += (i ? ", " : "") + std::string(R"({"shape": "sphere", "radius": 0.2, "translate": [)") + std::to_string(x) + ", " +
         std::to_string(y) + ", " + std::to_string(z) + "]}";
  }
  return parse_sdf_json(s + "]}]}", "cheese", "");
}

// Evaluates `code` (the program's or a pruning of it) at p, one float lane.
float run(const opt::SdfProgram& prog, const std::vector<opt::Instr>& code, const Vec3f& p) {
  std::vector<opt::Pt<float>> P(static_cast<std::size_t>(prog.point_registers()));
  std::vector<float> D(static_cast<std::size_t>(prog.distance_registers()));
  P[0] = {p.x(), p.y(), p.z()};
  opt::interpret<float, bool>(code.data(), static_cast<int>(code.size()), P.data(), D.data());
  return D[static_cast<std::size_t>(prog.root())];
}

}  // namespace

// Pruning (SdfProgram::prune) for random balls: at random points inside each ball the pruned
// program gives the bits of the full one, for the tree of every node kind (transforms, scales,
// smooth operators: only min/max prune) and for the cheese, where a small ball keeps few holes.
TEST(SdfProgram, PrunedProgramGivesTheSameBitsInsideItsBall) {
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f), r01(0.0f, 1.0f);
  for (const SdfNode& tree : {every_node_tree(), cheese()}) {
    const opt::SdfProgram prog(tree);
    int pruned = 0, balls = 0;
    double kept = 0;
    for (int b = 0; b < 300; ++b) {
      const float c[3] = {u(rng), u(rng), u(rng)};
      const float radius = 0.02f + 0.6f * r01(rng) * r01(rng);
      std::vector<opt::Instr> code;
      int leaves = 0;
      ++balls;
      if (!prog.prune(c, radius, &code, &leaves)) continue;
      ++pruned;
      kept += static_cast<double>(leaves) / prog.leaves();
      EXPECT_LT(code.size(), prog.code().size());
      for (int k = 0; k < 64; ++k) {
        // A point of the ball: a random direction, a random distance up to the radius.
        Vec3f d(u(rng), u(rng), u(rng));
        if (d.norm() == 0) continue;
        const Vec3f p = Vec3f(c[0], c[1], c[2]) + d.normalized() * (radius * r01(rng) * 0.999f);
        const float full = run(prog, prog.code(), p), part = run(prog, code, p);
        ASSERT_EQ(std::memcmp(&full, &part, sizeof full), 0)
            << "ball " << b << " centre " << c[0] << " " << c[1] << " " << c[2] << " radius " << radius << " point "
            << p.transpose() << ": " << full << " vs " << part << " (seed 2026)";
      }
    }
    EXPECT_GT(pruned, balls / 10);
    std::printf("pruning: %d of %d balls pruned, keeping %.1f%% of %d leaves on average\n", pruned, balls,
                100 * kept / std::max(pruned, 1), prog.leaves());
  }
  // The cheese seen by a ball of 5 cm around one hole's rim: at most the 8 holes around it remain.
  const opt::SdfProgram prog(cheese());
  const float c[3] = {-0.75f + 0.2f, -0.75f, -0.75f};
  std::vector<opt::Instr> code;
  int leaves = 0;
  ASSERT_TRUE(prog.prune(c, 0.05f, &code, &leaves));
  EXPECT_LE(leaves, 1 + 8);
}
