#include "conformance/point_sets.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace softmarch::conform {

const std::vector<std::string>& point_set_kinds() {
  static const std::vector<std::string> k = {"uniform", "clustered", "sphere", "sphere_center", "grid", "grid_scaled",
                                             "grid_duplicates", "grid_ulps", "collinear_prefix", "coplanar_prefix",
                                             "slab", "shells", "integer_box", "coplanar"};
  return k;
}

std::vector<Vec3d> make_point_set(const std::string& kind, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3d> p;
  auto unit = [&] {
    Vec3d d(g(rng), g(rng), g(rng));
    while (d.norm() < 1e-6) d = Vec3d(g(rng), g(rng), g(rng));
    return Vec3d(d / d.norm());
  };
  auto cube = [&] { return Vec3d(u(rng), u(rng), u(rng)); };
  const long s = static_cast<long>(n);
  if (kind == "uniform") {
    for (std::size_t i = 0; i < n; ++i) p.push_back(cube());
  } else if (kind == "clustered") {
    std::vector<Vec3d> c;
    for (int k = 0; k < 8; ++k) c.push_back(Vec3d::Constant(0.1) + 0.8 * cube());
    std::normal_distribution<double> small(0.0, 0.003);
    for (std::size_t i = 0; i < n; ++i) p.push_back(c[i % 8] + Vec3d(small(rng), small(rng), small(rng)));
  } else if (kind == "sphere" || kind == "sphere_center") {
    for (std::size_t i = 0; i < n; ++i) p.push_back(unit());
    if (kind == "sphere_center") p.emplace_back(0, 0, 0);
  } else if (kind == "grid" || kind == "grid_scaled" || kind == "grid_duplicates" || kind == "grid_ulps") {
    const double h = kind == "grid" || kind == "grid_duplicates" ? 1.0 : 0.1;
    const double o = kind == "grid_ulps" ? 1.0 : 0.0;  // away from 0, where an ulp is subnormal
    for (long i = 0; i < s; ++i)
      for (long j = 0; j < s; ++j)
        for (long k = 0; k < s; ++k)
          p.emplace_back(o + static_cast<double>(i) * h, o + static_cast<double>(j) * h, o + static_cast<double>(k) * h);
    if (kind == "grid_duplicates") {
      const std::size_t m = p.size();
      for (std::size_t i = 0; i < m; i += 3) p.push_back(p[i]);
    }
    if (kind == "grid_ulps") {
      std::uniform_int_distribution<int> k(-3, 3);
      for (auto& q : p)
        for (int a = 0; a < 3; ++a) {
          const int steps = k(rng);
          for (int t = 0; t < std::abs(steps); ++t) q[a] = std::nextafter(q[a], steps > 0 ? 2.0 : -1.0);
        }
    }
  } else if (kind == "collinear_prefix") {
    for (std::size_t i = 0; i < n / 4; ++i) p.emplace_back(u(rng), 0.5, 0.5);
    for (std::size_t i = n / 4; i < n; ++i) p.push_back(cube());
  } else if (kind == "coplanar_prefix") {
    for (std::size_t i = 0; i < n / 2; ++i) {
      const double a = std::floor(u(rng) * 8) / 8, b = std::floor(u(rng) * 8) / 8;  // lattice: collinear triples
      p.emplace_back(a, b, 0.25);
    }
    for (std::size_t i = n / 2; i < n; ++i) p.push_back(cube());
  } else if (kind == "slab") {
    for (std::size_t i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), 1e-9 * u(rng));
  } else if (kind == "shells") {
    for (std::size_t i = 0; i < n; ++i) p.push_back(static_cast<double>(1 + i % 3) * unit());
    p.emplace_back(0, 0, 0);
  } else if (kind == "integer_box") {
    std::uniform_int_distribution<int> k(0, 4);
    for (std::size_t i = 0; i < n; ++i) p.emplace_back(k(rng), k(rng), k(rng));
  } else if (kind == "coplanar") {
    for (long i = 0; i < s; ++i)
      for (long j = 0; j < s; ++j) p.emplace_back(static_cast<double>(i), static_cast<double>(j), static_cast<double>(1 - i - j));
  } else {
    throw std::invalid_argument("unknown point set kind \"" + kind + "\"");
  }
  return p;
}

}  // namespace softmarch::conform
