// core/render.h and core/image_compare.h: the camera model, the shading equation, statistics,
// downsampling, the comparison metrics; and the render keys of the scene format.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/error.h"
#include "core/image_compare.h"
#include "core/render.h"
#include "core/scene.h"

using namespace softmarch;

TEST(Camera, MatchesTheIssueFormulaAndIsOrthonormal) {
  Camera c;
  c.eye = {1, 2, -3};
  c.target = {0.5, 0.1, 2};
  c.up = {0.1, 1, 0};
  c.fov_y_deg = 50;
  c.width = 17;
  c.height = 9;
  const CameraFrame fr(c);
  EXPECT_NEAR(fr.f.dot(fr.r), 0, 1e-15);
  EXPECT_NEAR(fr.f.dot(fr.u), 0, 1e-15);
  EXPECT_NEAR(fr.r.dot(fr.u), 0, 1e-15);
  EXPECT_NEAR(fr.r.cross(fr.u).dot(-fr.f), 1, 1e-15);  // right-handed: r × u = −f (gluLookAt)
  const double th = std::tan(50 * kPi / 360);
  for (int j = 0; j < 9; ++j)
    for (int i = 0; i < 17; ++i) {
      const Vec3d want = (fr.f + ((2 * (i + 0.5) / 17 - 1) * th * 17.0 / 9) * fr.r + ((1 - 2 * (j + 0.5) / 9) * th) * fr.u).normalized();
      EXPECT_LT((fr.direction(i + 0.5, j + 0.5) - want).norm(), 1e-15) << i << "," << j;
    }
  // The centre pixel of an odd image looks straight at the target.
  EXPECT_LT((fr.direction(8.5, 4.5) - (c.target - c.eye).normalized()).norm(), 1e-15);
  // Row 0 is the top: its rays point more up than the bottom row's.
  EXPECT_GT(fr.direction(8.5, 0.5).dot(fr.u), fr.direction(8.5, 8.5).dot(fr.u));
}

TEST(Shade, LambertBlinnPhongAmbientAndShadowTerms) {
  Scene s;
  s.render.ambient = 0.1;
  s.render.specular = 0.5;
  s.render.shininess = 8;
  Light l;
  l.direction = Vec3d(0, -1, 0);
  l.intensity = 2;
  l.color = {1, 0.5, 0.25};
  s.lights = {l};
  ShadePoint sp{Vec3d::Zero(), Vec3d::UnitY(), Vec3d(0, -1, 0), Vec3d(0.5, 0.5, 0.5), 1.0};
  // n = l̂ and view = −n: n·l̂ = 1, ĥ = n, so c = albedo (ambient + I c) + ks I c.
  Vec3d c = shade(sp, s, {1.0});
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(c[k], 0.5 * (0.1 + 2 * l.color[k]) + 0.5 * 2 * l.color[k], 1e-15);
  // Shadowed: ambient only. Facing away: ambient only.
  c = shade(sp, s, {0.0});
  EXPECT_NEAR(c.x(), 0.05, 1e-15);
  sp.n = -sp.n;
  c = shade(sp, s, {1.0});
  EXPECT_NEAR(c.x(), 0.05, 1e-15);
  // 60° incidence, view along −y: n·l̂ = 1/2; ĥ = normalize(l̂ + y); (n·ĥ)^8 by squaring.
  sp.n = Vec3d::UnitY();
  s.lights[0].direction = Vec3d(-std::sqrt(3.0) / 2, -0.5, 0);
  c = shade(sp, s, {1.0});
  const Vec3d L(std::sqrt(3.0) / 2, 0.5, 0);
  const double ndh = (L + Vec3d::UnitY()).normalized().y();
  EXPECT_NEAR(c.x(), 0.5 * (0.1 + 0.5 * 2) + 0.5 * std::pow(ndh, 8) * 2, 1e-14);
  // AO scales the ambient term only.
  sp.ao = 0.5;
  EXPECT_NEAR(shade(sp, s, {0.0}).x(), 0.025, 1e-15);
}

TEST(RenderStats, HistogramBinsArePowersOfTwo) {
  RenderStats st;
  for (int s : {0, 1, 2, 3, 4, 7, 8, 1000}) st.add_steps(s);
  EXPECT_EQ(st.steps_histogram[0], 1);
  EXPECT_EQ(st.steps_histogram[1], 1);
  EXPECT_EQ(st.steps_histogram[2], 2);
  EXPECT_EQ(st.steps_histogram[3], 2);
  EXPECT_EQ(st.steps_histogram[4], 1);
  EXPECT_EQ(st.steps_histogram[10], 1);
  EXPECT_EQ(st.steps, 1025);
  RenderStats b = st;
  b.merge(st);
  EXPECT_EQ(b.steps_histogram[2], 4);
  EXPECT_NE(st.summary().find("[2-3] 2"), std::string::npos) << st.summary();
}

TEST(Downsample, AveragesBlocks) {
  Image big(4, 2, 1);
  for (int i = 0; i < 8; ++i) big.data[static_cast<std::size_t>(i)] = static_cast<float>(i);
  const Image small = downsample(big, 2);
  ASSERT_EQ(small.width, 2);
  ASSERT_EQ(small.height, 1);
  EXPECT_FLOAT_EQ(small.at(0, 0), (0 + 1 + 4 + 5) / 4.0f);
  EXPECT_FLOAT_EQ(small.at(1, 0), (2 + 3 + 6 + 7) / 4.0f);
}

