#include "core/delaunay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "core/error.h"

namespace softmarch {

namespace {
std::string g17(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
}  // namespace

void check_coordinates(std::span<const Vec3d> points) {
  const std::size_t n = points.size();
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max() / 8))
    throw InputError("points", 0, "too many points (" + std::to_string(n) + ")");
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const double x = points[i][k];
      const char* axis = k == 0 ? "x" : k == 1 ? "y" : "z";
      if (!std::isfinite(x))
        throw InputError("points", 0, "point " + std::to_string(i) + ": " + axis + " is not finite");
      const double a = std::abs(x);
      if (a > 1e30 || (a != 0 && a < 1e-30))
        throw InputError("points", 0, "point " + std::to_string(i) + ": " + axis + " = " + g17(x) +
                                       " is outside the range the exact predicates support (0 or 1e-30 <= |x| <= 1e30)");
    }
}

DistinctPoints distinct_points(std::span<const Vec3d> points) {
  check_coordinates(points);
  const std::size_t n = points.size();
  // Sort indices lexicographically by coordinates (ties by index), so equal points are adjacent
  // and the first of each run is the first occurrence.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const Vec3d& p = points[a];
    const Vec3d& q = points[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    if (p.z() != q.z()) return p.z() < q.z();
    return a < b;
  });
  DistinctPoints d;
  d.representative.assign(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const int i = order[k];
    if (k > 0 && points[order[k - 1]] == points[i])
      d.representative[i] = d.representative[order[k - 1]];
    else
      d.representative[i] = i;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (d.representative[i] == static_cast<int>(i)) d.first.push_back(static_cast<int>(i));
  return d;
}

void canonical_rotation(std::array<int, 4>& t) {
  // Move the smallest index to slot 0 by an even permutation (a swap of slots 0 and m, and a swap
  // of the two remaining slots), then rotate slots 1..3 (a 3-cycle, even) so the smaller of them
  // leads.
  const int m = static_cast<int>(std::min_element(t.begin(), t.end()) - t.begin());
  if (m != 0) {
    std::swap(t[0], t[m]);
    int a = -1, b = -1;
    for (int k = 1; k < 4; ++k)
      if (k != m) (a < 0 ? a : b) = k;
    std::swap(t[a], t[b]);
  }
  while (!(t[1] < t[2] && t[1] < t[3])) std::rotate(t.begin() + 1, t.begin() + 2, t.end());
}

std::vector<std::array<int, 4>> canonical_tets(std::vector<std::array<int, 4>> tets) {
  for (auto& t : tets) canonical_rotation(t);
  std::sort(tets.begin(), tets.end());
  return tets;
}

}  // namespace softmarch
