// Parametric tessellations with Hausdorff bounds.
//
// Shapes of revolution (sphere, torus, capsule, capped cylinder, capped cone) are a profile curve in
// the (ρ, y) half-plane revolved about y in M steps. Let S be the true surface, S' the revolution of
// the profile *polyline*, and T the mesh. Revolution preserves meridian distances, so
// H(S, S') ≤ e_p, the polyline's error (a circular arc of radius r cut into steps of angle Δθ
// deviates from its chords by r(1 − cos(Δθ/2)); straight pieces by 0). Each band of S' is a frustum
// whose quads between angles φ_j and φ_j+1 are planar isosceles trapezoids, deviating from the
// frustum by at most ρ_max(1 − cos(π/M)). By the triangle inequality H(S, T) ≤ e_p + ρ_max(1 − cos(π/M)).
//
// Boxes and round boxes map the surface of the outer box onto the shape by the nearest-point
// projection onto the inner box (b − r) pushed out by r; grid lines sit at ±(b − r), so every cell is
// flat, on a quarter cylinder, or on a sphere octant of radius r, and a triangle of circumradius R_c
// inscribed in a sphere or cylinder of radius r deviates from it by at most r − sqrt(r² − R_c²).
//
// The ellipsoid is the unit-sphere mesh mapped by D = diag(radii): H(DS, DT) ≤ ‖D‖ H(S, T) =
// max(radii) · H_unit. The octahedron is exact (8 triangles). A uniform scale s multiplies the bound.
#include "core/tessellate.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>

