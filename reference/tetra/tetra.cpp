// softmarch/reference/tetra/tetra.cpp — closed surface → tet mesh, the recipe of the seed and of
// Ten Minute Physics' tetrahedralizer (Müller, "tenMinutePhysics" 2022, tutorial 17): Delaunay of
// the surface vertices plus an interior grid, then the tets outside the surface removed.
//
//   1. prepare_surface: merge duplicate vertices, check closed / manifold / oriented, orient outward;
//   2. interior points: the centres of a grid of spacing h = longest side / resolution that are
//      inside (the vote below) and at least min_surface_distance·h from every surface triangle;
//   3. Delaunay tetrahedralization of all points (any delaunay backend);
//   4. inside test of each tet's centroid: rays along +x, +y and +z, each counting the surface
//      crossings beyond the point (parity), vote 2 of 3; a ray that passes within rounding of a
//      triangle edge abstains, and when the vote is not decided the generalized winding number
//      (Jacobson et al. 2013) decides. One ray alone is wrong whenever it grazes an edge.
//   5. sliver peeling: a boundary tet on the surface with radius ratio < min_quality is removed by a
//      move that keeps the boundary manifold and every vertex used; repeated until nothing changes;
//   6. compaction: used vertices in input order (surface first), boundary faces outward.
//
// This is not constrained Delaunay: surface triangles are not forced into the mesh, so where the
// surface has cocircular or badly spaced vertices some triangles are replaced by others (the
// report gives the fraction kept; TetGen -p keeps all).
#include "reference/tetra/tetra.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

#include "core/error.h"
#include "reference/delaunay/predicates.h"

namespace softmarch::ref {
namespace {

// Closest distance² from p to triangle abc (Ericson, Real-Time Collision Detection, §5.1.5).
double distance2_to_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (ap - ab * (d1 / (d1 - d3))).squaredNorm();
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (ap - ac * (d2 / (d2 - d6))).squaredNorm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (bp - (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))).squaredNorm();
  const double den = 1 / (va + vb + vc);
  return (ap - ab * (vb * den) - ac * (vc * den)).squaredNorm();
}

// Triangles binned on a uniform grid, for the queries that would otherwise visit every triangle.
class Bins {
 public:
  // 3D bins (dims 3) for distance queries, or 2D bins across `axis` for rays along it.
  Bins(const Mesh& m, int axis, int cells) : m_(m), axis_(axis) {
    box_ = m.bounds();
    const Vec3d ext = box_.extent();
    for (int k = 0; k < 3; ++k) n_[k] = (axis_ == k) ? 1 : cells;
    for (int k = 0; k < 3; ++k) cell_[k] = std::max(ext[k], 1e-300) / n_[k];
    bins_.resize(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2]);
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      Aabb tb;
      for (int v : m.triangles[t]) tb.extend(m.vertices[v]);
      int lo[3], hi[3];
      for (int k = 0; k < 3; ++k) {
        lo[k] = index(tb.lo[k], k);
        hi[k] = index(tb.hi[k], k);
      }
      for (int i = lo[0]; i <= hi[0]; ++i)
        for (int j = lo[1]; j <= hi[1]; ++j)
          for (int k = lo[2]; k <= hi[2]; ++k) bins_[flat(i, j, k)].push_back(static_cast<int>(t));
    }
  }
  int index(double x, int k) const {
    if (n_[k] == 1) return 0;
    const int i = static_cast<int>(std::floor((x - box_.lo[k]) / cell_[k]));
    return std::clamp(i, 0, n_[k] - 1);
  }
  std::size_t flat(int i, int j, int k) const { return (static_cast<std::size_t>(i) * n_[1] + j) * n_[2] + k; }
  const std::vector<int>& at(const Vec3d& p) const { return bins_[flat(index(p[0], 0), index(p[1], 1), index(p[2], 2))]; }
  // Is some triangle closer to p than r?
  bool within(const Vec3d& p, double r) const {
    int lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = index(p[k] - r, k);
      hi[k] = index(p[k] + r, k);
    }
    for (int i = lo[0]; i <= hi[0]; ++i)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int k = lo[2]; k <= hi[2]; ++k)
          for (int t : bins_[flat(i, j, k)]) {
            const auto& f = m_.triangles[t];
            if (distance2_to_triangle(p, m_.vertices[f[0]], m_.vertices[f[1]], m_.vertices[f[2]]) < r * r) return true;
          }
    return false;
  }
  int axis() const { return axis_; }

 private:
  const Mesh& m_;
  int axis_;
  Aabb box_;
  int n_[3];
  double cell_[3];
  std::vector<std::vector<int>> bins_;
};

}  // namespace

