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