namespace softmarch {
namespace {

int steps_for(double rel, double span_angle) {
  // smallest n with 1 − cos(span/(2n)) ≤ rel, i.e. span/(2n) ≤ acos(1 − rel)
  const double half = std::acos(std::max(-1.0, 1.0 - rel));
  // Clamped as a double: a rel so small that 1 − rel rounds to 1 gives half = 0 and an infinite
  // count, which cast to int first would be undefined.
  const double n = std::ceil(span_angle / (2.0 * half));
  return n >= 1024 || !(n == n) ? 1024 : std::max(2, static_cast<int>(n));
}

void orient_outward(Mesh& m) {
  if (m.signed_volume() < 0)
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
}

// Revolves a profile (ρ, y) about the y axis in M steps. Points with ρ == 0 are poles. `closed`
// joins the last profile point to the first (a torus).
Mesh revolve(const std::vector<Vec2d>& profile, int M, bool closed) {
  Mesh m;
  std::vector<std::vector<int>> ring(profile.size());
  for (std::size_t i = 0; i < profile.size(); ++i) {
    const double rho = profile[i].x(), y = profile[i].y();
    if (rho == 0.0) {
      ring[i] = {static_cast<int>(m.vertices.size())};
      m.vertices.emplace_back(0.0, y, 0.0);
    } else {
      for (int j = 0; j < M; ++j) {
        const double phi = 2.0 * kPi * j / M;
        ring[i].push_back(static_cast<int>(m.vertices.size()));
        m.vertices.emplace_back(rho * std::cos(phi), y, rho * std::sin(phi));
      }
    }
  }
  const std::size_t n = profile.size();
  for (std::size_t i = 0; i + (closed ? 0 : 1) < n; ++i) {
    const auto& A = ring[i];
    const auto& B = ring[(i + 1) % n];
    for (int j = 0; j < M; ++j) {
      const int j1 = (j + 1) % M;
      if (A.size() == 1 && B.size() == 1) break;
      if (A.size() == 1) {
        m.triangles.push_back({A[0], B[j1], B[j]});
      } else if (B.size() == 1) {
        m.triangles.push_back({A[j], A[j1], B[0]});
      } else {
        m.triangles.push_back({A[j], A[j1], B[j1]});
        m.triangles.push_back({A[j], B[j1], B[j]});
      }
    }
  }
  orient_outward(m);
  return m;
}

// Arc of radius r about centre c from angle t0 to t1 (radians, in the (ρ, y) plane, angle from +ρ),
// in `steps` pieces; appends points (the first one too).
void arc(std::vector<Vec2d>& out, Vec2d c, double r, double t0, double t1, int steps) {
  for (int i = 0; i <= steps; ++i) {
    const double t = t0 + (t1 - t0) * i / steps;
    Vec2d p = c + r * Vec2d(std::cos(t), std::sin(t));
    if (std::abs(p.x()) < 1e-15 * r) p.x() = 0.0;
    if (out.empty() || (out.back() - p).norm() > 1e-15 * r) out.push_back(p);
  }
}

double circumradius(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const double la = (b - c).norm(), lb = (a - c).norm(), lc = (a - b).norm();
  const double area2 = (b - a).cross(c - a).norm();
  return area2 > 0 ? la * lb * lc / (2.0 * area2) : kInf;
}

// Round box (r > 0) or box (r == 0) with half extents b: see the file comment.
Tessellation box_mesh(const Vec3d& b, double r, double rel) {
  const int nr = r > 0 ? steps_for(rel, kPi / 2) : 0;
  std::array<std::vector<double>, 3> coord;
  for (int a = 0; a < 3; ++a) {
    auto& c = coord[a];
    const double inner = b[a] - r;
    c.push_back(-b[a]);
    for (int i = 1; i < nr; ++i) c.push_back(-b[a] + r * i / nr);
    if (r > 0) c.push_back(-inner);
    if (r > 0 && inner > 0) c.push_back(inner);  // r == 0: the faces are single cells [-b, b]
    for (int i = 1; i < nr; ++i) c.push_back(inner + r * i / nr);
    c.push_back(b[a]);
  }
  Tessellation t;
  std::map<std::array<int, 3>, int> index;
  const Vec3d inner = b.array() - r;
  auto vertex = [&](std::array<int, 3> ijk) {
    auto [it, fresh] = index.try_emplace(ijk, static_cast<int>(t.mesh.vertices.size()));
    if (fresh) {
      const Vec3d p(coord[0][ijk[0]], coord[1][ijk[1]], coord[2][ijk[2]]);
      if (r > 0) {
        const Vec3d q = p.cwiseMax(-inner).cwiseMin(inner);
        t.mesh.vertices.push_back(q + r * (p - q).normalized());
      } else {
        t.mesh.vertices.push_back(p);
      }
    }
    return it->second;
  };
  double worst = 0;
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      const int ia = side ? static_cast<int>(coord[a].size()) - 1 : 0;
      for (std::size_t i = 0; i + 1 < coord[u].size(); ++i)
        for (std::size_t j = 0; j + 1 < coord[v].size(); ++j) {
          std::array<int, 3> k00{}, k10{}, k11{}, k01{};
          k00[a] = k10[a] = k11[a] = k01[a] = ia;
          k00[u] = k01[u] = static_cast<int>(i);
          k10[u] = k11[u] = static_cast<int>(i + 1);
          k00[v] = k10[v] = static_cast<int>(j);
          k01[v] = k11[v] = static_cast<int>(j + 1);
          const int q[4] = {vertex(k00), vertex(k10), vertex(k11), vertex(k01)};
          auto rounded = [&](int axis, std::size_t cell) {
            return r > 0 && (coord[axis][cell] >= inner[axis] || coord[axis][cell + 1] <= -inner[axis]);
          };
          const bool round_u = rounded(u, i), round_v = rounded(v, j);
          for (const auto& tri : {std::array<int, 3>{q[0], q[1], q[2]}, std::array<int, 3>{q[0], q[2], q[3]}}) {
            const Vec3d& A = t.mesh.vertices[tri[0]];
            const Vec3d& B = t.mesh.vertices[tri[1]];
            const Vec3d& C = t.mesh.vertices[tri[2]];
            Vec3d outward = Vec3d::Zero();
            outward[a] = side ? 1.0 : -1.0;
            std::array<int, 3> oriented = tri;
            if ((B - A).cross(C - A).dot(outward) < 0) std::swap(oriented[1], oriented[2]);
            t.mesh.triangles.push_back(oriented);
            if (r > 0 && (round_u || round_v)) {
              double chord_or_rc;
              if (round_u && round_v) {
                chord_or_rc = circumradius(A, B, C);  // sphere octant of radius r
              } else {
                // quarter cylinder whose axis is the flat direction: project it out and take the
                // largest half-chord of the projected triangle.
                const int axis = round_u ? v : u;
                auto flat = [axis](Vec3d x) { x[axis] = 0; return x; };
                chord_or_rc = 0.5 * std::max({(flat(A) - flat(B)).norm(), (flat(B) - flat(C)).norm(),
                                              (flat(A) - flat(C)).norm()});
              }
              const double rc = std::min(chord_or_rc, r);
              worst = std::max(worst, r - std::sqrt(r * r - rc * rc));
            }
          }
        }
    }
  }
  t.hausdorff_bound = worst;
  t.derivation = r > 0 ? "max over triangles of r - sqrt(r^2 - c^2): c the half-chord (cylinder parts) or circumradius (sphere parts); flat parts exact"
                       : "exact: planar faces";
  return t;
}

