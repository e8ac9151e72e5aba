// softmarch render: sphere-trace (or ray-trace, or rasterize) a scene to PNG and PFM depth.
// softmarch diff: compare two PNG images or two PFM depth maps and write a heat map.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>

#include "apps/commands.h"
#include "conformance/conformance.h"
#include "core/error.h"
#include "core/image_compare.h"
#include "core/io/formats.h"
#include "core/render.h"
#include "core/scene.h"

namespace softmarch::app {

namespace {
const char* kRenderHelp = R"(usage: softmarch render SCENE|--spheres N -o OUT.png [--impl NAME] [--depth OUT.pfm] [--width W --height H]
                       [--stats] [--threads N] [--repeat N]

Renders the scene's SDF world with its camera, lights and render settings (docs/scene-format.md)
and writes the colour image (linear RGB clamped to [0, 1], 8-bit PNG, no gamma curve).

  -o OUT.png       the image (required)
  --impl NAME      reference (plain sphere tracing, double), optimized (SIMD, threads, BVH,
                   relaxed steps), embree (Embree ray hits of the same shapes, spheres analytic),
                   embree-mesh (every shape tessellated), osmesa (OpenGL raster of the
                   tessellation); default optimized
  --depth OUT.pfm  also write t per pixel along the unit ray (+inf miss, NaN step cap), one
                   channel, rows bottom to top (the PFM convention)
  --width W, --height H   override the camera's image size
  --stats          print the frame statistics: rays, hits, misses, step caps, shadow rays, SDF
                   evaluations, the steps-per-ray histogram, time
  --threads N      worker threads for the optimized backend (0: all; the image does not change)
  --repeat N       render N times and print the median time (the last frame is written)
  --depth-only     primary rays only: no shading, shadows or AO (the image is the background)
  --spheres N      instead of SCENE: the benchmark world of N random spheres (core/render.h
                   random_spheres_scene, 640x360), with --seed S (default 1) and --shadow
                   none|hard|soft for its light

A ray that reaches max_steps is drawn magenta with depth NaN, counted, and reported on stderr.
exit codes: 0 success, 2 bad input or usage (nothing is written then).
)";

const char* kDiffHelp = R"(usage: softmarch diff A B [--out HEAT.png] [--tol T] [--max-fraction F] [--interior]

Compares two images of the same size: PNG colour images (per-channel difference after clamping
to [0, 1]; default tolerance T = 5/255) or PFM depth maps (hit/miss agreement, step caps, and
|dt| over pixels both hit; default T = 1e-3 m). Prints the metrics and, with --out, writes a heat
map of the per-pixel difference (black 0, red, yellow, white at T·4 and above; white for hit/miss
disagreement in depth maps).

  --interior        depth maps: compare only pixels away from silhouettes (3x3 neighbourhood all
                    hit or all miss in both)
  --max-fraction F  the comparison fails when more than F of the compared pixels exceed T (or,
                    for depth, disagree on hit/miss); default 0.001

exit codes: 0 within the tolerance, 1 beyond it, 2 bad input or usage.
)";

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(),
                                                 [](char a, char b) { return std::tolower(a) == std::tolower(b); });
}

void check_parent(const std::string& option, const std::string& path) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    throw UsageError(option + " " + path + ": the folder " + parent.string() + " does not exist");
}
}  // namespace

const RenderBackend& render_backend(const std::string& impl) {
  conform::register_all_backends();
  if (const RenderBackend* b = Registry::instance().find_render(impl)) {
    if (const std::string why = b->unavailable_reason(); !why.empty())
      throw UsageError("--impl " + impl + ": unavailable here: " + why);
    return *b;
  }
  std::string names;
  for (const auto& b : Registry::instance().render()) names += (names.empty() ? "" : ", ") + b->name();
  throw UsageError("--impl: unknown render backend '" + impl + "' (this build has: " + names + ")");
}

