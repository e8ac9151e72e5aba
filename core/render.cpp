#include "core/render.h"

#include <bit>
#include <random>
#include <cmath>
#include <sstream>

namespace softmarch {

CameraFrame::CameraFrame(const Camera& c) : CameraFrame(c, c.width, c.height) {}

CameraFrame::CameraFrame(const Camera& c, int w, int h) : eye(c.eye), width(w), height(h) {
  f = (c.target - c.eye).normalized();
  r = f.cross(c.up).normalized();
  u = r.cross(f);
  tan_half_fov = std::tan(c.fov_y_deg * kPi / 360.0);
  aspect = static_cast<double>(w) / h;
}

Vec3d CameraFrame::direction(double x, double y) const {
  const double sx = (2.0 * x / width - 1.0) * tan_half_fov * aspect;
  const double sy = (1.0 - 2.0 * y / height) * tan_half_fov;
  return (f + sx * r + sy * u).normalized();
}

void light_direction(const Light& l, const Vec3d& p, Vec3d* to_light, double* distance) {
  if (l.type == Light::Type::Directional) {
    *to_light = -l.direction.normalized();
    *distance = kInf;
  } else {
    const Vec3d d = l.position - p;
    *distance = d.norm();
    *to_light = *distance > 0 ? Vec3d(d / *distance) : Vec3d::UnitY();
  }
}

namespace {
double pow_int(double x, int n) {  // x^n by squaring, the same sequence every backend uses
  double r = 1.0;
  while (n > 0) {
    if (n & 1) r *= x;
    x *= x;
    n >>= 1;
  }
  return r;
}
}  // namespace

Vec3d shade(const ShadePoint& sp, const Scene& scene, const std::vector<double>& shadow) {
  const RenderSettings& rs = scene.render;
  Vec3d diffuse = Vec3d::Constant(rs.ambient * sp.ao);
  Vec3d spec = Vec3d::Zero();
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    const Light& l = scene.lights[i];
    Vec3d L;
    double dist;
    light_direction(l, sp.p, &L, &dist);
    const double ndl = sp.n.dot(L);
    if (!(ndl > 0)) continue;
    const Vec3d radiance = l.intensity * shadow[i] * l.color;
    diffuse += ndl * radiance;
    const Vec3d h = (L - sp.view).normalized();
    spec += pow_int(std::max(0.0, sp.n.dot(h)), rs.shininess) * radiance;
  }
  return sp.albedo.cwiseProduct(diffuse) + rs.specular * spec;
}

void RenderStats::add_steps(int s) {
  steps += s;
  const int b = std::min<int>(kBins - 1, static_cast<int>(std::bit_width(static_cast<unsigned>(s))));
  ++steps_histogram[static_cast<std::size_t>(b)];
}

void RenderStats::merge(const RenderStats& o) {
  rays += o.rays;
  hits += o.hits;
  misses += o.misses;
  capped += o.capped;
  started_inside += o.started_inside;
  shadow_rays += o.shadow_rays;
  shadow_capped += o.shadow_capped;
  ao_rays += o.ao_rays;
  sdf_evaluations += o.sdf_evaluations;
  steps += o.steps;
  for (int b = 0; b < kBins; ++b) steps_histogram[b] += o.steps_histogram[b];
}

std::string RenderStats::summary() const {
  std::ostringstream s;
  s << "rays " << rays << " (hit " << hits << ", miss " << misses << ", step cap " << capped << ", started inside "
    << started_inside << ")\n";
  s << "shadow rays " << shadow_rays << " (step cap " << shadow_capped << "), ao rays " << ao_rays << "\n";
  s << "sdf evaluations " << sdf_evaluations << " (" << (rays ? static_cast<double>(sdf_evaluations) / static_cast<double>(rays) : 0.0)
    << " per primary ray), steps " << steps << " (" << (rays ? static_cast<double>(steps) / static_cast<double>(rays) : 0.0) << " per ray)\n";
  s << "steps per ray histogram:";
  int last = 0;
  for (int b = 0; b < kBins; ++b)
    if (steps_histogram[b]) last = b;
  for (int b = 0; b <= last; ++b) {
    const long lo = b == 0 ? 0 : 1L << (b - 1), hi = b == 0 ? 0 : (1L << b) - 1;
    s << " [" << lo << (hi > lo ? "-" + std::to_string(hi) : std::string()) << "] " << steps_histogram[b];
  }
  s << "\ntime " << seconds * 1e3 << " ms\n";
  return s.str();
}

Scene random_spheres_scene(int n, std::uint64_t seed, int width, int height, Light::Shadow shadow) {
  Scene s;
  s.camera.eye = {0, 2.5, -6};
  s.camera.target = {0, 2, 8};
  s.camera.fov_y_deg = 60;
  s.camera.width = width;
  s.camera.height = height;
  Light l;
  l.direction = Vec3d(-0.4, -1, 0.5).normalized();
  l.shadow = shadow;
  s.lights.push_back(l);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double scale = std::cbrt(1000.0 / n);
  SdfNode root;
  root.kind = SdfKind::Union;
  root.pointer = "/sdf";
  for (int i = 0; i < n; ++i) {
    SdfNode sp;
    sp.kind = SdfKind::Sphere;
    const double x = -8 + 16 * u(rng), y = 5 * u(rng), z = 16 * u(rng);
    sp.transform.translate = {x, y, z};
    sp.radius = (0.15 + 0.2 * u(rng)) * scale;
    const double r = 0.3 + 0.7 * u(rng), g = 0.3 + 0.7 * u(rng), b = 0.3 + 0.7 * u(rng);
    sp.color = Vec3d(r, g, b);
    sp.pointer = "/sdf/children/" + std::to_string(i);
    root.children.push_back(sp);
  }
  s.sdf = root;
  s.source = "random_spheres(" + std::to_string(n) + ", seed " + std::to_string(seed) + ")";
  return s;
}

Image downsample(const Image& big, int s) {
  if (s == 1) return big;
  Image out(big.width / s, big.height / s, big.channels);
  const double w = 1.0 / (s * s);
  for (int j = 0; j < out.height; ++j)
    for (int i = 0; i < out.width; ++i)
      for (int c = 0; c < big.channels; ++c) {
        double sum = 0;
        for (int b = 0; b < s; ++b)
          for (int a = 0; a < s; ++a) sum += static_cast<double>(big.at(i * s + a, j * s + b, c));
        out.at(i, j, c) = static_cast<float>(sum * w);
      }
  return out;
}

}  // namespace softmarch
