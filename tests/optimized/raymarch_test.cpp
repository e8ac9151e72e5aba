// optimized/cpu/raymarch: the twin of reference/raymarch. Same image within the stated metric,
// bitwise the same for any thread count, pruning and relaxed stepping that change no hit, step
// caps reported, statistics consistent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "core/image_compare.h"
#include "core/render.h"
#include "core/scene.h"
#include "optimized/cpu/raymarch.h"
#include "reference/raymarch/raymarch.h"

using namespace softmarch;

namespace {

const char* kMixed = R"({
  "camera": {"eye": [0, 1.2, -4.5], "target": [0, -0.4, 0], "fov_y_deg": 40, "width": 96, "height": 54},
  "lights": [{"type": "directional", "direction": [-0.5, -1, 0.4], "intensity": 0.85, "shadow": "soft", "softness": 10},
             {"type": "point", "position": [2.5, 3, -2.5], "intensity": 0.3, "shadow": "hard"}],
  "render": {"max_distance": 30, "ambient_occlusion": true},
  "sdf": {"op": "union", "children": [
    {"shape": "plane", "normal": [0, 1, 0], "offset": -0.8, "material": {"color": [0.6, 0.6, 0.55]}},
    {"shape": "sphere", "radius": 0.5, "translate": [-1.4, -0.3, 0], "material": {"color": [0.9, 0.2, 0.2]}},
    {"op": "smooth_union", "k": 0.2, "translate": [0.3, -0.4, 0.2], "children": [
      {"shape": "box", "half_extents": [0.3, 0.3, 0.3], "material": {"color": [0.2, 0.7, 0.3]}},
      {"shape": "torus", "major_radius": 0.35, "minor_radius": 0.1, "translate": [0, 0.35, 0], "material": {"color": [0.2, 0.3, 0.9]}}]},
    {"op": "subtraction", "translate": [1.4, -0.4, 0], "children": [
      {"shape": "capped_cylinder", "radius": 0.35, "half_height": 0.4}, {"shape": "sphere", "radius": 0.3, "translate": [0, 0.4, 0]}]}
  ]}
})";

void expect_twins(const Scene& s, double color_fraction) {
  const RenderResult r = ref::render(s, s.camera, {});
  const RenderResult o = opt::make_optimized_renderer(s)->render(s.camera, {});
  const Image mask = interior_mask(r.depth, &o.depth);
  const ColorDiff c = compare_color(o.color, r.color, 5.0 / 255, &mask);
  EXPECT_LE(c.fraction_over, color_fraction) << c.over << " of " << c.pixels << " pixels, max " << c.max_abs * 255;
  const DepthDiff d = compare_depth(o.depth, r.depth, 20 * s.render.hit_epsilon + 2e-5, &mask);
  EXPECT_EQ(d.hit_miss, 0);
  EXPECT_LE(d.over, d.pixels / 1000) << "max |dt| " << d.max_abs;
  EXPECT_EQ(o.stats.rays, r.stats.rays);
  // Normals: 4e-3 rad (float taps over h, hit points ε apart), away from edges and creases.
  const Image smooth = smooth_mask(r.normal, mask);
  const NormalDiff n = compare_normals(o.normal, r.normal, 4e-3, &smooth);
  EXPECT_GT(n.pixels, 0);
  EXPECT_LE(n.over, n.pixels / 1000) << "max " << n.max_angle << " rad";
}

}  // namespace

TEST(OptimizedRender, TwinOfTheReferenceOnMixedShapesShadowsAndAo) {
  // Tolerances as fixtures/conformance/render (scripts/gen-render-cases.py): 5/255 on 99.9%.
  const Scene s = parse_scene(kMixed, "mixed");
  expect_twins(s, 0.001);
  Scene plain = s;
  plain.render.relaxed = false;
  expect_twins(plain, 0.001);
  Scene ss = s;
  ss.render.supersample = 2;
  ss.camera.width = 48;
  ss.camera.height = 27;
  expect_twins(ss, 0.001);
}

TEST(OptimizedRender, BitwiseTheSameForAnyThreadCount) {
  const Scene s = parse_scene(kMixed, "mixed");
  const auto r = opt::make_optimized_renderer(s);
  RenderOptions o1, o2, o8;
  o1.threads = 1;
  o2.threads = 2;
  o8.threads = 8;
  const RenderResult a = r->render(s.camera, o1), b = r->render(s.camera, o2), c = r->render(s.camera, o8);
  ASSERT_EQ(a.color.data.size(), b.color.data.size());
  EXPECT_EQ(std::memcmp(a.color.data.data(), b.color.data.data(), a.color.data.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.color.data.data(), c.color.data.data(), a.color.data.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.depth.data.data(), c.depth.data.data(), a.depth.data.size() * sizeof(float)), 0);
  EXPECT_EQ(a.stats.sdf_evaluations, c.stats.sdf_evaluations);
  EXPECT_EQ(a.stats.steps_histogram, c.stats.steps_histogram);
}

