// The `cgal` and `cgal-parallel` delaunay backends, and check_delaunay(): an independent validity
// check of any backend's output with CGAL's exact predicates (Epick: filtered, exact on doubles).
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>
#include <CGAL/convex_hull_3.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <thread>

#include <tbb/global_control.h>

#include "core/error.h"
#include "oracles/cgal/cgal.h"

namespace softmarch::cgal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;

template <class Tag>
DelaunayResult run_cgal(std::span<const Vec3d> points, int threads) {
  using Vb = CGAL::Triangulation_vertex_base_with_info_3<int, K>;
  using Cb = CGAL::Delaunay_triangulation_cell_base_3<K>;
  using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb, Tag>;
  using DT = CGAL::Delaunay_triangulation_3<K, Tds>;
  const DistinctPoints d = distinct_points(points);
  DelaunayResult r;
  r.input_points = points.size();
  r.distinct_points = d.first.size();
  std::vector<std::pair<Point, int>> in;
  in.reserve(d.first.size());
  for (int i : d.first) in.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()), i);
  auto collect = [&](const DT& dt) {
    r.dimension = dt.dimension();
    if (dt.dimension() < 3) return;
    r.tets.reserve(dt.number_of_finite_cells());
    for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c)
      r.tets.push_back({c->vertex(0)->info(), c->vertex(1)->info(), c->vertex(2)->info(), c->vertex(3)->info()});
  };
  if constexpr (std::is_same_v<Tag, CGAL::Parallel_tag>) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism,
                           threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency()));
    CGAL::Bbox_3 box;
    for (const auto& p : in) box += p.first.bbox();
    typename DT::Lock_data_structure locks(box, 50);
    DT dt(in.begin(), in.end(), &locks);
    collect(dt);
  } else {
    DT dt(in.begin(), in.end());
    collect(dt);
  }
  return r;
}

Point P(const Vec3d& p) { return Point(p.x(), p.y(), p.z()); }

// The permanent of det[u; w; z] expanded along u: the magnitude its rounding error scales with.
double perm3(const Vec3d& u, const Vec3d& w, const Vec3d& z) {
  return std::abs(u.x()) * (std::abs(w.y() * z.z()) + std::abs(w.z() * z.y())) +
         std::abs(u.y()) * (std::abs(w.x() * z.z()) + std::abs(w.z() * z.x())) +
         std::abs(u.z()) * (std::abs(w.x() * z.y()) + std::abs(w.y() * z.x()));
}

// The affine dimension of the points by CGAL's exact predicates (−1 for none).
int affine_dimension(const std::vector<Point>& p) {
  if (p.empty()) return -1;
  std::size_t k = 1;
  while (k < p.size() && p[k] == p[0]) ++k;
  if (k == p.size()) return 0;
  const Point b = p[k];
  while (k < p.size() && CGAL::collinear(p[0], b, p[k])) ++k;
  if (k == p.size()) return 1;
  const Point c = p[k];
  while (k < p.size() && CGAL::orientation(p[0], b, c, p[k]) == CGAL::COPLANAR) ++k;
  return k == p.size() ? 2 : 3;
}

}  // namespace

void register_delaunay_backend(Registry& r) {
  r.add(make_delaunay_backend("cgal", BackendRole::Oracle,
                              version() + " Delaunay_triangulation_3 (Epick, exact predicates, sequential)",
                              [](std::span<const Vec3d> p, const DelaunayOptions& o) {
                                return run_cgal<CGAL::Sequential_tag>(p, o.threads);
                              }));
  r.add(make_delaunay_backend("cgal-parallel", BackendRole::Oracle,
                              version() + " Delaunay_triangulation_3 (Epick, exact predicates, Parallel_tag on TBB)",
                              [](std::span<const Vec3d> p, const DelaunayOptions& o) {
                                return run_cgal<CGAL::Parallel_tag>(p, o.threads);
                              }));
}

int orientation_sign(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  return static_cast<int>(CGAL::orientation(P(a), P(b), P(c), P(d)));
}

int oriented_sphere_sign(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& e) {
  return static_cast<int>(CGAL::side_of_oriented_sphere(P(a), P(b), P(c), P(d), P(e)));
}

