// The render cases: a scene rendered by every render backend and compared, pixel by pixel, with
// a truth rendered once per case — the reference sphere tracer, Embree's ray hits, or a committed
// golden image (the OSMesa raster; fixtures/golden/). Metrics (docs/conformance.md):
//   color_difference  fraction of compared pixels with some channel differing by more than the
//                     tolerance's `pixel` (after clamping to [0, 1], as a PNG stores them)
//   depth_difference  fraction of compared pixels where one hits and the other misses, or both
//                     hit and |Δt| > `pixel` metres
//   normal_angle      fraction of compared pixels whose normals differ by more than `pixel` radians
//   depth_bracket     for worlds of spheres: pixels whose sphere-traced t is not within
//                     [t(r + ε) − pixel, t(r) + pixel], t(·) Embree's analytic hits at radii r and
//                     r + ε (a miss must miss the r spheres, a hit must hit the r + ε spheres)
// Compared pixels are those away from silhouettes and occluding edges in both depth maps
// (core/image_compare.h interior_mask) and not step-capped in either; caps are counted in the note.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "conformance/conformance.h"
#include "core/error.h"
#include "core/image_compare.h"
#include "core/io/formats.h"
#include "core/render.h"
#include "oracles/embree/embree.h"
#include "oracles/osmesa/osmesa.h"