// Step 4's inside test.
class InsideTest::Impl {
 public:
  explicit Impl(const Mesh& m) : m_(m) {
    const int cells = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(m.triangles.size()) / 4)), 1, 256);
    for (int a = 0; a < 3; ++a) rays_.emplace_back(m, a, cells);
  }
  bool inside(const Vec3d& p) const {
    int yes = 0, no = 0;
    for (const Bins& b : rays_) {
      const int r = ray(b, p);
      if (r > 0) ++yes;
      if (r == 0) ++no;
    }
    if (yes >= 2) return true;
    if (no >= 2) return false;
    return winding_number(m_, p) >= 0.5;
  }

 private:
  // Parity of crossings of the ray from p along +axis: 1 inside, 0 outside, −1 abstain.
  int ray(const Bins& b, const Vec3d& p) const {
    const int a = b.axis(), u = (a + 1) % 3, v = (a + 2) % 3;
    int crossings = 0;
    for (int t : b.at(p)) {
      const auto& f = m_.triangles[t];
      const Vec3d &A = m_.vertices[f[0]], &B = m_.vertices[f[1]], &C = m_.vertices[f[2]];
      // 2D edge functions of (p_u, p_v) against the projected triangle.
      auto edge = [&](const Vec3d& s, const Vec3d& e) {
        return (e[u] - s[u]) * (p[v] - s[v]) - (e[v] - s[v]) * (p[u] - s[u]);
      };
      auto scale = [&](const Vec3d& s, const Vec3d& e) {
        return (std::abs(e[u] - s[u]) + std::abs(e[v] - s[v])) * (std::abs(p[u] - s[u]) + std::abs(p[v] - s[v]));
      };
      const double e0 = edge(A, B), e1 = edge(B, C), e2 = edge(C, A);
      const double w = e0 + e1 + e2;  // twice the projected area, signed by orientation
      const double t0 = 1e-12 * scale(A, B), t1 = 1e-12 * scale(B, C), t2 = 1e-12 * scale(C, A);
      if (std::abs(w) <= t0 + t1 + t2) continue;  // the triangle is edge-on to the ray
      const double s = w > 0 ? 1.0 : -1.0;
      if (s * e0 < -t0 || s * e1 < -t1 || s * e2 < -t2) continue;  // clearly outside its projection
      // Inside or within rounding of an edge: the latter makes the crossing count unsure.
      if (s * e0 <= t0 || s * e1 <= t1 || s * e2 <= t2) return -1;
      // Where the ray meets the triangle's plane: barycentric weights from the edge functions.
      const double hit = (e1 * A[a] + e2 * B[a] + e0 * C[a]) / w;
      if (hit > p[a]) ++crossings;
      else if (hit == p[a]) return -1;  // p on the surface
    }
    return crossings & 1;
  }
  const Mesh& m_;
  std::vector<Bins> rays_;
};

InsideTest::InsideTest(const Mesh& surface) : impl_(std::make_unique<Impl>(surface)) {}
InsideTest::~InsideTest() = default;
bool InsideTest::inside(const Vec3d& p) const { return impl_->inside(p); }