// Per-packet program pruning (SdfProgram::prune) on one object of many leaves: a box with 64
// spherical holes (a subtraction, so the BVH cannot split it). The same bits with and without it
// (colour, depth, normals: normals and shading use the full programs, and the march the pruned
// ones only inside the ball they hold in), and fewer primitive evaluations.
TEST(OptimizedRender, ProgramPruningChangesNoBitAndSavesEvaluations) {
  std::string sdf = R"({"op": "subtraction", "rotate_deg": [20, 30, 0], "children": [{"shape": "box", "half_extents": [1, 1, 1]}, {"op": "union", "children": [)";
  for (int i = 0; i < 64; ++i)
    sdf += (i ? ", " : "") + std::string(R"({"shape": "sphere", "radius": 0.2, "translate": [)") + std::to_string(-0.75 + 0.5 * (i % 4)) +
           ", " + std::to_string(-0.75 + 0.5 * ((i / 4) % 4)) + ", " + std::to_string(-0.75 + 0.5 * (i / 16)) + "]}";
  sdf += "]}]}";
  const Scene s = parse_scene(R"({"camera": {"eye": [0.6, 1.8, -4], "target": [0, 0, 0], "fov_y_deg": 40, "width": 96, "height": 54},
    "lights": [{"type": "directional", "direction": [-0.5, -1, 0.4], "intensity": 0.85, "shadow": "hard"}], "sdf": )" + sdf + "}", "cheese");
  const RenderResult on = opt::make_optimized_renderer(s)->render(s.camera, {});
  opt::OptimizedRaymarchOptions off_opts;
  off_opts.prune = false;
  const RenderResult off = opt::make_optimized_renderer(s, nullptr, off_opts)->render(s.camera, {});
  ASSERT_EQ(on.color.data.size(), off.color.data.size());
  EXPECT_EQ(std::memcmp(on.color.data.data(), off.color.data.data(), on.color.data.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(on.depth.data.data(), off.depth.data.data(), on.depth.data.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(on.normal.data.data(), off.normal.data.data(), on.normal.data.size() * sizeof(float)), 0);
  EXPECT_EQ(on.stats.steps_histogram, off.stats.steps_histogram);
  EXPECT_GT(on.stats.hits, 1000);
  EXPECT_LT(on.stats.sdf_evaluations * 4, off.stats.sdf_evaluations * 3);  // measured: 1.5x fewer at this size, 3x at 640x360
  std::printf("cheese: %lld primitive evaluations pruned, %lld without (%.1fx), %.2f ms vs %.2f ms\n",
              static_cast<long long>(on.stats.sdf_evaluations), static_cast<long long>(off.stats.sdf_evaluations),
              static_cast<double>(off.stats.sdf_evaluations) / static_cast<double>(on.stats.sdf_evaluations),
              1e3 * on.stats.seconds, 1e3 * off.stats.seconds);
  // And still the reference's twin.
  expect_twins(s, 0.001);
}

TEST(OptimizedRender, PruningKeepsEveryHitOfManySpheres) {
  // 300 spheres at 64×36: the reference evaluates all 300 at every step; the optimized one only
  // those its packet's BVH query returns. Same hits (depth within the twin metric), far fewer
  // evaluations.
  const Scene s = random_spheres_scene(300, 11, 64, 36);
  opt::RaymarchLayout layout;
  const auto r = opt::make_optimized_renderer(s, &layout);
  EXPECT_EQ(layout.objects, 300);
  EXPECT_EQ(layout.spheres, 300);
  EXPECT_EQ(layout.programs, 0);
  EXPECT_GT(layout.bvh_nodes, 100);
  const RenderResult o = r->render(s.camera, {});
  const RenderResult ref = ref::render(s, s.camera, {});
  const Image mask = interior_mask(ref.depth, &o.depth);
  const DepthDiff d = compare_depth(o.depth, ref.depth, 20 * s.render.hit_epsilon + 2e-5, &mask);
  EXPECT_EQ(d.hit_miss, 0);
  EXPECT_EQ(d.over, 0) << d.max_abs;
  EXPECT_LT(o.stats.sdf_evaluations * 50, ref.stats.sdf_evaluations);
}

TEST(OptimizedRender, RelaxedSteppingPaysOnLongMarchesAndFindsTheSameHits) {
  // Rays along a ground plane march far: over-relaxation takes fewer steps. (Rays that start at
  // a sphere's box entry do not gain: bench_render's BM_Sweep measures both; docs/raymarch.md.)
  Scene s = parse_scene(kMixed, "mixed");
  s.render.max_distance = 100;
  const RenderResult relaxed = opt::make_optimized_renderer(s)->render(s.camera, {});
  s.render.relaxed = false;
  const RenderResult plain = opt::make_optimized_renderer(s)->render(s.camera, {});
  EXPECT_LT(relaxed.stats.steps, plain.stats.steps);
  EXPECT_LE(relaxed.stats.capped, plain.stats.capped);
  const Image mask = interior_mask(relaxed.depth, &plain.depth);
  const DepthDiff d = compare_depth(relaxed.depth, plain.depth, s.render.hit_epsilon * 20 + 2e-5, &mask);
  EXPECT_EQ(d.hit_miss, 0);
  EXPECT_LE(d.over, d.pixels / 1000) << d.max_abs;
  // On spheres the relaxed scheme never skips a surface: the same hits as plain stepping.
  Scene sp = random_spheres_scene(200, 5, 80, 45);
  const RenderResult a = opt::make_optimized_renderer(sp)->render(sp.camera, {});
  sp.render.relaxed = false;
  const RenderResult b = opt::make_optimized_renderer(sp)->render(sp.camera, {});
  EXPECT_EQ(a.stats.hits, b.stats.hits);
  EXPECT_EQ(compare_depth(a.depth, b.depth, sp.render.hit_epsilon * 20).over, 0);
}

TEST(OptimizedRender, StepCapsAreReportedAndDrawnMagenta) {
  Scene s = parse_scene(kMixed, "mixed");
  s.render.max_steps = 3;
  const RenderResult o = opt::make_optimized_renderer(s)->render(s.camera, {});
  EXPECT_GT(o.stats.capped, 0);
  std::int64_t nan = 0, magenta = 0;
  for (int j = 0; j < o.depth.height; ++j)
    for (int i = 0; i < o.depth.width; ++i)
      if (std::isnan(o.depth.at(i, j))) {
        ++nan;
        magenta += o.color.at(i, j, 0) == 1.0f && o.color.at(i, j, 1) == 0.0f && o.color.at(i, j, 2) == 1.0f;
      }
  EXPECT_EQ(nan, o.stats.capped);
  EXPECT_EQ(magenta, nan);
  EXPECT_EQ(o.stats.hits + o.stats.misses + o.stats.capped + o.stats.started_inside, o.stats.rays);
  std::int64_t hist = 0;
  for (auto h : o.stats.steps_histogram) hist += h;
  EXPECT_EQ(hist, o.stats.rays);
}

TEST(OptimizedRender, NothingComputedThatTheSceneDoesNotNeed) {
  Scene s = parse_scene(kMixed, "mixed");
  for (Light& l : s.lights) l.shadow = Light::Shadow::None;
  s.render.ambient_occlusion = false;
  const RenderResult o = opt::make_optimized_renderer(s)->render(s.camera, {});
  EXPECT_EQ(o.stats.shadow_rays, 0);
  EXPECT_EQ(o.stats.ao_rays, 0);
  RenderOptions depth_only;
  depth_only.depth_only = true;
  const RenderResult d = opt::make_optimized_renderer(s)->render(s.camera, depth_only);
  EXPECT_LT(d.stats.sdf_evaluations, o.stats.sdf_evaluations);  // no normal taps
  EXPECT_EQ(d.depth.data, o.depth.data);
}

TEST(OptimizedRender, EmptyWorldAndCameraInside) {
  Scene s;
  s.camera.width = 9;
  s.camera.height = 5;
  RenderResult o = opt::make_optimized_renderer(s)->render(s.camera, {});
  EXPECT_EQ(o.stats.misses, 45);
  SdfNode big;
  big.kind = SdfKind::Sphere;
  big.radius = 50;
  s.sdf = big;
  o = opt::make_optimized_renderer(s)->render(s.camera, {});
  EXPECT_EQ(o.stats.started_inside, 45);
  for (float t : o.depth.data) EXPECT_EQ(t, 0.0f);
}