// Unit-radius UV sphere with the bound from the file comment.
Tessellation sphere_mesh(double r, double rel) {
  const int N = steps_for(rel, kPi), M = steps_for(rel, 2 * kPi);
  std::vector<Vec2d> prof;
  arc(prof, Vec2d::Zero(), r, -kPi / 2, kPi / 2, N);
  Tessellation t;
  t.mesh = revolve(prof, M, false);
  t.hausdorff_bound = r * (1 - std::cos(kPi / (2 * N))) + r * (1 - std::cos(kPi / M));
  t.derivation = "profile arc r(1-cos(dtheta/2)) + revolution r(1-cos(pi/M))";
  return t;
}

Tessellation local_mesh(const SdfNode& n, double rel) {
  Tessellation t;
  switch (n.kind) {
    case SdfKind::Sphere: return sphere_mesh(n.radius, rel);
    case SdfKind::Box: return box_mesh(n.half_extents, 0.0, rel);
    case SdfKind::RoundBox: return box_mesh(n.half_extents, n.radius, rel);
    case SdfKind::Ellipsoid: {
      t = sphere_mesh(1.0, rel);
      for (Vec3d& v : t.mesh.vertices) v = v.cwiseProduct(n.radii);
      t.hausdorff_bound *= n.radii.maxCoeff();
      t.derivation = "unit sphere bound times max(radii) (operator norm of diag(radii))";
      return t;
    }
    case SdfKind::Octahedron: {
      const double s = n.size;
      t.mesh.vertices = {{s, 0, 0}, {-s, 0, 0}, {0, s, 0}, {0, -s, 0}, {0, 0, s}, {0, 0, -s}};
      for (int x : {0, 1})
        for (int y : {2, 3})
          for (int z : {4, 5}) t.mesh.triangles.push_back({x, y, z});
      for (auto& tri : t.mesh.triangles) {
        const Vec3d& A = t.mesh.vertices[tri[0]];
        if ((t.mesh.vertices[tri[1]] - A).cross(t.mesh.vertices[tri[2]] - A).dot(A) < 0) std::swap(tri[1], tri[2]);
      }
      t.derivation = "exact: planar faces";
      return t;
    }
    case SdfKind::Torus: {
      const double R = n.major_radius, r = n.minor_radius;
      const int N = steps_for(rel, 2 * kPi), M = steps_for(rel * r / (R + r), 2 * kPi);
      std::vector<Vec2d> prof;
      arc(prof, Vec2d(R, 0), r, 0, 2 * kPi, N);
      prof.pop_back();  // the loop closes itself
      t.mesh = revolve(prof, M, true);
      t.hausdorff_bound = r * (1 - std::cos(kPi / N)) + (R + r) * (1 - std::cos(kPi / M));
      t.derivation = "profile circle r(1-cos(pi/N)) + revolution (R+r)(1-cos(pi/M))";
      return t;
    }
    case SdfKind::Capsule: {
      const double r = n.radius, L = (n.b - n.a).norm();
      const int N = steps_for(rel, kPi / 2), M = steps_for(rel, 2 * kPi);
      std::vector<Vec2d> prof;
      arc(prof, Vec2d(0, -L / 2), r, -kPi / 2, 0, N);
      arc(prof, Vec2d(0, L / 2), r, 0, kPi / 2, N);
      t.mesh = revolve(prof, M, false);
      t.hausdorff_bound = r * (1 - std::cos(kPi / (4 * N))) + r * (1 - std::cos(kPi / M));
      t.derivation = "hemisphere arcs r(1-cos(dtheta/2)) + revolution r(1-cos(pi/M))";
      // Orient: local y axis → (b − a), centre → (a + b)/2.
      const Vec3d axis = L > 0 ? Vec3d((n.b - n.a) / L) : Vec3d::UnitY();
      const Mat3d Rm = Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitY(), axis).toRotationMatrix();
      const Vec3d c = 0.5 * (n.a + n.b);
      for (Vec3d& v : t.mesh.vertices) v = c + Rm * v;
      return t;
    }
    case SdfKind::CappedCylinder: {
      const double r = n.radius, h = n.half_height;
      const int M = steps_for(rel, 2 * kPi);
      t.mesh = revolve({{0, -h}, {r, -h}, {r, h}, {0, h}}, M, false);
      t.hausdorff_bound = r * (1 - std::cos(kPi / M));
      t.derivation = "straight profile, revolution r(1-cos(pi/M))";
      return t;
    }
    case SdfKind::CappedCone: {
      const double h = n.half_height, r1 = n.radius_bottom, r2 = n.radius_top, rmax = std::max(r1, r2);
      const int M = steps_for(rel, 2 * kPi);
      std::vector<Vec2d> prof{{0, -h}};
      if (r1 > 0) prof.emplace_back(r1, -h);
      if (r2 > 0) prof.emplace_back(r2, h);
      prof.emplace_back(0, h);
      t.mesh = revolve(prof, M, false);
      t.hausdorff_bound = rmax * (1 - std::cos(kPi / M));
      t.derivation = "straight profile, revolution max(r1,r2)(1-cos(pi/M))";
      return t;
    }
    default: break;
  }
  return t;
}

}  // namespace