int cmd_render(const std::vector<std::string>& args) {
  std::string scene_path, out, depth_out, impl = "optimized";
  int width = 0, height = 0, threads = 0, repeat = 1, spheres = 0;
  std::uint64_t seed = 1;
  Light::Shadow shadow = Light::Shadow::None;
  bool stats = false, depth_only = false;
  ArgList a(args, "render");
  while (a.next()) {
    if (a.is("--help") || a.is("-h")) {
      std::cout << kRenderHelp;
      return 0;
    } else if (a.is("-o") || a.is("--out")) {
      out = a.value();
    } else if (a.is("--impl")) {
      impl = a.value();
    } else if (a.is("--depth")) {
      depth_out = a.value();
    } else if (a.is("--width")) {
      width = a.int_value(1, 16384);
    } else if (a.is("--height")) {
      height = a.int_value(1, 16384);
    } else if (a.is("--threads")) {
      threads = a.int_value(0, 1024);
    } else if (a.is("--repeat")) {
      repeat = a.int_value(1, 100000);
    } else if (a.is("--stats")) {
      stats = true;
    } else if (a.is("--depth-only")) {
      depth_only = true;
    } else if (a.is("--spheres")) {
      spheres = a.int_value(1, 10000000);
    } else if (a.is("--seed")) {
      seed = static_cast<std::uint64_t>(a.int_value(0, 2147483647));
    } else if (a.is("--shadow")) {
      const std::string v = a.value();
      if (v == "hard") shadow = Light::Shadow::Hard;
      else if (v == "soft") shadow = Light::Shadow::Soft;
      else if (v != "none") throw UsageError("--shadow: expected none, hard or soft, got '" + v + "'");
    } else if (!a.positional()) {
      a.unknown();
    } else if (scene_path.empty()) {
      scene_path = a.arg();
    } else {
      throw UsageError("render: one scene only (got '" + scene_path + "' and '" + a.arg() + "')");
    }
  }
  if (scene_path.empty() == (spheres == 0))
    throw UsageError("render: give a SCENE or --spheres N, one of them (see softmarch render --help)");
  if (out.empty()) throw UsageError("render: -o OUT.png is required");
  if (!ends_with(out, ".png")) throw UsageError("-o " + out + ": expected a .png file name");
  if (!depth_out.empty() && !ends_with(depth_out, ".pfm")) throw UsageError("--depth " + depth_out + ": expected a .pfm file name");
  check_parent("-o", out);
  if (!depth_out.empty()) check_parent("--depth", depth_out);
  const Scene scene = spheres ? random_spheres_scene(spheres, seed, 640, 360, shadow) : load_scene(scene_path);
  const RenderBackend& backend = render_backend(impl);
  std::string why;
  const auto t0 = std::chrono::steady_clock::now();
  const std::unique_ptr<Renderer> renderer = backend.prepare(scene, &why);
  const double prepare_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!renderer) throw InputError(scene_path, 0, "the " + impl + " renderer cannot draw this scene: " + why);
  RenderOptions opts;
  opts.width = width;
  opts.height = height;
  opts.threads = threads;
  opts.depth_only = depth_only;
  RenderResult r;
  std::vector<double> times;
  for (int i = 0; i < repeat; ++i) {
    r = renderer->render(scene.camera, opts);
    times.push_back(r.stats.seconds);
  }
  std::sort(times.begin(), times.end());
  io::write_png(out, r.color);
  if (!depth_out.empty()) io::write_pfm(depth_out, r.depth);
  std::cout << "render " << impl << ": " << r.color.width << "x" << r.color.height << " -> " << out;
  if (!depth_out.empty()) std::cout << ", depth -> " << depth_out;
  std::cout << "\nprepare " << prepare_s * 1e3 << " ms, frame " << times[times.size() / 2] * 1e3 << " ms"
            << (repeat > 1 ? " (median of " + std::to_string(repeat) + ")" : std::string()) << "\n";
  if (stats) std::cout << r.stats.summary();
  if (r.stats.capped > 0)
    std::cerr << "render: " << r.stats.capped << " primary rays reached max_steps (" << scene.render.max_steps
              << "): drawn magenta, depth NaN\n";
  if (r.stats.shadow_capped > 0)
    std::cerr << "render: " << r.stats.shadow_capped << " shadow rays reached max_steps (taken as lit)\n";
  return 0;
}