TEST(RandomSpheres, IsDeterministicAndSized) {
  const Scene a = random_spheres_scene(50, 3), b = random_spheres_scene(50, 3), c = random_spheres_scene(50, 4);
  ASSERT_EQ(a.sdf->children.size(), 50u);
  EXPECT_EQ(a.sdf->children[7].transform.translate, b.sdf->children[7].transform.translate);
  EXPECT_NE(a.sdf->children[7].transform.translate, c.sdf->children[7].transform.translate);
  EXPECT_EQ(a.camera.width, 640);
}

TEST(ImageCompare, ColorCountsPixelsOverTheTolerance) {
  Image a(3, 1, 3, 0.5f), b = a;
  b.at(1, 0, 2) = 0.5f + 6.0f / 255;
  b.at(2, 0, 0) = 0.5f + 4.0f / 255;
  Image heat;
  const ColorDiff d = compare_color(a, b, 5.0 / 255, nullptr, &heat);
  EXPECT_EQ(d.pixels, 3);
  EXPECT_EQ(d.over, 1);
  EXPECT_NEAR(d.max_abs, 6.0 / 255, 1e-6);
  EXPECT_NEAR(heat.at(2, 0), 4.0 / 255, 1e-6);
  EXPECT_TRUE(std::isinf(compare_color(a, a, 0).psnr_db));
  // Values are clamped as a PNG stores them: 1.5 and 1.0 are the same.
  Image c(1, 1, 3, 1.5f), e(1, 1, 3, 1.0f);
  EXPECT_EQ(compare_color(c, e, 0).over, 0);
  EXPECT_THROW(compare_color(a, Image(2, 1, 3), 0), std::invalid_argument);
}

TEST(ImageCompare, DepthHitMissCapsAndMasks) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  Image a(5, 5, 1, 2.0f), b = a;
  for (int j = 0; j < 5; ++j) a.at(4, j) = b.at(4, j) = inf;  // the right column misses in both
  b.at(0, 0) = inf;                                            // a hit/miss disagreement
  b.at(2, 2) = 2.01f;
  a.at(0, 4) = nan;
  const DepthDiff d = compare_depth(a, b, 1e-3);
  EXPECT_EQ(d.hit_miss, 1);
  EXPECT_EQ(d.nan_a, 1);
  EXPECT_EQ(d.over, 1);
  EXPECT_NEAR(d.max_abs, 0.01, 1e-6);
  const Image m = interior_mask(a, &b);
  EXPECT_EQ(m.at(2, 2), 1.0f);  // interior
  EXPECT_EQ(m.at(3, 2), 0.0f);  // next to the missing column: a silhouette
  EXPECT_EQ(m.at(1, 1), 0.0f);  // next to the disagreement in b
  EXPECT_EQ(m.at(1, 3), 0.0f);  // next to a's capped pixel
  // An occluding edge: a depth jump of more than 10% is a silhouette too.
  Image e(3, 3, 1, 1.0f);
  e.at(2, 1) = 5.0f;
  EXPECT_EQ(interior_mask(e).at(1, 1), 0.0f);
  EXPECT_EQ(interior_mask(e, nullptr, 10.0).at(1, 1), 1.0f);
  const Image h = heat_map(Image(2, 1, 1, 1.0f), 2.0);
  EXPECT_NEAR(h.at(0, 0, 0), 1.0f, 1e-6);  // half scale: red, some green
  EXPECT_NEAR(h.at(0, 0, 2), 0.0f, 1e-6);
}

TEST(ImageCompare, NormalAnglesAndCreases) {
  Image a(3, 3, 3, 0.0f), b(3, 3, 3, 0.0f);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      a.at(i, j, 2) = 1.0f;
      b.at(i, j, 2) = 1.0f;
    }
  b.at(1, 1, 0) = 0.01f;  // about 0.01 rad off
  const NormalDiff d = compare_normals(a, b, 0.005);
  EXPECT_EQ(d.pixels, 9);
  EXPECT_EQ(d.over, 1);
  EXPECT_NEAR(d.max_angle, std::atan(0.01), 1e-6);
  a.at(2, 2, 2) = 0.0f;
  a.at(2, 2, 0) = 1.0f;  // a 90° crease at the corner
  const Image all(3, 3, 1, 1.0f);
  const Image m = smooth_mask(a, all);
  EXPECT_EQ(m.at(0, 0), 1.0f);
  EXPECT_EQ(m.at(1, 1), 0.0f);  // next to the crease
}

TEST(SceneRender, ShadingAndSteppingKeys) {
  const Scene s = parse_scene(R"({"render": {"ambient": 0.2, "specular": 0.1, "shininess": 7, "normal_epsilon": 1e-4,
                                              "stepping": "sphere", "relaxation": 1.2}})", "s.json");
  EXPECT_EQ(s.render.shininess, 7);
  EXPECT_FALSE(s.render.relaxed);
  EXPECT_DOUBLE_EQ(s.render.relaxation, 1.2);
  auto expect_error = [](const char* text, const char* part) {
    try {
      parse_scene(text, "s.json");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"render": {"stepping": "fast"}})", "/render/stepping");
  expect_error(R"({"render": {"relaxation": 2.5}})", "/render/relaxation");
  expect_error(R"({"render": {"shininess": 0}})", "/render/shininess");
  expect_error(R"({"render": {"normal_epsilon": -1}})", "/render/normal_epsilon");
  // JSON has no NaN or inf; a number too large for a double is refused by the parser.
  // The parser's exception has no position: the token is found in the text for file:line.
  expect_error(R"({"sdf": {"shape": "sphere", "radius": 1e999}})", "s.json:1: column 39: invalid JSON: number overflow parsing '1e999'");
  expect_error("{\"camera\":\n {\"eye\": [0, 1e400, 0]}}", "s.json:2: column 14");
  expect_error(R"({"camera": {"eye": [0, NaN, 0]}})", "s.json:1");
}