std::optional<Tessellation> tessellate(const SdfNode& node, double relative_error, std::string* why) {
  if (!is_primitive(node.kind)) {
    if (why) *why = std::string("no parametric tessellation for the operator '") + to_string(node.kind) + "'";
    return std::nullopt;
  }
  if (node.kind == SdfKind::Plane) {
    if (why) *why = "a plane is unbounded: it has no closed tessellation";
    return std::nullopt;
  }
  Tessellation t = local_mesh(node, relative_error);
  const Mat3d R = node.transform.rotation();
  const double s = node.transform.scale;
  for (Vec3d& v : t.mesh.vertices) v = node.transform.translate + R * (s * v);
  t.hausdorff_bound *= s;
  return t;
}

}  // namespace softmarch

namespace softmarch {

std::vector<Vec3d> corner_normals(const Mesh& mesh, double crease_deg) {
  const std::size_t nt = mesh.triangles.size();
  std::vector<Vec3d> face(nt);  // area-weighted (length = 2·area)
  std::vector<std::vector<int>> around(mesh.vertices.size());
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    face[t] = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]]).cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    for (int k : tri) around[static_cast<std::size_t>(k)].push_back(static_cast<int>(t));
  }
  const double cos_crease = std::cos(crease_deg * kPi / 180.0);
  // The angle of triangle u at vertex v.
  auto corner_angle = [&](int u, int v) {
    const auto& tri = mesh.triangles[static_cast<std::size_t>(u)];
    int k = 0;
    while (tri[static_cast<std::size_t>(k)] != v) ++k;
    const Vec3d& p = mesh.vertices[static_cast<std::size_t>(v)];
    const Vec3d a = mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>((k + 1) % 3)])] - p;
    const Vec3d b = mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>((k + 2) % 3)])] - p;
    return std::atan2(a.cross(b).norm(), a.dot(b));
  };
  std::vector<Vec3d> out(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const Vec3d ft = face[t].normalized();
    for (int k = 0; k < 3; ++k) {
      Vec3d sum = Vec3d::Zero();
      const int v = mesh.triangles[t][static_cast<std::size_t>(k)];
      for (int u : around[static_cast<std::size_t>(v)]) {
        const Vec3d fu = face[static_cast<std::size_t>(u)].normalized();
        if (fu.dot(ft) >= cos_crease) sum += corner_angle(u, v) * fu;
      }
      out[3 * t + static_cast<std::size_t>(k)] = sum.norm() > 0 ? Vec3d(sum.normalized()) : ft;
    }
  }
  return out;
}