int cmd_diff(const std::vector<std::string>& args) {
  std::string A, B, heat_out;
  double tol = -1, max_fraction = 0.001;
  bool interior = false;
  ArgList a(args, "diff");
  while (a.next()) {
    if (a.is("--help") || a.is("-h")) {
      std::cout << kDiffHelp;
      return 0;
    } else if (a.is("--out") || a.is("-o")) {
      heat_out = a.value();
    } else if (a.is("--tol")) {
      tol = a.double_value(0, 1e30);
    } else if (a.is("--max-fraction")) {
      max_fraction = a.double_value(0, 1);
    } else if (a.is("--interior")) {
      interior = true;
    } else if (!a.positional()) {
      a.unknown();
    } else if (A.empty()) {
      A = a.arg();
    } else if (B.empty()) {
      B = a.arg();
    } else {
      throw UsageError("diff: two files only");
    }
  }
  if (B.empty()) throw UsageError("diff: two files A B are required (see softmarch diff --help)");
  if (!heat_out.empty()) {
    if (!ends_with(heat_out, ".png")) throw UsageError("--out " + heat_out + ": expected a .png file name");
    check_parent("--out", heat_out);
  }
  const bool depth = ends_with(A, ".pfm");
  if (depth != ends_with(B, ".pfm") || (!depth && (!ends_with(A, ".png") || !ends_with(B, ".png"))))
    throw UsageError("diff: expected two .png images or two .pfm depth maps, got '" + A + "' and '" + B + "'");
  const Image ia = depth ? io::read_pfm(A) : io::read_png(A);
  const Image ib = depth ? io::read_pfm(B) : io::read_png(B);
  if (ia.width != ib.width || ia.height != ib.height || ia.channels != ib.channels)
    throw InputError(B, 0, std::to_string(ib.width) + "x" + std::to_string(ib.height) + "x" + std::to_string(ib.channels) +
                     " differs from " + A + ": " + std::to_string(ia.width) + "x" + std::to_string(ia.height) + "x" +
                     std::to_string(ia.channels));
  Image heat;
  bool fail = false;
  if (depth) {
    if (tol < 0) tol = 1e-3;
    if (ia.channels != 1) throw InputError(A, 0, "expected a one-channel depth map");
    const Image mask = interior_mask(ia, &ib);
    const DepthDiff d = compare_depth(ia, ib, tol, interior ? &mask : nullptr, &heat);
    std::cout << "pixels " << d.pixels << (interior ? " (away from silhouettes)" : "") << ", both hit " << d.both_hit
              << ", hit/miss disagree " << d.hit_miss << ", step caps " << d.nan_a << " / " << d.nan_b << "\n"
              << "depth |dt|: max " << d.max_abs << " m, mean " << d.mean_abs << " m, over " << tol << " m: " << d.over
              << "\n";
    const double bad = d.pixels ? static_cast<double>(d.over + d.hit_miss) / static_cast<double>(d.pixels) : 0;
    fail = bad > max_fraction;
    std::cout << "fraction beyond tolerance " << bad << " (allowed " << max_fraction << "): " << (fail ? "FAIL" : "PASS")
              << "\n";
  } else {
    if (tol < 0) tol = 5.0 / 255.0;
    const ColorDiff d = compare_color(ia, ib, tol, nullptr, &heat);
    std::cout << "pixels " << d.pixels << ", max channel difference " << d.max_abs * 255 << "/255, mean "
              << d.mean_abs * 255 << "/255, PSNR " << d.psnr_db << " dB\n"
              << "pixels over " << tol * 255 << "/255: " << d.over << " (" << d.fraction_over * 100 << "%, allowed "
              << max_fraction * 100 << "%): " << (d.fraction_over > max_fraction ? "FAIL" : "PASS") << "\n";
    fail = d.fraction_over > max_fraction;
  }
  if (!heat_out.empty()) {
    io::write_png(heat_out, heat_map(heat, 4 * tol));
    std::cout << "heat map -> " << heat_out << "\n";
  }
  return fail ? 1 : 0;
}

}  // namespace softmarch::app
