#include "core/image_compare.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace softmarch {
namespace {
void same_size(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels)
    throw std::invalid_argument("images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + "x" +
                                std::to_string(a.channels) + " and " + std::to_string(b.width) + "x" +
                                std::to_string(b.height) + "x" + std::to_string(b.channels));
}
struct Vec3 {
  double x, y, z;
  Vec3(float a, float b, float c) : x(a), y(b), z(c) {}
};
int cls(float t) { return std::isnan(t) ? 2 : (std::isinf(t) ? 0 : 1); }  // 0 miss, 1 hit, 2 capped
}  // namespace

Image interior_mask(const Image& a, const Image* b, double jump) {
  if (b) same_size(a, *b);
  Image m(a.width, a.height, 1, 0.0f);
  for (int j = 0; j < a.height; ++j)
    for (int i = 0; i < a.width; ++i) {
      bool keep = true;
      for (const Image* d : {&a, b}) {
        if (!d) continue;
        const int c0 = cls(d->at(i, j));
        if (c0 == 2) keep = false;
        for (int dj = -1; dj <= 1 && keep; ++dj)
          for (int di = -1; di <= 1 && keep; ++di) {
            const int x = std::clamp(i + di, 0, a.width - 1), y = std::clamp(j + dj, 0, a.height - 1);
            if (cls(d->at(x, y)) != c0) keep = false;
            else if (c0 == 1 && std::fabs(static_cast<double>(d->at(x, y)) - static_cast<double>(d->at(i, j))) >
                                    jump * static_cast<double>(d->at(i, j)))
              keep = false;
          }
      }
      m.at(i, j) = keep ? 1.0f : 0.0f;
    }
  return m;
}

ColorDiff compare_color(const Image& a, const Image& b, double tol, const Image* mask, Image* heat) {
  same_size(a, b);
  ColorDiff r;
  if (heat) *heat = Image(a.width, a.height, 1, 0.0f);
  double sum = 0, sq = 0;
  std::int64_t n = 0;
  for (int j = 0; j < a.height; ++j)
    for (int i = 0; i < a.width; ++i) {
      if (mask && mask->at(i, j) == 0.0f) continue;
      ++r.pixels;
      double worst = 0;
      for (int c = 0; c < a.channels; ++c) {
        const double x = std::clamp<double>(a.at(i, j, c), 0, 1), y = std::clamp<double>(b.at(i, j, c), 0, 1);
        const double d = std::isnan(x - y) ? 1.0 : std::fabs(x - y);
        worst = std::max(worst, d);
        sum += d;
        sq += d * d;
        ++n;
      }
      r.max_abs = std::max(r.max_abs, worst);
      if (worst > tol) ++r.over;
      if (heat) heat->at(i, j) = static_cast<float>(worst);
    }
  r.fraction_over = r.pixels ? static_cast<double>(r.over) / static_cast<double>(r.pixels) : 0;
  r.mean_abs = n ? sum / static_cast<double>(n) : 0;
  r.psnr_db = sq > 0 ? 10.0 * std::log10(static_cast<double>(n) / sq) : std::numeric_limits<double>::infinity();
  return r;
}

DepthDiff compare_depth(const Image& a, const Image& b, double tol, const Image* mask, Image* heat) {
  same_size(a, b);
  DepthDiff r;
  if (heat) *heat = Image(a.width, a.height, 1, 0.0f);
  double sum = 0;
  for (int j = 0; j < a.height; ++j)
    for (int i = 0; i < a.width; ++i) {
      if (mask && mask->at(i, j) == 0.0f) continue;
      ++r.pixels;
      const float x = a.at(i, j), y = b.at(i, j);
      if (std::isnan(x)) ++r.nan_a;
      if (std::isnan(y)) ++r.nan_b;
      if (std::isnan(x) || std::isnan(y)) {
        if (heat) heat->at(i, j) = std::numeric_limits<float>::infinity();
        continue;
      }
      if (std::isinf(x) != std::isinf(y)) {
        ++r.hit_miss;
        if (heat) heat->at(i, j) = std::numeric_limits<float>::infinity();
        continue;
      }
      if (std::isinf(x)) continue;
      ++r.both_hit;
      const double d = std::fabs(static_cast<double>(x) - static_cast<double>(y));
      r.max_abs = std::max(r.max_abs, d);
      sum += d;
      if (d > tol) ++r.over;
      if (heat) heat->at(i, j) = static_cast<float>(d);
    }
  r.mean_abs = r.both_hit ? sum / static_cast<double>(r.both_hit) : 0;
  return r;
}

Image smooth_mask(const Image& n, const Image& mask, double crease) {
  Image m = mask;
  const double cos_crease = std::cos(crease);
  for (int j = 0; j < n.height; ++j)
    for (int i = 0; i < n.width; ++i) {
      if (m.at(i, j) == 0.0f) continue;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int x = std::clamp(i + di, 0, n.width - 1), y = std::clamp(j + dj, 0, n.height - 1);
          double dot = 0;
          for (int c = 0; c < 3; ++c) dot += static_cast<double>(n.at(i, j, c)) * static_cast<double>(n.at(x, y, c));
          if (dot < cos_crease) m.at(i, j) = 0.0f;
        }
    }
  return m;
}

NormalDiff compare_normals(const Image& a, const Image& b, double tol, const Image* mask, Image* heat) {
  same_size(a, b);
  NormalDiff r;
  if (heat) *heat = Image(a.width, a.height, 1, 0.0f);
  double sum = 0;
  for (int j = 0; j < a.height; ++j)
    for (int i = 0; i < a.width; ++i) {
      if (mask && mask->at(i, j) == 0.0f) continue;
      double na = 0, nb = 0, dot = 0;
      for (int c = 0; c < 3; ++c) {
        const double x = a.at(i, j, c), y = b.at(i, j, c);
        na += x * x;
        nb += y * y;
        dot += x * y;
      }
      if (na == 0 || nb == 0) continue;
      ++r.pixels;
      // atan2(|a × b|, a·b) is accurate for small angles, unlike acos of the dot product.
      const Vec3 ca{a.at(i, j, 0), a.at(i, j, 1), a.at(i, j, 2)}, cb{b.at(i, j, 0), b.at(i, j, 1), b.at(i, j, 2)};
      const double cx = ca.y * cb.z - ca.z * cb.y, cy = ca.z * cb.x - ca.x * cb.z, cz = ca.x * cb.y - ca.y * cb.x;
      const double angle = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot);
      r.max_angle = std::max(r.max_angle, angle);
      sum += angle;
      if (angle > tol) ++r.over;
      if (heat) heat->at(i, j) = static_cast<float>(angle);
    }
  r.mean_angle = r.pixels ? sum / static_cast<double>(r.pixels) : 0;
  return r;
}

Image heat_map(const Image& diff, double scale) {
  Image h(diff.width, diff.height, 3, 0.0f);
  for (int j = 0; j < diff.height; ++j)
    for (int i = 0; i < diff.width; ++i) {
      const double v = scale > 0 ? std::clamp(static_cast<double>(diff.at(i, j)) / scale, 0.0, 1.0) : (diff.at(i, j) > 0 ? 1.0 : 0.0);
      const double x = std::isnan(v) ? 1.0 : v;
      h.at(i, j, 0) = static_cast<float>(std::min(1.0, 3 * x));
      h.at(i, j, 1) = static_cast<float>(std::clamp(3 * x - 1, 0.0, 1.0));
      h.at(i, j, 2) = static_cast<float>(std::clamp(3 * x - 2, 0.0, 1.0));
    }
  return h;
}

}  // namespace softmarch
