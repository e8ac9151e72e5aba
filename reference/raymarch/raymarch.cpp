// The reference sphere tracer. Sources:
// - J. C. Hart, "Sphere tracing: a geometric method for the antialiased ray tracing of implicit
//   surfaces", The Visual Computer 12(10), 1996: step by the distance bound f/L (Section 3,
//   Lipschitz functions), which never passes the first surface.
// - I. Quilez, "normals for an SDF" (tetrahedron technique), "soft shadows in raymarched SDFs"
//   (with S. Aaltonen's improvement, GDC 2018) and the five-tap ambient occlusion of his demos.
// Deliberate simplifications: one ray at a time, the whole tree at every step, double precision.
#include "reference/raymarch/raymarch.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "reference/sdf/sdf.h"

namespace softmarch::ref {
namespace {

int count_leaves(const SdfNode& n) {
  if (is_primitive(n.kind)) return 1;
  int c = 0;
  for (const SdfNode& ch : n.children) c += count_leaves(ch);
  return c;
}

}  // namespace

TracedField::TracedField(const SdfNode& t) : tree(&t), lipschitz(ref::lipschitz(t)), leaves(count_leaves(t)) {}

double TracedField::operator()(const Vec3d& p, std::int64_t* evals) const {
  *evals += leaves;
  return distance(*tree, p) / lipschitz;
}

RayResult sphere_trace(const TracedField& f, const Vec3d& o, const Vec3d& d, const RenderSettings& rs,
                       std::int64_t* evals) {
  RayResult r;
  double t = 0;
  for (int i = 0; i < rs.max_steps; ++i) {
    const double dist = f(o + t * d, evals);
    ++r.steps;
    if (i == 0 && dist < 0) {  // the ray starts inside a solid
      r.status = RayStatus::Inside;
      r.t = 0;
      return r;
    }
    if (dist < rs.hit_epsilon) {  // Hart's hit test with an absolute ε
      r.status = RayStatus::Hit;
      r.t = t;
      return r;
    }
    t += dist;  // the unbounding sphere of radius f/L holds no surface: step across it
    if (t > rs.max_distance) {
      r.status = RayStatus::Miss;
      return r;
    }
  }
  r.status = RayStatus::Capped;
  r.t = t;
  return r;
}

Vec3d tetrahedron_normal(const TracedField& f, const Vec3d& p, double h, std::int64_t* evals) {
  static const Vec3d k[4] = {{1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {1, 1, 1}};
  Vec3d n = Vec3d::Zero();
  for (const Vec3d& ki : k) n += ki * f(p + h * ki, evals);
  const double len = n.norm();
  return len > 0 ? Vec3d(n / len) : Vec3d::UnitY();
}

double hard_shadow(const TracedField& f, const Vec3d& o, const Vec3d& l, double max_t, const RenderSettings& rs,
                   std::int64_t* evals, bool* capped) {
  double t = 0;
  for (int i = 0; i < rs.max_steps; ++i) {
    const double h = f(o + t * l, evals);
    if (h < rs.hit_epsilon) return 0.0;
    t += h;
    if (t > max_t) return 1.0;
  }
  *capped = true;
  return 1.0;
}

double soft_shadow(const TracedField& f, const Vec3d& o, const Vec3d& l, double max_t, double k,
                   const RenderSettings& rs, std::int64_t* evals, bool* capped) {
  double res = 1.0, ph = 1e20, t = 0;
  for (int i = 0; i < rs.max_steps; ++i) {
    const double h = f(o + t * l, evals);
    if (h < rs.hit_epsilon) return 0.0;
    // Aaltonen: the previous step's sphere (radius ph) and this one (radius h) meet at distance y
    // back along the ray; the closest approach to the occluder is about d = √(h² − y²) there.
    const double y = h * h / (2.0 * ph);
    const double d = std::sqrt(std::max(0.0, h * h - y * y));
    if (t - y > 0) res = std::min(res, k * d / (t - y));
    ph = h;
    t += h;
    if (t > max_t) return std::clamp(res, 0.0, 1.0);
  }
  *capped = true;
  return std::clamp(res, 0.0, 1.0);
}

double ambient_occlusion(const TracedField& f, const Vec3d& p, const Vec3d& n, std::int64_t* evals) {
  double occ = 0, sca = 1;
  for (int i = 0; i < 5; ++i) {
    const double h = 0.01 + 0.12 * i / 4.0;
    occ += (h - f(p + h * n, evals)) * sca;
    sca *= 0.95;
  }
  return std::clamp(1.0 - 3.0 * occ, 0.0, 1.0);
}

namespace {

// Traces one primary ray and shades it; returns the colour and stores the depth.
Vec3d trace_pixel(const Scene& scene, const TracedField& f, const Vec3d& eye, const Vec3d& d, bool shade_it,
                  RenderStats* st, double* depth, Vec3d* normal = nullptr) {
  const RenderSettings& rs = scene.render;
  ++st->rays;
  const RayResult r = sphere_trace(f, eye, d, rs, &st->sdf_evaluations);
  st->add_steps(r.steps);
  switch (r.status) {
    case RayStatus::Miss:
      ++st->misses;
      *depth = kInf;
      return rs.background;
    case RayStatus::Capped:
      ++st->capped;
      *depth = std::numeric_limits<double>::quiet_NaN();
      return kCapColor;
    case RayStatus::Inside: ++st->started_inside; break;
    case RayStatus::Hit: ++st->hits; break;
  }
  *depth = r.t;
  if (!shade_it && !normal) return rs.background;
  ShadePoint sp;
  sp.p = eye + r.t * d;
  sp.view = d;
  sp.n = r.status == RayStatus::Inside ? Vec3d(-d) : tetrahedron_normal(f, sp.p, rs.normal_epsilon, &st->sdf_evaluations);
  if (normal) *normal = sp.n;
  if (!shade_it) return rs.background;
  sp.albedo = evaluate(*f.tree, sp.p).color;
  if (rs.ambient_occlusion) {
    ++st->ao_rays;
    sp.ao = ambient_occlusion(f, sp.p, sp.n, &st->sdf_evaluations);
  }
  std::vector<double> shadow(scene.lights.size(), 1.0);
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    const Light& l = scene.lights[i];
    if (l.shadow == Light::Shadow::None) continue;
    Vec3d L;
    double dist;
    light_direction(l, sp.p, &L, &dist);
    if (!(sp.n.dot(L) > 0)) continue;  // facing away: the light adds nothing, no ray needed
    const Vec3d o = sp.p + (kShadowOffsetEpsilons * rs.hit_epsilon) * sp.n;
    const double max_t = std::min(dist, rs.max_distance);
    bool capped = false;
    ++st->shadow_rays;
    shadow[i] = l.shadow == Light::Shadow::Hard
                    ? hard_shadow(f, o, L, max_t, rs, &st->sdf_evaluations, &capped)
                    : soft_shadow(f, o, L, max_t, l.softness, rs, &st->sdf_evaluations, &capped);
    if (capped) ++st->shadow_capped;
  }
  return shade(sp, scene, shadow);
}

}  // namespace

RenderResult render(const Scene& scene, const Camera& camera, const RenderOptions& opts) {
  const auto start = std::chrono::steady_clock::now();
  const int W = render_width(camera, opts), H = render_height(camera, opts);
  const int s = scene.render.supersample;
  RenderResult out;
  out.depth = Image(W, H, 1, std::numeric_limits<float>::infinity());
  if (!opts.depth_only) out.normal = Image(W, H, 3, 0.0f);
  Image big(W * s, H * s, 3);
  if (!scene.sdf) {
    for (int j = 0; j < H * s; ++j)
      for (int i = 0; i < W * s; ++i)
        for (int c = 0; c < 3; ++c) big.at(i, j, c) = static_cast<float>(scene.render.background[c]);
    out.color = downsample(big, s);
    out.stats.rays = static_cast<std::int64_t>(W) * H * s * s;
    out.stats.misses = out.stats.rays;
    return out;
  }
  const TracedField f(*scene.sdf);
  // Colour: W·s × H·s samples at sub-pixel centres ((I + 0.5)/s, (J + 0.5)/s), box-filtered.
  const CameraFrame big_frame(camera, W, H);
  for (int J = 0; J < H * s; ++J)
    for (int I = 0; I < W * s; ++I) {
      double depth;
      Vec3d n = Vec3d::Zero();
      const Vec3d d = big_frame.direction((I + 0.5) / s, (J + 0.5) / s);
      const bool normals = s == 1 && !opts.depth_only;
      const Vec3d c = trace_pixel(scene, f, camera.eye, d, !opts.depth_only, &out.stats, &depth, normals ? &n : nullptr);
      for (int k = 0; k < 3; ++k) big.at(I, J, k) = static_cast<float>(c[k]);
      if (s == 1) out.depth.at(I, J) = static_cast<float>(depth);
      if (normals)
        for (int k = 0; k < 3; ++k) out.normal.at(I, J, k) = static_cast<float>(n[k]);
    }
  out.color = downsample(big, s);
  if (s > 1) {  // depth is defined by the pixel-centre ray: a depth-only pass
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        double depth;
        Vec3d n = Vec3d::Zero();
        trace_pixel(scene, f, camera.eye, big_frame.direction(i + 0.5, j + 0.5), false, &out.stats, &depth,
                    opts.depth_only ? nullptr : &n);
        out.depth.at(i, j) = static_cast<float>(depth);
        if (!opts.depth_only)
          for (int k = 0; k < 3; ++k) out.normal.at(i, j, k) = static_cast<float>(n[k]);
      }
  }
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

namespace {

class RefRenderer final : public Renderer {
 public:
  explicit RefRenderer(const Scene& s) : scene_(s) {}
  RenderResult render(const Camera& camera, const RenderOptions& opts) const override {
    return ref::render(scene_, camera, opts);
  }

 private:
  Scene scene_;
};

class RefRenderBackend final : public RenderBackend {
 public:
  std::string name() const override { return "reference"; }
  BackendRole role() const override { return BackendRole::Reference; }
  std::string description() const override {
    return "plain sphere tracing, double, one ray at a time, whole tree per step (reference/raymarch)";
  }
  std::unique_ptr<Renderer> prepare(const Scene& scene, std::string*) const override {
    return std::make_unique<RefRenderer>(scene);
  }
};

}  // namespace

void register_render_backend(Registry& r) { r.add(std::make_unique<RefRenderBackend>()); }

}  // namespace softmarch::ref