std::size_t DelaunayValidity::errors() const {
  return (bad_indices > 0) + (not_positive > 0) + (non_manifold_faces > 0) + (empty_sphere_violations > 0) +
         (unused_points > 0) + (tets > 0 && euler != 1) + !dimension_matches +
         (std::abs(tet_volume - hull_volume) > volume_tolerance);
}

std::string DelaunayValidity::summary() const {
  std::ostringstream o;
  o << tets << " tets; bad indices " << bad_indices << ", not positive " << not_positive << ", non-manifold faces "
    << non_manifold_faces << ", empty-sphere violations " << empty_sphere_violations << " ("
    << (global_sphere_check ? "global" : "local") << "), unused points " << unused_points << ", Euler " << euler
    << ", volume " << tet_volume << " vs hull " << hull_volume << " (tolerance " << volume_tolerance << ")"
    << (dimension_matches ? "" : ", tets present/absent against the input's dimension");
  return o.str();
}

// The checks, each independent of how the tets were made:
//  1. indices: in range, four distinct, each a first occurrence (duplicates keep the first);
//  2. CGAL::orientation > 0 for every tet (exact);
//  3. each triangle in at most two tets, and then with opposite orientations — with 1 and 2 and
//     the volume equality (5) the tets tile the convex hull without overlap;
//  4. empty spheres (exact CGAL::side_of_bounded_sphere; points on a sphere are allowed): every
//     point against every tet when #points·#tets ≤ 2·10^6, otherwise across every interior face
//     (the vertex opposite in the neighbour), which implies the global property for a
//     triangulation of the hull (Delaunay's lemma);
//  5. Σ tet volumes = the volume of CGAL's convex_hull_3, within the bound of double evaluation:
//     each 6·V is a 3×3 determinant with error ≤ 7ε·perm (Shewchuk's bound for it), summed with
//     n ε relative error, so tolerance = Σ (7ε perm_i + n ε |6V_i|)/6 + the same for the hull's
//     fan of triangles from its first vertex;
//  6. every distinct point is a vertex, and V − E + F − T = 1.
DelaunayValidity check_delaunay(std::span<const Vec3d> points, const DelaunayResult& result) {
  DelaunayValidity v;
  v.tets = result.tets.size();
  const DistinctPoints d = distinct_points(points);
  const int n = static_cast<int>(points.size());
  std::vector<char> used(points.size(), 0);
  std::vector<std::array<int, 4>> good;
  for (const auto& t : result.tets) {
    bool ok = true;
    for (int k = 0; k < 4; ++k) {
      if (t[k] < 0 || t[k] >= n || d.representative[t[k]] != t[k]) ok = false;
      for (int m = 0; m < k; ++m)
        if (t[m] == t[k]) ok = false;
    }
    if (!ok) {
      ++v.bad_indices;
      continue;
    }
    good.push_back(t);
    for (int k = 0; k < 4; ++k) used[t[k]] = 1;
  }
  // 1 + 2 + volumes.
  const double eps = 0x1p-53;
  double perm_sum = 0, abs_sum = 0;
  long double vol6 = 0;
  for (const auto& t : good) {
    const Point a = P(points[t[0]]), b = P(points[t[1]]), c = P(points[t[2]]), e = P(points[t[3]]);
    if (CGAL::orientation(a, b, c, e) != CGAL::POSITIVE) ++v.not_positive;
    const Vec3d u = points[t[1]] - points[t[0]], w = points[t[2]] - points[t[0]], z = points[t[3]] - points[t[0]];
    const double det = u.dot(w.cross(z));
    vol6 += det;
    abs_sum += std::abs(det);
    perm_sum += perm3(u, w, z);
  }
  v.tet_volume = static_cast<double>(vol6 / 6);
  const double nt = static_cast<double>(good.size()) + 1;
  v.volume_tolerance = (7 * eps * perm_sum + nt * eps * abs_sum) / 6;
  // 3: faces. Key: the sorted triangle; value: the parities of its occurrences.
  std::map<std::array<int, 3>, std::vector<int>> faces;
  std::map<std::array<int, 2>, int> edges;
  for (std::size_t ti = 0; ti < good.size(); ++ti) {
    const auto& t = good[ti];
    for (int i = 0; i < 4; ++i) {
      std::array<int, 3> f{};
      int m = 0;
      for (int k = 0; k < 4; ++k)
        if (k != i) f[m++] = t[k];
      // Parity of the permutation sorting f, combined with the slot (face i is oriented
      // (−1)^i as listed), identifies the orientation in which this tet sees the triangle.
      int parity = i & 1;
      if (f[0] > f[1]) std::swap(f[0], f[1]), parity ^= 1;
      if (f[1] > f[2]) std::swap(f[1], f[2]), parity ^= 1;
      if (f[0] > f[1]) std::swap(f[0], f[1]), parity ^= 1;
      faces[f].push_back(static_cast<int>(ti) * 2 + parity);
    }
    for (int i = 0; i < 4; ++i)
      for (int k = i + 1; k < 4; ++k) edges[{std::min(t[i], t[k]), std::max(t[i], t[k])}] = 1;
  }
  std::vector<std::pair<int, int>> interior;  // (tet, tet) across each interior face
  std::vector<std::array<int, 3>> interior_face;
  for (const auto& [f, occ] : faces) {
    if (occ.size() > 2 || (occ.size() == 2 && (occ[0] & 1) == (occ[1] & 1))) {
      ++v.non_manifold_faces;
    } else if (occ.size() == 2) {
      interior.emplace_back(occ[0] / 2, occ[1] / 2);
      interior_face.push_back(f);
    }
  }
  std::size_t nv = 0;
  for (int i : d.first) nv += used[i];
  v.unused_points = good.empty() ? 0 : d.first.size() - nv;
  v.euler = good.empty() ? 0
                         : static_cast<long>(nv) - static_cast<long>(edges.size()) + static_cast<long>(faces.size()) -
                               static_cast<long>(good.size());
  // 4: empty spheres.
  auto inside = [&](const std::array<int, 4>& t, int q) {
    return CGAL::side_of_bounded_sphere(P(points[t[0]]), P(points[t[1]]), P(points[t[2]]), P(points[t[3]]),
                                        P(points[q])) == CGAL::ON_BOUNDED_SIDE;
  };
  if (static_cast<double>(d.first.size()) * static_cast<double>(good.size()) <= 2e6) {
    v.global_sphere_check = true;
    for (const auto& t : good)
      for (int q : d.first)
        if (q != t[0] && q != t[1] && q != t[2] && q != t[3] && inside(t, q)) ++v.empty_sphere_violations;
  } else {
    for (std::size_t k = 0; k < interior.size(); ++k) {
      const auto& f = interior_face[k];
      auto opposite = [&](const std::array<int, 4>& t) {
        for (int x : t)
          if (x != f[0] && x != f[1] && x != f[2]) return x;
        return -1;
      };
      const auto& t1 = good[interior[k].first];
      const auto& t2 = good[interior[k].second];
      if (inside(t1, opposite(t2))) ++v.empty_sphere_violations;
    }
  }
  // 5: the convex hull's volume (dimension 3 only).
  std::vector<Point> pts;
  pts.reserve(d.first.size());
  for (int i : d.first) pts.push_back(P(points[i]));
  const int dim = affine_dimension(pts);
  if (dim == 3) {
    CGAL::Surface_mesh<Point> hull;
    CGAL::convex_hull_3(pts.begin(), pts.end(), hull);
    {
      long double h6 = 0;
      double habs = 0, hperm = 0;
      auto V = [&](auto vd) {
        const Point& q = hull.point(vd);
        return Vec3d(q.x(), q.y(), q.z());
      };
      const Vec3d o = V(*hull.vertices().begin());
      for (auto f : hull.faces()) {
        std::vector<Vec3d> poly;
        for (auto vd : CGAL::vertices_around_face(hull.halfedge(f), hull)) poly.push_back(V(vd));
        for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
          const Vec3d u = poly[0] - o, w = poly[k] - o, z = poly[k + 1] - o;
          const double det = u.dot(w.cross(z));
          h6 += det;
          habs += std::abs(det);
          hperm += perm3(u, w, z);
        }
      }
      v.hull_volume = static_cast<double>(h6 / 6);
      v.volume_tolerance += (7 * eps * hperm + static_cast<double>(hull.number_of_faces() + 1) * eps * habs) / 6;
    }
  }
  v.dimension_matches = (dim == 3) == !result.tets.empty();
  return v;
}

}  // namespace softmarch::cgal