namespace {

using Face = std::array<int, 3>;

// Do the triangles tris[ts[...]] around one vertex form one fan (each reachable from the first
// across shared edges)? Two sheets meeting at the vertex do not.
bool one_fan(const std::vector<Face>& tris, const std::vector<int>& ts) {
  if (ts.empty()) return true;
  std::vector<char> seen(ts.size(), 0);
  std::vector<std::size_t> stack{0};
  seen[0] = 1;
  std::size_t reached = 1;
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    for (std::size_t j = 0; j < ts.size(); ++j) {
      if (seen[j]) continue;
      int shared = 0;
      for (int a : tris[ts[i]])
        for (int b : tris[ts[j]]) shared += (a == b);
      if (shared == 2) {
        seen[j] = 1;
        ++reached;
        stack.push_back(j);
      }
    }
  }
  return reached == ts.size();
}

Face sorted(Face f) {
  std::sort(f.begin(), f.end());
  return f;
}
// Face of tet t opposite slot i, oriented outward (seen from outside, counter-clockwise).
Face outward_face(const std::array<int, 4>& t, int i) {
  static const int k[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};
  return {t[k[i][0]], t[k[i][1]], t[k[i][2]]};
}

}  // namespace

double winding_number(const Mesh& surface, const Vec3d& p) {
  double sum = 0;
  for (const auto& f : surface.triangles) {
    const Vec3d a = surface.vertices[f[0]] - p, b = surface.vertices[f[1]] - p, c = surface.vertices[f[2]] - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    sum += 2 * std::atan2(num, den);
  }
  return sum / (4 * std::numbers::pi);
}