namespace softmarch::conform {

std::string default_golden_dir() { return std::string(SOFTMARCH_FIXTURES_DIR) + "/golden"; }

namespace {

struct Truth {
  std::string skip, fail;  // why the truth is missing (every backend then SKIPs or FAILs)
  Image color, depth, normal;  // the truth (depth_bracket: depth = t(r), inflated = t(r + ε))
  Image inflated;
};

// Embree's hits of the camera's pixel-centre rays against the scene's spheres grown by `grow`.
std::optional<Image> sphere_depth(const Scene& s, double grow, std::string* why) {
  std::vector<Vec4d> spheres;
  std::function<bool(const SdfNode&)> walk = [&](const SdfNode& n) {
    if (n.kind == SdfKind::Union && n.transform.identity()) {
      for (const SdfNode& c : n.children)
        if (!walk(c)) return false;
      return true;
    }
    if (n.kind != SdfKind::Sphere) {
      *why = n.pointer + ": depth_bracket takes worlds of spheres only";
      return false;
    }
    spheres.emplace_back(n.transform.translate.x(), n.transform.translate.y(), n.transform.translate.z(),
                         n.radius * n.transform.scale + grow);
    return true;
  };
  if (!s.sdf || !walk(*s.sdf)) return std::nullopt;
  const CameraFrame fr(s.camera);
  std::vector<embree::Ray> rays;
  for (int j = 0; j < s.camera.height; ++j)
    for (int i = 0; i < s.camera.width; ++i) rays.push_back({s.camera.eye, fr.direction(i + 0.5, j + 0.5)});
  const std::vector<double> t = embree::sphere_hits(spheres, rays);
  Image d(s.camera.width, s.camera.height, 1);
  for (int j = 0; j < s.camera.height; ++j)
    for (int i = 0; i < s.camera.width; ++i) {
      const double ti = t[static_cast<std::size_t>(j) * s.camera.width + i];
      d.at(i, j) = static_cast<float>(ti <= s.render.max_distance ? ti : kInf);  // the tracers stop there
    }
  return d;
}

Truth make_truth(const Case& c, const std::string& golden_dir) {
  Truth t;
  const Scene& s = *c.scene;
  if (c.metric == Metric::DepthBracket) {
    std::string why;
    auto d0 = sphere_depth(s, 0.0, &why);
    auto d1 = sphere_depth(s, s.render.hit_epsilon, &why);
    if (!d0 || !d1) {
      t.skip = why;
      return t;
    }
    t.depth = *d0;
    t.inflated = *d1;
    return t;
  }
  if (c.against == "golden") {
    const std::string base = golden_dir + "/" + c.golden;
    if (!std::filesystem::exists(base + ".png") || !std::filesystem::exists(base + ".pfm")) {
      t.fail = "golden " + base + ".png/.pfm missing: run softmarch conform --update-goldens --only '" + c.id + "'";
      return t;
    }
    t.color = io::read_png(base + ".png");
    t.depth = io::read_pfm(base + ".pfm");
    return t;
  }
  const RenderBackend* b = Registry::instance().find_render(c.against);
  if (!b) {
    t.skip = "the truth backend '" + c.against + "' is not in this build";
    return t;
  }
  if (const std::string why = b->unavailable_reason(); !why.empty()) {
    t.skip = c.against + " is unavailable here: " + why;
    return t;
  }
  std::string why;
  const auto r = b->prepare(s, &why);
  if (!r) {
    t.skip = c.against + " (the truth) cannot render this scene: " + why;
    return t;
  }
  RenderResult img = r->render(s.camera, {});
  t.color = std::move(img.color);
  t.depth = std::move(img.depth);
  t.normal = std::move(img.normal);
  if (c.metric == Metric::NormalAngle && t.normal.data.empty()) t.skip = c.against + " (the truth) gives no normals";
  return t;
}

std::int64_t count_nan(const Image& d) {
  std::int64_t n = 0;
  for (float v : d.data) n += std::isnan(v) ? 1 : 0;
  return n;
}

void write_artifacts(const std::string& dir, const Case& c, const std::string& backend, const Image& image,
                     const Image& truth, const Image& diff, double scale) {
  if (dir.empty()) return;
  const std::string folder = dir + "/render";
  std::filesystem::create_directories(folder);
  std::string stem = c.id + "-" + backend;
  for (char& ch : stem)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_' && ch != '.') ch = '_';
  auto viewable = [](const Image& im) {  // depth maps: 1 / (1 + t) grey, misses black
    if (im.channels != 1) return im;
    Image g(im.width, im.height, 3);
    for (int j = 0; j < im.height; ++j)
      for (int i = 0; i < im.width; ++i) {
        const float t = im.at(i, j);
        const float v = std::isfinite(t) ? 1.0f / (1.0f + t) : (std::isnan(t) ? 0.5f : 0.0f);
        for (int k = 0; k < 3; ++k) g.at(i, j, k) = v;
      }
    return g;
  };
  io::write_png(folder + "/" + stem + "-image.png", viewable(image));
  io::write_png(folder + "/" + stem + "-truth.png", viewable(truth));
  io::write_png(folder + "/" + stem + "-error.png", heat_map(diff, scale));
}

Result measure(const Case& c, const RenderBackend& b, const Truth& truth, const std::string& suite,
               const std::string& artifacts) {
  PendingResult pending(c, b.name(), suite);
  Result& r = pending.r;
  auto done = [&](Status st, std::string note) { return pending.done(st, std::move(note)); };
  try {
    if (const std::string why = b.unavailable_reason(); !why.empty()) return done(Status::Skip, why);
    if (auto sk = c.skip.find(b.name()); sk != c.skip.end()) return done(Status::Skip, sk->second);
    if (!truth.skip.empty()) return done(Status::Skip, truth.skip);
    if (!truth.fail.empty()) return done(Status::Fail, truth.fail);
    if (c.against == b.name() && c.metric != Metric::DepthBracket) return done(Status::Skip, "this backend is the case's truth");
    if (c.metric == Metric::DepthBracket && b.role() == BackendRole::Oracle)
      return done(Status::Skip, "the bracket checks sphere tracers; the oracles are its truth");
    std::string why;
    const auto renderer = b.prepare(*c.scene, &why);
    if (!renderer) return done(Status::Skip, why);
    const RenderResult img = renderer->render(c.scene->camera, {});
    r.seconds = img.stats.seconds;
    r.samples = static_cast<std::size_t>(img.stats.rays);
    const Tolerance* tol = pending.tolerance(c);
    const double pixel = tol ? tol->pixel : 0.0;
    char note[320];
    Image diff;
    double value = 0, scale = 4 * pixel;
    const Image* truth_image = &truth.depth;
    const Image* image = &img.depth;
    if (c.metric == Metric::DepthBracket) {
      std::int64_t bad = 0, compared = 0, caps = 0;
      double worst = 0;
      diff = Image(img.depth.width, img.depth.height, 1, 0.0f);
      for (int j = 0; j < img.depth.height; ++j)
        for (int i = 0; i < img.depth.width; ++i) {
          const double t = img.depth.at(i, j), hi = truth.depth.at(i, j), lo = truth.inflated.at(i, j);
          if (std::isnan(t)) {
            ++caps;
            continue;
          }
          ++compared;
          double excess = 0;
          if (std::isinf(t)) excess = std::isinf(hi) ? 0 : kInf;  // missed a true hit
          else if (std::isinf(lo)) excess = kInf;                 // hit where nothing is within ε
          else excess = std::max({0.0, lo - t, std::isinf(hi) ? 0.0 : t - hi});
          if (excess > pixel) {
            ++bad;
            diff.at(i, j) = static_cast<float>(excess);
          }
          if (std::isfinite(excess)) worst = std::max(worst, excess);
        }
      value = static_cast<double>(bad);
      std::snprintf(note, sizeof note, "%lld of %lld pixels outside [t(r+eps) - %.2g, t(r) + %.2g] (largest finite excess %.3g m); %lld step caps",
                    static_cast<long long>(bad), static_cast<long long>(compared), pixel, pixel, worst,
                    static_cast<long long>(caps));
    } else {
      Image mask = interior_mask(truth.depth, &img.depth);
      // A mesh of a CSG object cuts its creases by up to half a triangle: such cases compare
      // depth and colour away from the truth's creases too, as normals always are.
      if (c.exclude_creases && c.metric != Metric::NormalAngle && !truth.normal.data.empty())
        mask = smooth_mask(truth.normal, mask);
      if (c.metric == Metric::NormalAngle) {
        if (img.normal.data.empty()) return done(Status::Skip, "this backend gives no normals");
        const Image smooth = smooth_mask(truth.normal, mask);  // creases excluded as silhouettes are
        const NormalDiff d = compare_normals(img.normal, truth.normal, pixel, &smooth, &diff);
        value = d.pixels ? static_cast<double>(d.over) / static_cast<double>(d.pixels) : 0.0;
        truth_image = &truth.depth;
        std::snprintf(note, sizeof note, "%lld of %lld interior pixels with normals more than %.3g rad apart (max %.3g rad, mean %.3g rad)",
                      static_cast<long long>(d.over), static_cast<long long>(d.pixels), pixel, d.max_angle, d.mean_angle);
      } else if (c.metric == Metric::ColorDifference) {
        const ColorDiff d = compare_color(img.color, truth.color, pixel, &mask, &diff);
        value = d.fraction_over;
        truth_image = &truth.color;
        image = &img.color;
        std::snprintf(note, sizeof note, "%lld of %lld interior pixels over %.3g/255 (max %.3g/255, PSNR %.1f dB); step caps %lld / %lld (truth)",
                      static_cast<long long>(d.over), static_cast<long long>(d.pixels), pixel * 255, d.max_abs * 255,
                      d.psnr_db, static_cast<long long>(count_nan(img.depth)), static_cast<long long>(count_nan(truth.depth)));
      } else {
        const DepthDiff d = compare_depth(img.depth, truth.depth, pixel, &mask, &diff);
        value = d.pixels ? static_cast<double>(d.over + d.hit_miss) / static_cast<double>(d.pixels) : 0.0;
        std::snprintf(note, sizeof note, "%lld of %lld interior pixels: %lld hit/miss disagreements, %lld with |dt| > %.3g m (max %.3g m, mean %.3g m); step caps %lld / %lld (truth)",
                      static_cast<long long>(d.over + d.hit_miss), static_cast<long long>(d.pixels),
                      static_cast<long long>(d.hit_miss), static_cast<long long>(d.over), pixel, d.max_abs, d.mean_abs,
                      static_cast<long long>(d.nan_a), static_cast<long long>(d.nan_b));
      }
    }
    r.value = value;
    if (!tol)
      return done(Status::Skip, std::string("the case states no tolerance for this backend; measured: ") + note);
    r.tolerance = tol->value;
    r.tolerance_derivation = tol->derivation;
    const bool pass = value <= r.tolerance;
    if (!pass) write_artifacts(artifacts, c, b.name(), *image, *truth_image, diff, scale);
    return done(pass ? Status::Pass : Status::Fail, note);
  } catch (const std::exception& e) {
    return done(Status::Fail, std::string("error: ") + e.what());
  }
}

}  // namespace

std::vector<Result> run_render_case(const Case& c, const std::vector<const RenderBackend*>& backends,
                                    const std::string& suite, const std::string& artifacts_dir) {
  Truth truth;
  try {
    truth = make_truth(c, default_golden_dir());
  } catch (const std::exception& e) {
    truth.fail = std::string("error making the truth: ") + e.what();
  }
  std::vector<Result> out;
  for (const RenderBackend* b : backends) out.push_back(measure(c, *b, truth, suite, artifacts_dir));
  return out;
}

std::vector<std::string> update_goldens(const std::vector<Case>& cases, const std::string& golden_dir) {
  std::vector<std::string> written;
  std::filesystem::create_directories(golden_dir);
  for (const Case& c : cases) {
    if (c.capability != "render" || c.golden.empty()) continue;
    if (std::find(written.begin(), written.end(), c.golden) != written.end()) continue;
    std::string why;
    const auto r = osmesa::make_raster_renderer(*c.scene, osmesa::kRelativeError, &why);
    if (!r) throw InputError(c.file, 0, c.id + ": the golden scene cannot be rasterized: " + why);
    const RenderResult img = r->render(c.scene->camera, {});
    const std::string base = golden_dir + "/" + c.golden;
    io::write_png(base + ".png", img.color);
    io::write_pfm(base + ".pfm", img.depth);
    std::ostringstream j;
    j << "{\n  \"case\": \"" << c.id << "\",\n  \"renderer\": \"" << osmesa::version() << "\",\n"
      << "  \"shader\": \"oracles/osmesa/render.cpp (GLSL 1.20, core/render.h shade())\",\n"
      << "  \"tessellation_relative_error\": " << osmesa::kRelativeError << ",\n"
      << "  \"size\": [" << img.color.width << ", " << img.color.height << "]\n}\n";
    io::write_file_atomic(base + ".json", j.str());
    written.push_back(c.golden);
  }
  return written;
}

}  // namespace softmarch::conform