std::optional<std::vector<SceneObjectMesh>> tessellate_world(const SdfNode& root, double relative_error,
                                                              bool spheres_as_meshes, const Vec3d& centre,
                                                              double plane_half_size, std::string* why,
                                                              const ObjectMesher& mesher) {
  std::vector<const SdfNode*> nodes;
  union_objects(root, &nodes);
  std::vector<SceneObjectMesh> out;
  for (const SdfNode* n : nodes) {
    SceneObjectMesh o;
    if (n->color) o.color = *n->color;
    if (n->kind == SdfKind::Sphere && !spheres_as_meshes) {
      o.analytic_sphere = true;
      o.sphere << n->transform.translate, n->radius * n->transform.scale;
    } else if (n->kind == SdfKind::Plane) {
      // n·x = o in world space: local normal and offset through the transform (rotation, scale).
      const Vec3d nw = n->transform.rotation() * n->normal;
      const double ow = n->offset * n->transform.scale + nw.dot(n->transform.translate);
      const Vec3d c = centre - (nw.dot(centre) - ow) * nw;  // the centre projected on the plane
      const Vec3d a = (std::abs(nw.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY()).cross(nw).normalized();
      const Vec3d b = nw.cross(a);
      const double h = plane_half_size;
      o.mesh.vertices = {c - h * a - h * b, c + h * a - h * b, c + h * a + h * b, c - h * a + h * b};
      o.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
      if ((o.mesh.vertices[1] - o.mesh.vertices[0]).cross(o.mesh.vertices[2] - o.mesh.vertices[0]).dot(nw) < 0)
        for (auto& t : o.mesh.triangles) std::swap(t[1], t[2]);
      o.normals = corner_normals(o.mesh);
    } else {
      std::string w;
      std::optional<Tessellation> t;
      if (is_primitive(n->kind)) {
        t = tessellate(*n, relative_error, &w);
      } else if (mesher) {
        t = mesher(*n, &w);
        if (!t) {
          if (why) *why = w;
          return std::nullopt;
        }
      } else {
        w = "an operator";
      }
      if (!t) {
        if (why) *why = n->pointer + ": " + w + " (without a level-set mesher the mesh oracles take unions of primitives)";
        return std::nullopt;
      }
      if (!n->color && t->color) o.color = *t->color;
      o.mesh = std::move(t->mesh);
      o.hausdorff_bound = t->hausdorff_bound;
      o.normals = corner_normals(o.mesh);
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace softmarch