TetQuality tet_quality(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const Vec3d p[4] = {a, b, c, d};
  const double v6 = (b - a).dot((c - a).cross(d - a));
  // Face areas and outward normals (face i opposite vertex i).
  Vec3d n[4];
  double area = 0;
  for (int i = 0; i < 4; ++i) {
    const Face f = outward_face({0, 1, 2, 3}, i);
    n[i] = (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
    area += 0.5 * n[i].norm();
  }
  // r_in = 3V / A; R from |a|²(b×c) + |b|²(c×a) + |c|²(a×b) = 12 V · (circumcentre − a).
  const Vec3d u = b - a, v = c - a, w = d - a;
  const Vec3d r = u.squaredNorm() * v.cross(w) + v.squaredNorm() * w.cross(u) + w.squaredNorm() * u.cross(v);
  const double big_r = r.norm() / std::abs(2 * v6);
  const double r_in = std::abs(v6) / 2 / area;  // 3V/A with V = v6/6
  TetQuality q{v6 > 0 ? 3 * r_in / big_r : 0.0, 180.0, 0.0};
  // Dihedral angle at the edge shared by faces i and j: π − angle between their outward normals.
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      const double c0 = -n[i].dot(n[j]) / (n[i].norm() * n[j].norm());
      const double deg = std::acos(std::clamp(c0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
      q.min_dihedral_deg = std::min(q.min_dihedral_deg, deg);
      q.max_dihedral_deg = std::max(q.max_dihedral_deg, deg);
    }
  return q;
}

Mesh prepare_surface(const Mesh& in, const std::string& source, std::vector<std::string>* repairs, int fill_holes) {
  in.validate(source);
  if (in.triangles.empty()) throw InputError(source, 0, "the surface has no triangles");
  // Exact duplicate vertices (STL files repeat every corner) are merged into their first copy.
  DistinctPoints d;
  try {
    d = distinct_points(in.vertices);
  } catch (const InputError& e) {
    throw InputError(source, 0, "vertex" + e.message().substr(5));
  }
  Mesh m;
  std::vector<int> remap(in.vertices.size(), -1), used(in.vertices.size(), 0);
  for (const auto& f : in.triangles)
    for (int v : f) used[d.representative[v]] = 1;
  for (std::size_t i = 0; i < in.vertices.size(); ++i)
    if (d.representative[i] == static_cast<int>(i) && used[i]) {
      remap[i] = static_cast<int>(m.vertices.size());
      m.vertices.push_back(in.vertices[i]);
    }
  const std::size_t merged = in.vertices.size() - d.first.size();
  std::size_t unused = 0;
  for (int i : d.first) unused += !used[i];
  if (merged && repairs) repairs->push_back("merged " + std::to_string(merged) + " duplicate vertices");
  if (unused && repairs) repairs->push_back("dropped " + std::to_string(unused) + " vertices no triangle uses");
  for (std::size_t t = 0; t < in.triangles.size(); ++t) {
    Face f;
    for (int k = 0; k < 3; ++k) f[k] = remap[d.representative[in.triangles[t][k]]];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2])
      throw InputError(source, 0, "triangle " + std::to_string(t) + " repeats a vertex (after merging duplicates)");
    if (pred::collinear(m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]))
      throw InputError(source, 0, "triangle " + std::to_string(t) + " has zero area");
    m.triangles.push_back(f);
  }
  // Holes: a loop of edges each used by one triangle. The loop runs opposite to those triangles'
  // edges; its fan from the first vertex, in the loop's direction, closes it consistently.
  if (fill_holes > 0) {
    std::map<std::pair<int, int>, int> directed;  // directed edge -> uses
    for (const auto& f : m.triangles)
      for (int k = 0; k < 3; ++k) ++directed[{f[k], f[(k + 1) % 3]}];
    std::map<int, int> next;  // along the hole: b -> a for each boundary edge a -> b
    bool simple = true;
    for (const auto& [e, c] : directed)
      if (!directed.count({e.second, e.first})) {
        if (next.count(e.second)) simple = false;
        next[e.second] = e.first;
      }
    std::vector<std::size_t> filled;
    while (simple && !next.empty()) {
      std::vector<int> loop{next.begin()->first};
      while (true) {
        auto it = next.find(loop.back());
        if (it == next.end()) {
          simple = false;
          break;
        }
        if (it->second == loop.front()) break;
        loop.push_back(it->second);
        if (loop.size() > static_cast<std::size_t>(fill_holes)) break;
      }
      if (!simple || loop.size() > static_cast<std::size_t>(fill_holes)) break;
      for (int v : loop) next.erase(v);
      for (std::size_t k = 1; k + 1 < loop.size(); ++k) m.triangles.push_back({loop[0], loop[k], loop[k + 1]});
      filled.push_back(loop.size());
    }
    if (!filled.empty() && repairs) {
      std::string sizes;
      for (std::size_t n : filled) sizes += (sizes.empty() ? "" : ", ") + std::to_string(n);
      repairs->push_back("filled " + std::to_string(filled.size()) + " hole(s) of " + sizes + " edges with fans");
    }
  }
  // Edges: exactly two triangles each, traversed in opposite directions.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;  // (lo, hi) -> (tri, +1/−1)
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = m.triangles[t][k], b = m.triangles[t][(k + 1) % 3];
      edges[std::minmax(a, b)].emplace_back(static_cast<int>(t), a < b ? 1 : -1);
    }
  for (const auto& [e, uses] : edges) {
    const std::string name = "edge (" + std::to_string(e.first) + ", " + std::to_string(e.second) + ") of triangle " +
                             std::to_string(uses[0].first);
    if (uses.size() == 1)
      throw InputError(source, 0, name + " has no other triangle: the surface is not closed" +
                                      (fill_holes > 0 ? " (a hole of more than " + std::to_string(fill_holes) + " edges)"
                                                      : " (--fill-holes N closes holes of up to N edges)"));
    if (uses.size() > 2)
      throw InputError(source, 0, name + " is shared by " + std::to_string(uses.size()) + " triangles: not a manifold");
    if (uses[0].second == uses[1].second)
      throw InputError(source, 0, name + " runs the same way in triangle " + std::to_string(uses[1].first) +
                                      ": the triangles are not consistently oriented");
  }
  // Vertices: the triangles around each must form one fan (two cones meeting at a point do not).
  std::vector<std::vector<int>> around(m.vertices.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int v : m.triangles[t]) around[v].push_back(static_cast<int>(t));
  for (std::size_t v = 0; v < around.size(); ++v)
    if (!one_fan(m.triangles, around[v]))
      throw InputError(source, 0, "vertex " + std::to_string(v) + " joins separate sheets of triangles: not a manifold");
  const double vol = m.signed_volume();
  if (vol == 0) throw InputError(source, 0, "the surface encloses no volume");
  if (vol < 0) {
    for (auto& f : m.triangles) std::swap(f[1], f[2]);
    if (repairs) repairs->push_back("flipped every triangle: the surface was oriented inward");
  }
  return m;
}

std::string TetraReport::summary() const {
  std::ostringstream o;
  o.precision(4);
  o << "surface: " << surface_vertices << " vertices, " << surface_triangles << " triangles, volume " << surface_volume
    << "\n";
  for (const auto& r : repairs) o << "repair: " << r << "\n";
  o << "points: " << surface_vertices << " surface + " << interior_points << " interior; delaunay " << delaunay_tets
    << " tets, " << outside_removed << " outside removed, " << slivers_removed << " boundary slivers peeled\n";
  o << "tets: " << tets << " (" << vertices << " vertices), volume " << tet_volume << " = "
    << (surface_volume != 0 ? tet_volume / surface_volume : 0) << " x the surface's\n";
  o << "quality: radius ratio min " << min_radius_ratio << " mean " << mean_radius_ratio << "; dihedral angles "
    << min_dihedral_deg << " to " << max_dihedral_deg << " deg; " << slivers_kept << " interior tets below min quality; "
    << inverted << " inverted\n";
  o << "boundary: " << 100 * surface_faces_kept << "% of the surface triangles are tet faces; " << non_manifold_edges
    << " non-manifold edges, " << non_manifold_vertices << " non-manifold vertices; " << components << " component"
    << (components == 1 ? "" : "s") << "\n";
  return o.str();
}

TetMesh tetrahedralize(const Mesh& surface, const TetraOptions& opts, const DelaunayBackend& delaunay, TetraReport* out) {
  TetraReport rep;
  if (out) rep.repairs = out->repairs;
  rep.surface_vertices = surface.vertices.size();
  rep.surface_triangles = surface.triangles.size();
  rep.surface_volume = surface.signed_volume();
  const InsideTest inside(surface);
  const Bins near(surface, -1, std::clamp(static_cast<int>(std::cbrt(static_cast<double>(surface.triangles.size()))), 1, 64));
  // 2. Interior grid points.
  std::vector<Vec3d> pts = surface.vertices;
  if (opts.interior_resolution > 0) {
    const Aabb box = surface.bounds();
    const double h = box.extent().maxCoeff() / opts.interior_resolution;
    int n[3];
    for (int k = 0; k < 3; ++k) n[k] = std::max(1, static_cast<int>(std::floor(box.extent()[k] / h)));
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        for (int k = 0; k < n[2]; ++k) {
          const Vec3d c = box.center() + h * Vec3d(i - 0.5 * (n[0] - 1), j - 0.5 * (n[1] - 1), k - 0.5 * (n[2] - 1));
          if (!inside.inside(c)) continue;
          if (near.within(c, opts.min_surface_distance * h)) continue;
          pts.push_back(c);
        }
  }
  rep.interior_points = pts.size() - surface.vertices.size();
  // 3. Delaunay.
  const DelaunayResult dt = delaunay.triangulate(pts, {});
  if (dt.dimension < 3) throw InputError("surface", 0, "the surface's vertices are coplanar");
  rep.delaunay_tets = dt.tets.size();
  // 4. Keep the tets whose centroid is inside. In canonical order: backends list the same tets in
  // different orders, and the peeling below visits tets in order, so this makes the result the
  // same for every backend that returns the same tet set.
  std::vector<std::array<int, 4>> tets;
  for (const auto& t : canonical_tets(dt.tets)) {
    const Vec3d c = 0.25 * (pts[t[0]] + pts[t[1]] + pts[t[2]] + pts[t[3]]);
    if (inside.inside(c)) tets.push_back(t);
  }
  rep.outside_removed = dt.tets.size() - tets.size();
  // 5. Peel boundary slivers.
  std::vector<double> quality(tets.size());
  for (std::size_t t = 0; t < tets.size(); ++t)
    quality[t] = tet_quality(pts[tets[t][0]], pts[tets[t][1]], pts[tets[t][2]], pts[tets[t][3]]).radius_ratio;
  std::vector<char> alive(tets.size(), 1);
  std::vector<int> uses(pts.size(), 0);
  for (const auto& t : tets)
    for (int v : t) ++uses[v];
  // Sculpting (Boissonnat 1984): a tet may leave the boundary only by a move that keeps the
  // boundary a 2-manifold — with one boundary face, its fourth vertex must not be on the boundary;
  // with two, the edge joining the two vertices opposite them must not be a boundary edge. With
  // three or four it stays (its removal would orphan or pinch a vertex).
  std::map<Face, int> face_count;
  std::map<std::pair<int, int>, int> edge_on_boundary;
  std::vector<int> vertex_on_boundary(pts.size(), 0);
  for (const auto& t : tets)
    for (int i = 0; i < 4; ++i) ++face_count[sorted(outward_face(t, i))];
  auto mark_boundary = [&](const Face& f, int delta) {
    for (int k = 0; k < 3; ++k) {
      edge_on_boundary[std::minmax(f[k], f[(k + 1) % 3])] += delta;
      vertex_on_boundary[f[k]] += delta;
    }
  };
  for (const auto& [f, c] : face_count)
    if (c == 1) mark_boundary(f, +1);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t t = 0; t < tets.size(); ++t) {
      if (!alive[t] || quality[t] >= opts.min_quality) continue;
      const auto& v = tets[t];
      int on[4], nb = 0;
      for (int i = 0; i < 4; ++i) nb += on[i] = face_count[sorted(outward_face(v, i))] == 1;
      bool orphan = false;
      for (int x : v) orphan |= uses[x] == 1;
      if (nb == 0 || nb > 2 || orphan) continue;
      // Only slivers lying on the surface (centroid within a tenth of their longest edge from it):
      // the thin tets that span the inside from one side to the other are slivers too, and
      // peeling them would dig pits deep into the body.
      double longest = 0;
      for (int i = 0; i < 4; ++i)
        for (int k = i + 1; k < 4; ++k) longest = std::max(longest, (pts[v[i]] - pts[v[k]]).norm());
      if (!near.within(0.25 * (pts[v[0]] + pts[v[1]] + pts[v[2]] + pts[v[3]]), 0.1 * longest)) continue;
      if (nb == 1) {
        const int i = static_cast<int>(std::find(on, on + 4, 1) - on);
        if (vertex_on_boundary[v[i]] > 0) continue;
      } else {
        int ij[2], m = 0;
        for (int i = 0; i < 4; ++i)
          if (on[i]) ij[m++] = i;
        if (edge_on_boundary[std::minmax(v[ij[0]], v[ij[1]])] > 0) continue;
      }
      alive[t] = 0;
      for (int x : v) --uses[x];
      for (int i = 0; i < 4; ++i) {
        const Face f = sorted(outward_face(v, i));
        int& c = face_count[f];
        mark_boundary(f, c == 1 ? -1 : +1);  // a boundary face disappears; an inner one is exposed
        --c;
      }
      ++rep.slivers_removed;
      changed = true;
    }
  }
  // 6. Compact: used vertices in order.
  TetMesh mesh;
  std::vector<int> index(pts.size(), -1);
  for (std::size_t t = 0; t < tets.size(); ++t)
    if (alive[t])
      for (int v : tets[t]) index[v] = 0;
  for (std::size_t v = 0; v < pts.size(); ++v)
    if (index[v] == 0) {
      index[v] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.push_back(pts[v]);
    }
  for (std::size_t t = 0; t < tets.size(); ++t) {
    if (!alive[t]) continue;
    std::array<int, 4> m{};
    for (int k = 0; k < 4; ++k) m[k] = index[tets[t][k]];
    mesh.tets.push_back(m);
  }
  // Report: quality, volume, boundary.
  rep.tets = mesh.tets.size();
  rep.vertices = mesh.vertices.size();
  rep.min_radius_ratio = 1;
  rep.min_dihedral_deg = 180;
  double sum_q = 0;
  std::map<Face, std::vector<Face>> faces;  // sorted -> outward copies
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& m = mesh.tets[t];
    const double v = mesh.tet_volume(t);
    if (!(v > 0)) ++rep.inverted;
    rep.tet_volume += v;
    const TetQuality q = tet_quality(mesh.vertices[m[0]], mesh.vertices[m[1]], mesh.vertices[m[2]], mesh.vertices[m[3]]);
    rep.min_radius_ratio = std::min(rep.min_radius_ratio, q.radius_ratio);
    rep.min_dihedral_deg = std::min(rep.min_dihedral_deg, q.min_dihedral_deg);
    rep.max_dihedral_deg = std::max(rep.max_dihedral_deg, q.max_dihedral_deg);
    sum_q += q.radius_ratio;
    if (q.radius_ratio < opts.min_quality) ++rep.slivers_kept;
    for (int i = 0; i < 4; ++i) {
      const Face f = outward_face(m, i);
      faces[sorted(f)].push_back(f);
    }
  }
  if (rep.inverted) throw NumericalError("tetra: " + std::to_string(rep.inverted) + " inverted tets were kept");
  rep.mean_radius_ratio = mesh.tets.empty() ? 0 : sum_q / static_cast<double>(mesh.tets.size());
  for (const auto& [key, copies] : faces)
    if (copies.size() == 1) mesh.faces.push_back(copies[0]);
  // Surface triangles kept: input triangles (in the compacted numbering) that are boundary faces.
  std::map<Face, int> boundary;
  for (const auto& f : mesh.faces) boundary[sorted(f)] = 1;
  std::size_t kept = 0;
  for (const auto& f : surface.triangles) {
    Face g{index[f[0]], index[f[1]], index[f[2]]};
    if (g[0] >= 0 && g[1] >= 0 && g[2] >= 0 && boundary.count(sorted(g))) ++kept;
  }
  rep.surface_faces_kept = surface.triangles.empty() ? 0 : static_cast<double>(kept) / static_cast<double>(surface.triangles.size());
  // Non-manifold boundary edges (≠ 2 boundary faces) and vertices (boundary fan not one piece).
  std::map<std::pair<int, int>, int> edge_count;
  std::vector<std::vector<int>> fan(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const auto& f = mesh.faces[i];
    for (int k = 0; k < 3; ++k) {
      ++edge_count[std::minmax(f[k], f[(k + 1) % 3])];
      fan[f[k]].push_back(static_cast<int>(i));
    }
  }
  for (const auto& [e, c] : edge_count) rep.non_manifold_edges += (c != 2);
  for (const auto& ts : fan) rep.non_manifold_vertices += !one_fan(mesh.faces, ts);
  // Components: union-find over tets sharing a face.
  std::vector<int> parent(mesh.tets.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<Face, int> first_tet;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    for (int i = 0; i < 4; ++i) {
      auto [it, fresh] = first_tet.emplace(sorted(outward_face(mesh.tets[t], i)), static_cast<int>(t));
      if (!fresh) parent[find(static_cast<int>(t))] = find(it->second);
    }
  for (std::size_t i = 0; i < parent.size(); ++i) rep.components += (find(static_cast<int>(i)) == static_cast<int>(i));
  if (out) *out = rep;
  return mesh;
}

}  // namespace softmarch::ref
