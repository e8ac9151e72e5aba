#include "core/xpbd.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <unordered_map>

#include "core/error.h"
#include "core/io/formats.h"

namespace softmarch {

namespace {

double triple(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  return (b - a).cross(c - a).dot(d - a) / 6.0;
}

std::string g3(double v) {  // %.3g, for messages
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return std::string(buf);
}

}  // namespace

double rounding_share_of_volume(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2, const Vec3d& x3) {
  // ∇_k V: the gradients of V = (x1 − x0) × (x2 − x0) · (x3 − x0) / 6 (x0's is minus the others').
  const Vec3d g1 = (x2 - x0).cross(x3 - x0) / 6.0, g2 = (x3 - x0).cross(x1 - x0) / 6.0, g3 = (x1 - x0).cross(x2 - x0) / 6.0;
  const Vec3d g0 = -(g1 + g2 + g3);
  const double V = g3.dot(x3 - x0);
  double X = 0;
  for (const Vec3d* p : {&x0, &x1, &x2, &x3}) X = std::max(X, p->cwiseAbs().maxCoeff());
  const double u = std::numeric_limits<double>::epsilon() / 2;
  const double moved = u * X * (g0.lpNorm<1>() + g1.lpNorm<1>() + g2.lpNorm<1>() + g3.lpNorm<1>());
  return moved / std::abs(V);  // inf for V = 0, NaN for a non-finite corner
}

Mat3d tet_shape_matrix(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2, const Vec3d& x3) {
  Mat3d m;
  m.col(0) = x1 - x0;
  m.col(1) = x2 - x0;
  m.col(2) = x3 - x0;
  return m;
}

std::vector<SoftBodyRange> body_ranges(const SoftBodyWorld& w) {
  if (!w.bodies.empty()) return w.bodies;
  SoftBodyRange r;
  r.vertex_end = static_cast<int>(w.x.size());
  r.edge_end = static_cast<int>(w.edges.size());
  r.tet_end = static_cast<int>(w.tets.size());
  return {r};
}

void add_body(SoftBodyWorld& w, const TetMesh& mesh, const Body& body, const std::string& where) {
  if (mesh.tets.empty()) throw InputError(body.mesh, 0, where, "the tet mesh has no tets");
  // The body's own pointer (where names its mesh key): errors of placement and density name theirs.
  const std::string body_ptr = where.size() > 5 && where.compare(where.size() - 5, 5, "/mesh") == 0 ? where.substr(0, where.size() - 5) : where;
  const int base = static_cast<int>(w.x.size());
  const int n = static_cast<int>(mesh.vertices.size());
  SoftBodyRange r;
  r.vertex_begin = base;
  r.vertex_end = base + n;
  r.tet_begin = static_cast<int>(w.tets.size());
  r.edge_begin = static_cast<int>(w.edges.size());
  r.static_friction = body.static_friction;
  r.dynamic_friction = body.dynamic_friction;

  // Placement, as for SDF nodes: x_world = translate + R (scale x_local).
  Transform placement;
  placement.translate = body.translate;
  placement.rotate_deg = body.rotate_deg;
  placement.scale = body.scale;
  const Mat3d R = placement.rotation();
  std::vector<double> mass(static_cast<std::size_t>(n), 0.0);
  for (const Vec3d& p : mesh.vertices) {
    w.x.push_back(body.translate + R * (body.scale * p));
    w.v.push_back(body.velocity);
  }

  const bool nh = body.young_modulus.has_value();
  double mu = 0, lambda_snh = 0;
  if (nh) {
    // Lamé parameters of (E, ν), then λ' = λ + μ (Smith et al. 2018, eq. 13): the stable
    // Neo-Hookean energy with λ' linearizes to linear elasticity with μ and λ.
    const double E = *body.young_modulus, nu = *body.poisson_ratio;
    mu = E / (2 * (1 + nu));
    const double lambda = E * nu / ((1 + nu) * (1 - 2 * nu));
    lambda_snh = lambda + mu;
  }

  std::vector<std::pair<int, int>> edge_list;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    std::array<int, 4> g{};
    for (int k = 0; k < 4; ++k) g[static_cast<std::size_t>(k)] = base + mesh.tets[t][static_cast<std::size_t>(k)];
    const double V0 = triple(w.x[static_cast<std::size_t>(g[0])], w.x[static_cast<std::size_t>(g[1])],
                             w.x[static_cast<std::size_t>(g[2])], w.x[static_cast<std::size_t>(g[3])]);
    if (!(V0 > 0) || !std::isfinite(V0)) {
      // Where the mesh's own tet is sound, the placement lost it: a scale that overflows or
      // underflows its volume, or coordinates so far out that rounding flattens it.
      const auto& q = mesh.tets[t];
      const double V_mesh = triple(mesh.vertices[static_cast<std::size_t>(q[0])], mesh.vertices[static_cast<std::size_t>(q[1])],
                                   mesh.vertices[static_cast<std::size_t>(q[2])], mesh.vertices[static_cast<std::size_t>(q[3])]);
      const double V_scaled = V_mesh * body.scale * body.scale * body.scale;
      if (V_mesh > 0 && std::isfinite(V_mesh) && !(V_scaled > 0 && std::isfinite(V_scaled)))
        throw InputError(body.mesh, 0, body_ptr + "/scale",
                         "scale " + g3(body.scale) + " takes tet " + std::to_string(t) + "'s volume of " + g3(V_mesh) +
                             " m^3 out of the range of doubles");
      if (V_mesh > 0 && std::isfinite(V_mesh)) {
        double far = 0;
        for (int k = 0; k < 4; ++k) far = std::max(far, w.x[static_cast<std::size_t>(g[static_cast<std::size_t>(k)])].cwiseAbs().maxCoeff());
        // The scale is to blame where the tet at scale 1 survives the same placement.
        Vec3d at1[4];
        for (int k = 0; k < 4; ++k) at1[k] = body.translate + R * mesh.vertices[static_cast<std::size_t>(q[static_cast<std::size_t>(k)])];
        const double V1 = triple(at1[0], at1[1], at1[2], at1[3]);
        const bool scale_to_blame = body.scale != 1 && V1 > 0 && std::isfinite(V1);
        throw InputError(body.mesh, 0, body_ptr + (scale_to_blame ? "/scale" : "/translate"),
                         "tet " + std::to_string(t) + " (volume " + g3(V_scaled) + " m^3) is flattened by rounding at " + g3(far) +
                             " m from the origin, where it is placed; " +
                             (scale_to_blame ? "scale it up or place it nearer the origin" : "place the body nearer the origin"));
      }
      throw InputError(body.mesh, 0, where,
                       "tet " + std::to_string(t) + " has rest volume " + std::to_string(V0) +
                           " m^3 after placement; tets must be positively oriented and not flat");
    }
    // A tet so thin that its volume is mostly the rounding of its coordinates: the first-order
    // bound on how far a rounding of each coordinate (half an ulp, u |x| ≤ u X) moves its volume,
    // u X Σ_k ‖∇_k V‖₁, against the volume itself. Past kRoundingShare its rest volume and its
    // edges' strains are noise that no backend can hold to the physics tests' 0.1% (a sliver 1e-20
    // m high stepped on to an edge strain of 8.8e15 with no word of why).
    {
      const Vec3d* c[4] = {&w.x[static_cast<std::size_t>(g[0])], &w.x[static_cast<std::size_t>(g[1])],
                           &w.x[static_cast<std::size_t>(g[2])], &w.x[static_cast<std::size_t>(g[3])]};
      const double share = rounding_share_of_volume(*c[0], *c[1], *c[2], *c[3]);
      if (!(share <= kRoundingShare)) {
        Vec3d at0[4];  // the same tet about its first corner: is the shape to blame, or the placement?
        for (int k = 0; k < 4; ++k) at0[k] = *c[k] - *c[0];
        const bool shape = !(rounding_share_of_volume(at0[0], at0[1], at0[2], at0[3]) <= kRoundingShare);
        double far = 0;
        for (const Vec3d* p : c) far = std::max(far, p->cwiseAbs().maxCoeff());
        throw InputError(body.mesh, 0, shape ? where : body_ptr + "/translate",
                         "tet " + std::to_string(t) + " (volume " + g3(V0) + " m^3) is flat within rounding: rounding its coordinates " +
                             (shape ? "" : "at " + g3(far) + " m from the origin ") + "can change its volume by " + g3(share) +
                             " of itself, more than " + g3(kRoundingShare) + "; " +
                             (shape ? "it is too thin for its size (or too long for its width): remesh it" : "place the body nearer the origin"));
      }
    }
    w.tets.push_back(g);
    w.tet_rest_volume.push_back(V0);
    w.volume_compliance.push_back(nh ? -1.0 : body.volume_compliance);
    const Mat3d Dm = tet_shape_matrix(w.x[static_cast<std::size_t>(g[0])], w.x[static_cast<std::size_t>(g[1])],
                                  w.x[static_cast<std::size_t>(g[2])], w.x[static_cast<std::size_t>(g[3])]);
    w.tet_inv_rest.push_back(Dm.inverse());
    w.nh_mu.push_back(mu);
    w.nh_lambda.push_back(lambda_snh);
    // Mass lumping: density · V0 / 4 to each corner.
    for (int k = 0; k < 4; ++k) mass[static_cast<std::size_t>(mesh.tets[t][static_cast<std::size_t>(k)])] += body.density * V0 / 4;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        const int i = g[static_cast<std::size_t>(a)], j = g[static_cast<std::size_t>(b)];
        edge_list.emplace_back(std::min(i, j), std::max(i, j));
      }
  }
  std::vector<char> in_tet(static_cast<std::size_t>(n), 0);
  for (const auto& q : mesh.tets)
    for (int k : q) in_tet[static_cast<std::size_t>(k)] = 1;
  for (int i = 0; i < n; ++i) {
    if (!in_tet[static_cast<std::size_t>(i)])
      throw InputError(body.mesh, 0, where, "vertex " + std::to_string(i) + " is in no tet, so it has no mass");
    // A density that underflows or overflows the lumped mass, or its inverse.
    const double m = mass[static_cast<std::size_t>(i)];
    if (!(m >= std::numeric_limits<double>::min() && std::isfinite(m) && std::isfinite(1.0 / m)))
      throw InputError(body.mesh, 0, body_ptr + "/density",
                       "density " + g3(body.density) + " kg/m^3 gives vertex " + std::to_string(i) + " a mass of " + g3(m) +
                           " kg, outside the range of doubles");
    w.inv_mass.push_back(1.0 / mass[static_cast<std::size_t>(i)]);
  }
  // One distance constraint per unique edge, in sorted order (deterministic).
  std::sort(edge_list.begin(), edge_list.end());
  edge_list.erase(std::unique(edge_list.begin(), edge_list.end()), edge_list.end());
  for (const auto& [i, j] : edge_list) {
    const double l = (w.x[static_cast<std::size_t>(i)] - w.x[static_cast<std::size_t>(j)]).norm();
    // Every tet has a positive finite volume, so its edges have positive lengths; but the length
    // is the square root of a sum of squares, which overflows where coordinates pass about
    // 1.3e154 m (a mesh vertex at 1e300 m kept its tets' volumes finite, and the edge's rest
    // length became inf; the reference then stepped it to NaN energies). Such a tet is now refused
    // above as flat within rounding (a finite volume with an edge past 1e154 m is a needle that
    // rounding dominates), so this only guards the edges should that rule change.
    if (!std::isfinite(l))
      throw InputError(body.mesh, 0, where,
                       "edge (" + std::to_string(i - base) + ", " + std::to_string(j - base) + ") has no finite length after placement: " +
                           "its vertices lie so far from each other (" + g3(w.x[static_cast<std::size_t>(i)].cwiseAbs().maxCoeff()) +
                           " and " + g3(w.x[static_cast<std::size_t>(j)].cwiseAbs().maxCoeff()) +
                           " m from the origin) that the square of their distance overflows a double");
    w.edges.push_back({i, j});
    w.edge_rest.push_back(l);
    w.edge_compliance.push_back(nh ? -1.0 : body.edge_compliance);
  }
  // Boundary triangles: tet faces that appear once, outward. For a positive tet (a, b, c, d) the
  // outward faces are (a, c, b), (a, b, d), (b, c, d), (a, d, c). A face bounds one tet (boundary)
  // or two, one on each side, so that the second sees it turned the other way. A tet listed twice
  // or a face in three tets is refused: the mass there would be counted twice and the surface
  // would have holes where the repeated faces drop out (body contacts test vertices against it).
  // Two tets on the same side of their common face overlap too, but the surface stays closed; such
  // pairs are counted (SoftBodyRange::overlapping_pairs) for `simulate` to warn about, as public
  // meshes have them around slivers (the Ten Minute Physics dragon: 9 pairs, tets 1459 and 2953).
  struct FaceUse {
    int count = 0;
    std::array<int, 3> tri{};
    int tet = -1;  // the first tet that has it
  };
  auto same_turn = [](const std::array<int, 3>& a, const std::array<int, 3>& b) {
    for (int k = 0; k < 3; ++k)
      if (a[0] == b[static_cast<std::size_t>(k)] && a[1] == b[static_cast<std::size_t>((k + 1) % 3)] &&
          a[2] == b[static_cast<std::size_t>((k + 2) % 3)])
        return true;
    return false;
  };
  auto face_name = [&](const std::array<int, 3>& key) {
    return "(" + std::to_string(key[0] - base) + ", " + std::to_string(key[1] - base) + ", " + std::to_string(key[2] - base) + ")";
  };
  std::map<std::array<int, 4>, int> vertex_sets;  // the first tet of each set of four vertices
  for (std::size_t t = static_cast<std::size_t>(r.tet_begin); t < w.tets.size(); ++t) {
    std::array<int, 4> key = w.tets[t];
    std::sort(key.begin(), key.end());
    const int local_t = static_cast<int>(t) - r.tet_begin;
    const auto [it, fresh] = vertex_sets.try_emplace(key, local_t);
    if (!fresh)
      throw InputError(body.mesh, 0, where,
                       "tets " + std::to_string(it->second) + " and " + std::to_string(local_t) +
                           " have the same four vertices; a tet mesh lists each tet once");
  }
  std::map<std::array<int, 3>, FaceUse> faces;
  for (std::size_t t = static_cast<std::size_t>(r.tet_begin); t < w.tets.size(); ++t) {
    const auto& q = w.tets[t];
    const int local_t = static_cast<int>(t) - r.tet_begin;
    const std::array<std::array<int, 3>, 4> f{{{q[0], q[2], q[1]}, {q[0], q[1], q[3]}, {q[1], q[2], q[3]}, {q[0], q[3], q[2]}}};
    for (const auto& tri : f) {
      std::array<int, 3> key = tri;
      std::sort(key.begin(), key.end());
      FaceUse& use = faces[key];
      if (use.count == 0) {
        use.tri = tri;
        use.tet = local_t;
      } else if (use.count >= 2) {
        throw InputError(body.mesh, 0, where,
                         "face " + face_name(key) + " belongs to three tets or more (tet " + std::to_string(local_t) +
                             " and two before it, the first tet " + std::to_string(use.tet) +
                             "); a face of a tet mesh bounds at most two tets");
      } else if (same_turn(use.tri, tri)) {
        if (r.overlapping_pairs++ == 0) {
          r.first_overlap = {use.tet, local_t};
          r.first_overlap_face = {key[0] - base, key[1] - base, key[2] - base};
        }
      }
      ++use.count;
    }
  }
  for (const auto& [key, use] : faces)
    if (use.count == 1) r.surface.push_back(use.tri);
  r.tet_end = static_cast<int>(w.tets.size());
  r.edge_end = static_cast<int>(w.edges.size());
  w.bodies.push_back(std::move(r));
}

NeoHookeanStiffness neo_hookean_stiffness(const SoftBodyWorld& world) {
  NeoHookeanStiffness out;
  const double h = world.physics.dt / world.physics.substeps;
  for (std::size_t t = 0; t < world.tets.size(); ++t) {
    if (!(world.nh_mu[t] > 0)) continue;
    const Mat3d& Dm_inv = world.tet_inv_rest[t];
    double sum = 0;
    Vec3d g0 = Vec3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const Vec3d g = Dm_inv.row(k).transpose() / std::sqrt(3.0);
      g0 -= g;
      sum += world.inv_mass[static_cast<std::size_t>(world.tets[t][static_cast<std::size_t>(k + 1)])] * g.squaredNorm();
    }
    sum += world.inv_mass[static_cast<std::size_t>(world.tets[t][0])] * g0.squaredNorm();
    const double s = h * h * world.nh_mu[t] * world.tet_rest_volume[t] * sum;
    if (s > out.number) {
      out.number = s;
      out.tet = static_cast<int>(t);
    }
  }
  if (out.tet >= 0)
    for (std::size_t b = 0; b < world.bodies.size(); ++b)
      if (out.tet >= world.bodies[b].tet_begin && out.tet < world.bodies[b].tet_end) out.body = static_cast<int>(b);
  return out;
}

std::vector<std::array<int, 6>> tet_edge_indices(const SoftBodyWorld& world) {
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b))) << 32) | static_cast<std::uint32_t>(std::max(a, b));
  };
  std::unordered_map<std::uint64_t, int> index;
  index.reserve(world.edges.size());
  for (std::size_t e = 0; e < world.edges.size(); ++e) index.emplace(key(world.edges[e][0], world.edges[e][1]), static_cast<int>(e));
  static constexpr int kPair[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  std::vector<std::array<int, 6>> out(world.tets.size());
  for (std::size_t t = 0; t < world.tets.size(); ++t)
    for (int k = 0; k < 6; ++k) {
      const int a = world.tets[t][static_cast<std::size_t>(kPair[k][0])], b = world.tets[t][static_cast<std::size_t>(kPair[k][1])];
      const auto it = index.find(key(a, b));
      out[t][static_cast<std::size_t>(k)] = it == index.end() ? -1 : it->second;
    }
  return out;
}

SoftBodyWorld build_world(const Scene& scene) {
  SoftBodyWorld w;
  w.physics = scene.physics;
  w.sdf = scene.sdf;
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    const Body& body = scene.bodies[b];
    const std::string where = "/bodies/" + std::to_string(b) + "/mesh";
    TetMesh mesh;
    try {
      mesh = io::read_tetgen(body.mesh_path);
    } catch (const InputError& e) {
      // Say which body asked for the file, and keep the reader's file:line.
      throw InputError(scene.source, 0, where, std::string(e.what()));
    }
    add_body(w, mesh, body, where);
    pin(w, body, scene.source);
  }
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) attach(w, scene.bodies[b], static_cast<int>(b), scene.source);
  // The sweeps divide every compliance by h² (α̃ = α / h²) and multiply it by λ, which starts at
  // 0: an α̃ that overflows a double makes α̃ λ = inf · 0, NaN, in the first sweep (found by hand:
  // edge_compliance 1e308 m/N at 100 substeps, young_modulus 1e-300 Pa, whose pair's compliances
  // are 1 / (μ V0) and 1 / (λ' V0), and an attach compliance of 1e308 each stepped every backend
  // that took them to NaN in frame 1, exit code 1). Refused here, naming the key.
  const double h = w.physics.dt / w.physics.substeps, h2 = h * h;
  auto over_h2 = [&](double alpha, const std::string& pointer, const std::string& what) {
    if (std::isfinite(alpha / h2)) return;
    char buf[160];
    std::snprintf(buf, sizeof buf, " over the substep squared (h = %.3g s) overflows a double; XPBD solves with compliance / h^2", h);
    throw InputError(scene.source, 0, pointer, what + buf);
  };
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    const Body& body = scene.bodies[b];
    const std::string at = "/bodies/" + std::to_string(b);
    const SoftBodyRange& r = w.bodies[b];
    if (body.young_modulus) {  // the pair's compliances 1 / (μ V0) and 1 / (λ' V0), per tet
      for (int t = r.tet_begin; t < r.tet_end; ++t) {
        const auto u = static_cast<std::size_t>(t);
        for (double stiffness : {w.nh_mu[u], w.nh_lambda[u]})
          over_h2(1 / (stiffness * w.tet_rest_volume[u]), at + "/young_modulus",
                  "young_modulus " + g3(*body.young_modulus) + " Pa gives tet " + std::to_string(t - r.tet_begin) +
                      " (volume " + g3(w.tet_rest_volume[u]) + " m^3) a compliance of " + g3(1 / (stiffness * w.tet_rest_volume[u])) +
                      " 1/(Pa m^3), which");
      }
    } else {
      over_h2(body.edge_compliance, at + "/edge_compliance", "edge_compliance " + g3(body.edge_compliance) + " m/N");
      over_h2(body.volume_compliance, at + "/volume_compliance", "volume_compliance " + g3(body.volume_compliance) + " m^3/N");
    }
    for (const Body::AttachGroup& g : body.attach)
      over_h2(g.compliance, g.pointer + "/compliance", "compliance " + g3(g.compliance) + " m/N");
  }
  return w;
}

namespace {
// R(θ) r: r turned by |θ| about θ/|θ| (Rodrigues: r cos a + (k × r) sin a + k (k·r)(1 − cos a)).
Vec3d turn(const Vec3d& th, const Vec3d& r) {
  const double a = th.norm();
  if (!(a > 0)) return r;
  const Vec3d k = th / a;
  return r * std::cos(a) + k.cross(r) * std::sin(a) + k * (k.dot(r) * (1 - std::cos(a)));
}

// The keyframes' translation T and rotation vector θ at time t, and their rates (linear: constant
// on a segment, at a keyframe's time the next segment's; 0 after the last keyframe).
struct KeyPose {
  Vec3d T = Vec3d::Zero(), th = Vec3d::Zero(), dT = Vec3d::Zero(), dth = Vec3d::Zero();
};
KeyPose keyframe_pose(const PinMotion& m, double t) {
  KeyPose p;
  const std::vector<PinKeyframe>& k = m.keyframes;
  if (k.empty()) return p;
  // b: the first keyframe after t; the segment runs from the one before it (or t = 0, pose 0).
  const auto b = static_cast<std::size_t>(
      std::upper_bound(k.begin(), k.end(), t, [](double u, const PinKeyframe& f) { return u < f.time; }) - k.begin());
  if (b == k.size()) {
    p.T = k.back().translate;
    p.th = k.back().rotation;
    return p;
  }
  const double ta = b == 0 ? 0.0 : k[b - 1].time, tb = k[b].time;
  const Vec3d Ta = b == 0 ? Vec3d::Zero() : k[b - 1].translate, tha = b == 0 ? Vec3d::Zero() : k[b - 1].rotation;
  if (m.smooth) {
    // Cubic Hermite from keyframe b (of the list with the start pose first) to b + 1, with the
    // tangents of keyframe_tangents.
    const double d = tb - ta, u = (t - ta) / d;
    const double h00 = (2 * u - 3) * u * u + 1, h10 = ((u - 2) * u + 1) * u, h01 = (3 - 2 * u) * u * u, h11 = (u - 1) * u * u;
    const double d00 = 6 * u * (u - 1), d10 = (3 * u - 4) * u + 1, d01 = 6 * u * (1 - u), d11 = (3 * u - 2) * u;
    const KeyframeTangents ma = keyframe_tangents(m, b), mb = keyframe_tangents(m, b + 1);
    p.T = h00 * Ta + h10 * d * ma.T + h01 * k[b].translate + h11 * d * mb.T;
    p.th = h00 * tha + h10 * d * ma.th + h01 * k[b].rotation + h11 * d * mb.th;
    p.dT = (d00 * Ta + d01 * k[b].translate) / d + d10 * ma.T + d11 * mb.T;
    p.dth = (d00 * tha + d01 * k[b].rotation) / d + d10 * ma.th + d11 * mb.th;
    return p;
  }
  p.dT = (k[b].translate - Ta) / (tb - ta);
  p.dth = (k[b].rotation - tha) / (tb - ta);
  const double s = (t - ta) / (tb - ta);  // 0 at ta exactly, so the path passes each keyframe's pose
  p.T = Ta + (k[b].translate - Ta) * s;
  p.th = tha + (k[b].rotation - tha) * s;
  return p;
}

// The angular velocity (world) of R(θ(t)) for a rotation vector θ moving at θ': J(θ) θ', J the
// left Jacobian of the rotations, I + (1 − cos a)/a² [θ]× + (a − sin a)/a³ [θ]×², a = |θ|.
Vec3d angular_velocity_of(const Vec3d& th, const Vec3d& dth) {
  const double a = th.norm();
  double c1, c2;
  if (a < 1e-4) {  // the series: the closed forms lose digits to cancellation there
    c1 = 0.5 - a * a / 24;
    c2 = 1.0 / 6 - a * a / 120;
  } else {
    c1 = (1 - std::cos(a)) / (a * a);
    c2 = (a - std::sin(a)) / (a * a * a);
  }
  const Vec3d u = th.cross(dth);
  return dth + c1 * u + c2 * th.cross(u);
}
}  // namespace

KeyframeTangents keyframe_tangents(const PinMotion& m, std::size_t j) {
  const std::vector<PinKeyframe>& k = m.keyframes;
  KeyframeTangents g;
  if (j == 0 || j >= k.size()) return g;  // at rest at the start and at the last keyframe
  const double t0 = j == 1 ? 0.0 : k[j - 2].time;
  const Vec3d T0 = j == 1 ? Vec3d::Zero() : k[j - 2].translate, th0 = j == 1 ? Vec3d::Zero() : k[j - 2].rotation;
  g.T = (k[j].translate - T0) / (k[j].time - t0);
  g.th = (k[j].rotation - th0) / (k[j].time - t0);
  return g;
}

Vec3d pin_path(const PinMotion& m, const Vec3d& x0, double t) {
  const KeyPose k = keyframe_pose(m, t);
  Vec3d x = m.centre + m.velocity * t + k.T + turn(m.angular_velocity * t + k.th, x0 - m.centre);
  if (m.frequency > 0) x += m.amplitude * (std::sin(2 * kPi * m.frequency * t + m.phase) - std::sin(m.phase));
  return x;
}

Vec3d pin_path_velocity(const PinMotion& m, const Vec3d& x0, double t) {
  const KeyPose k = keyframe_pose(m, t);
  const Vec3d th = m.angular_velocity * t + k.th;
  const Vec3d omega = m.keyframes.empty() ? m.angular_velocity : angular_velocity_of(th, m.angular_velocity + k.dth);
  Vec3d v = m.velocity + k.dT + omega.cross(turn(th, x0 - m.centre));
  if (m.frequency > 0) v += m.amplitude * (2 * kPi * m.frequency * std::cos(2 * kPi * m.frequency * t + m.phase));
  return v;
}

// The vertices (mesh indices) a pin or attach group names: its listed ones in their order, then
// those of the box not listed, in mesh order, with whether each came from the box. Errors: an
// index past the mesh, a box that holds none of the body's vertices.
template <class Group>
std::pair<std::vector<int>, std::vector<char>> group_vertices(const SoftBodyWorld& w, const SoftBodyRange& r, const std::string& mesh,
                                                              const Group& g, const std::string& source) {
  const int n = r.vertex_end - r.vertex_begin;
  std::vector<int> named;
  std::vector<char> from_box;
  for (std::size_t k = 0; k < g.vertices.size(); ++k) {
    const int i = g.vertices[k];
    if (i >= n)
      throw InputError(source, 0, g.vertices_pointer + "/" + std::to_string(k),
                       "vertex " + std::to_string(i) + " is out of range: the mesh " + mesh + " has " + std::to_string(n) +
                           " vertices (0-based)");
    named.push_back(i);
    from_box.push_back(0);
  }
  if (g.box) {
    const auto& [lo, hi] = *g.box;
    std::vector<char> listed(static_cast<std::size_t>(n), 0);
    for (int i : named) listed[static_cast<std::size_t>(i)] = 1;
    int inside = 0;
    Vec3d bmin = Vec3d::Constant(std::numeric_limits<double>::infinity()), bmax = -bmin;
    for (int i = 0; i < n; ++i) {
      const Vec3d& x = w.x[static_cast<std::size_t>(r.vertex_begin + i)];
      bmin = bmin.cwiseMin(x);
      bmax = bmax.cwiseMax(x);
      if ((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all()) {
        ++inside;
        if (!listed[static_cast<std::size_t>(i)]) {
          named.push_back(i);
          from_box.push_back(1);
        }
      }
    }
    if (inside == 0) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "the box [%.6g, %.6g, %.6g] to [%.6g, %.6g, %.6g] holds none of the body's %d vertices, which the placement puts "
                    "in [%.6g, %.6g, %.6g] to [%.6g, %.6g, %.6g]",
                    lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), n, bmin.x(), bmin.y(), bmin.z(), bmax.x(), bmax.y(), bmax.z());
      throw InputError(source, 0, g.pointer + "/box", buf);
    }
  }
  return {named, from_box};
}

void pin(SoftBodyWorld& w, const Body& body, const std::string& source) {
  const SoftBodyRange& r = w.bodies.back();
  std::map<int, std::string> group_of;  // a pinned vertex (mesh index) -> its group's pointer
  for (const Body::PinGroup& g : body.pins) {
    const std::vector<int> held = group_vertices(w, r, body.mesh, g, source).first;  // mesh indices
    for (int i : held) {
      const auto [it, fresh] = group_of.emplace(i, g.pointer);
      if (!fresh)
        throw InputError(source, 0, g.pointer,
                         "vertex " + std::to_string(i) + " is in two pin groups (also in " + it->second + "); a vertex follows one path");
    }
    // A path the substeps cannot follow is refused: a turn of more than half a revolution per
    // substep, or an oscillation above half the substep rate (Nyquist's limit), would be sampled
    // as another motion (aliased). This also keeps ω t and f t finite for any time stepped.
    const double h = w.physics.dt / w.physics.substeps;
    if (g.angular_velocity.norm() * h > kPi) {
      char buf[240];
      std::snprintf(buf, sizeof buf,
                    "the pins turn by %.3g rad in a substep of %.3g s (physics.dt / physics.substeps), more than half a turn "
                    "(pi), which the substeps would sample as another motion; at most %.6g rad/s, or more substeps",
                    g.angular_velocity.norm() * h, h, kPi / h);
      throw InputError(source, 0, g.pointer + "/angular_velocity", buf);
    }
    if (g.amplitude != Vec3d::Zero() && g.frequency * 2 * h > 1) {
      char buf[240];
      std::snprintf(buf, sizeof buf,
                    "the oscillation's %.6g Hz is above half the substep rate (%.6g Hz at %.3g s a substep, physics.dt / "
                    "physics.substeps), where the substeps would sample it as a slower one; at most %.6g Hz, or more substeps",
                    g.frequency, 1 / h, h, 1 / (2 * h));
      throw InputError(source, 0, g.pointer + "/oscillation/frequency", buf);
    }
    // The keyframes: each segment's turn rate as the angular velocity's, and rates a double holds
    // (two keyframes 1e-300 s apart would not).
    PinMotion path;  // the keyframes alone, for the smooth path's rates
    path.keyframes = g.keyframes;
    for (std::size_t k = 0; k < g.keyframes.size(); ++k) {
      const PinKeyframe& f = g.keyframes[k];
      const double dt = f.time - (k == 0 ? 0.0 : g.keyframes[k - 1].time);
      const Vec3d dT = f.translate - (k == 0 ? Vec3d::Zero() : g.keyframes[k - 1].translate);
      const Vec3d dth = f.rotation - (k == 0 ? Vec3d::Zero() : g.keyframes[k - 1].rotation);
      const std::string at = g.pointer + "/keyframes/" + std::to_string(k);
      // (stableNorm: |v| without overflowing in the squares of its coordinates)
      if (!std::isfinite(dT.stableNorm()))
        throw InputError(source, 0, at + "/translate", "the move from the keyframe before to this one overflows a double");
      if (!std::isfinite(dth.stableNorm()))
        throw InputError(source, 0, at + "/rotate_deg", "the turn from the keyframe before to this one overflows a double");
      if (!(std::isfinite(dT.stableNorm() / dt) && std::isfinite(dth.stableNorm() / dt))) {
        char buf[240];
        std::snprintf(buf, sizeof buf,
                      "the pins' speed on the way to this keyframe overflows a double: %.3g m and %.3g rad in %.3g s", dT.stableNorm(),
                      dth.stableNorm(), dt);
        throw InputError(source, 0, at, buf);
      }
      // The turn rate on the way: linear, |Δθ|/Δt; smooth, at most 1.5 |Δθ|/Δt + |θ'_a| + |θ'_b|
      // (the Hermite basis' derivatives: |h01'| ≤ 3/2, |h10'|, |h11'| ≤ 1 on the segment).
      double rate = dth.stableNorm() / dt;
      if (g.smooth) {
        const KeyframeTangents a = keyframe_tangents(path, k), b = keyframe_tangents(path, k + 1);
        if (!(a.T.allFinite() && a.th.allFinite() && b.T.allFinite() && b.th.allFinite()))
          throw InputError(source, 0, at, "the smooth path's rate at this keyframe or the one before overflows a double");
        rate = 1.5 * rate + a.th.stableNorm() + b.th.stableNorm();
      }
      if (rate * h > kPi) {
        char buf[400];
        std::snprintf(buf, sizeof buf,
                      "the pins turn by %s%.3g rad in a substep of %.3g s (physics.dt / physics.substeps) on the way to this "
                      "keyframe (%.6g rad in %.6g s%s), more than half a turn (pi), which the substeps would sample as another "
                      "motion; at most %.6g rad/s, or more substeps, or the keyframe later",
                      g.smooth ? "up to " : "", rate * h, h, dth.stableNorm(), dt,
                      g.smooth ? "; the smooth path's bound 1.5 |d theta| / dt plus the keyframes' rates" : "", kPi / h);
        throw InputError(source, 0, at + "/rotate_deg", buf);
      }
    }
    const bool moves = g.velocity != Vec3d::Zero() || g.angular_velocity != Vec3d::Zero() || g.amplitude != Vec3d::Zero() ||
                       !g.keyframes.empty();
    PinMotion m;
    if (moves) {
      m.velocity = g.velocity;
      m.angular_velocity = g.angular_velocity;
      m.keyframes = g.keyframes;
      m.smooth = g.smooth;
      if (g.amplitude != Vec3d::Zero()) {
        m.amplitude = g.amplitude;
        m.frequency = g.frequency;
        m.phase = g.phase;
      }
      if (g.centre) {
        m.centre = *g.centre;
      } else {
        for (int i : held) m.centre += w.x[static_cast<std::size_t>(r.vertex_begin + i)];
        m.centre /= static_cast<double>(held.size());
      }
    }
    if (moves && !(std::isfinite(2 * m.amplitude.norm()) && std::isfinite(2 * kPi * m.frequency * m.amplitude.norm())))
      throw InputError(source, 0, g.pointer + "/oscillation/amplitude",
                       "the oscillation's reach 2|A| or peak speed 2 pi f |A| overflows a double");
    // The path's points must be doubles: c + T + R r with |R r| = |r| (its sum's terms below 4|r|
    // in turn()), for every keyframe's T, with room to spare.
    const std::string centre_ptr = g.centre ? g.pointer + "/centre" : g.pointer;
    if (moves && !std::isfinite(8 * m.centre.stableNorm()))
      throw InputError(source, 0, centre_ptr, "the pins' centre is too far out for their path to be a double");
    for (std::size_t k = 0; moves && k < m.keyframes.size(); ++k)
      if (!std::isfinite(8 * (m.centre.stableNorm() + m.keyframes[k].translate.stableNorm())))
        throw InputError(source, 0, g.pointer + "/keyframes/" + std::to_string(k) + "/translate",
                         "the pins' path overflows a double there (the centre plus this translation)");
    for (int i : held)
      if (moves && !std::isfinite(8 * ((w.x[static_cast<std::size_t>(r.vertex_begin + i)] - m.centre).stableNorm() + m.centre.stableNorm()))) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "vertex %d is %.3g m from the pins' centre: its turn about it overflows a double", i,
                      (w.x[static_cast<std::size_t>(r.vertex_begin + i)] - m.centre).stableNorm());
        throw InputError(source, 0, centre_ptr, buf);
      }
    for (int i : held) {
      const auto k = static_cast<std::size_t>(r.vertex_begin + i);
      w.inv_mass[k] = 0;
      w.v[k] = moves ? pin_path_velocity(m, w.x[k], 0.0) : Vec3d::Zero();
      if (!w.v[k].allFinite())
        throw InputError(source, 0, g.pointer,
                         "vertex " + std::to_string(i) + "'s speed on the pins' path at t = 0 overflows a double (the centre too far from it?)");
      if (moves) m.particles.push_back(r.vertex_begin + i);
    }
    if (moves) w.pin_motions.push_back(std::move(m));
  }
}

Vec3d attachment_point(const Attachment& a, const std::vector<Vec3d>& x) {
  Vec3d q = Vec3d::Zero();
  for (std::size_t k = 0; k < 4; ++k) q += a.weight[k] * x[static_cast<std::size_t>(a.corner[k])];
  return q;
}

void attach(SoftBodyWorld& w, const Body& body, int index, const std::string& source) {
  if (body.attach.empty()) return;
  const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(index)];
  std::map<int, std::string> group_of;  // an attached vertex (mesh index) -> its group's pointer
  for (const Body::AttachGroup& g : body.attach) {
    if (g.to >= static_cast<int>(w.bodies.size()) || g.to == index)
      throw InputError(source, 0, g.pointer + "/to",
                       g.to == index ? "a body cannot be attached to itself"
                                     : "body " + std::to_string(g.to) + " does not exist: the scene has " + std::to_string(w.bodies.size()) +
                                           " bodies (0-based)");
    const auto [tied, from_box] = group_vertices(w, r, body.mesh, g, source);  // mesh indices; found by the box
    std::size_t made = 0;
    const SoftBodyRange& to = w.bodies[static_cast<std::size_t>(g.to)];
    for (std::size_t e = 0; e < tied.size(); ++e) {
      const int i = tied[e];
      const auto [it, fresh] = group_of.emplace(i, g.pointer);
      if (!fresh)
        throw InputError(source, 0, g.pointer,
                         "vertex " + std::to_string(i) + " is in two attach groups (also in " + it->second + ")");
      const auto p = static_cast<std::size_t>(r.vertex_begin + i);
      // The tet of `to` that holds x_p best: barycentric weights from its rest shape's D_m⁻¹ (the
      // placed positions are the rest shape), the largest least weight; inside to rounding.
      Attachment a;
      a.particle = static_cast<int>(p);
      a.compliance = g.compliance;
      double best = -std::numeric_limits<double>::infinity();
      for (int t = to.tet_begin; t < to.tet_end; ++t) {
        const auto& q = w.tets[static_cast<std::size_t>(t)];
        const Vec3d l = w.tet_inv_rest[static_cast<std::size_t>(t)] * (w.x[p] - w.x[static_cast<std::size_t>(q[0])]);
        const std::array<double, 4> b{1 - l.sum(), l.x(), l.y(), l.z()};
        const double least = *std::min_element(b.begin(), b.end());
        if (least > best) {
          best = least;
          a.corner = q;
          a.weight = b;
        }
      }
      if (!(best >= -1e-9) && from_box[e]) continue;  // the box's vertices outside body `to` stay free
      if (!(best >= -1e-9)) {
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "vertex %d, at (%.6g, %.6g, %.6g), lies in no tet of body %d (/bodies/%d): an attached vertex must start "
                      "inside the body it is attached to",
                      i, w.x[p].x(), w.x[p].y(), w.x[p].z(), g.to, g.to);
        throw InputError(source, 0, g.pointer, buf);
      }
      w.attachments.push_back(a);
      ++made;
    }
    if (made == 0)
      throw InputError(source, 0, g.pointer + "/box",
                       "none of the " + std::to_string(tied.size()) + " vertices in the box lies inside body " + std::to_string(g.to) +
                           " (/bodies/" + std::to_string(g.to) + "), where they would be attached");
  }
}

FrameDiagnostics diagnose(const SoftBodyWorld& w, const SimState& s, int frame, double time) {
  FrameDiagnostics d;
  d.frame = frame;
  d.time = time;
  d.contacts = s.contacts;
  const Vec3d& g = w.physics.gravity;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (!all_finite(s.x[i]) || !all_finite(s.v[i])) {
      ++d.non_finite;
      continue;
    }
    if (w.physics.ground_height)
      d.max_ground_penetration = std::max(d.max_ground_penetration, *w.physics.ground_height - s.x[i].y());
    if (w.inv_mass[i] == 0) continue;
    const double m = 1.0 / w.inv_mass[i];
    d.kinetic_energy += 0.5 * m * s.v[i].squaredNorm();
    d.potential_energy -= m * g.dot(s.x[i]);
    d.momentum += m * s.v[i];
  }
  for (std::size_t e = 0; e < w.edges.size(); ++e) {
    const double l = (s.x[static_cast<std::size_t>(w.edges[e][0])] - s.x[static_cast<std::size_t>(w.edges[e][1])]).norm();
    const double C = l - w.edge_rest[e];
    d.max_edge_strain = std::max(d.max_edge_strain, std::abs(C) / w.edge_rest[e]);
    if (w.edge_compliance[e] > 0) d.elastic_energy += C * C / (2 * w.edge_compliance[e]);
  }
  double vol = 0, vol0 = 0;
  for (std::size_t t = 0; t < w.tets.size(); ++t) {
    const auto& q = w.tets[t];
    const Vec3d &x0 = s.x[static_cast<std::size_t>(q[0])], &x1 = s.x[static_cast<std::size_t>(q[1])],
                &x2 = s.x[static_cast<std::size_t>(q[2])], &x3 = s.x[static_cast<std::size_t>(q[3])];
    const double V = triple(x0, x1, x2, x3), V0 = w.tet_rest_volume[t];
    vol += V;
    vol0 += V0;
    d.max_abs_volume_error = std::max(d.max_abs_volume_error, std::abs(V - V0) / V0);
    if (!(V > 0)) ++d.inverted_tets;
    if (w.volume_compliance[t] > 0) d.elastic_energy += (V - V0) * (V - V0) / (2 * w.volume_compliance[t]);
    if (w.nh_mu[t] > 0) {
      const Mat3d F = tet_shape_matrix(x0, x1, x2, x3) * w.tet_inv_rest[t];
      const double mu = w.nh_mu[t], lam = w.nh_lambda[t], gamma = 1 + mu / lam;
      const double J = F.determinant();
      // V0 · Ψ with Ψ = μ/2 (tr FᵀF − 3) + λ'/2 (J − γ)², less its rest value μ²/(2λ').
      // μ (μ / λ') rather than μ² / λ': the square overflowed from μ ≈ 1e154 Pa, and inf − inf gave
      // a NaN energy where the terms themselves are finite.
      d.elastic_energy += V0 * (0.5 * mu * (F.squaredNorm() - 3) + 0.5 * lam * (J - gamma) * (J - gamma) -
                                0.5 * mu * (mu / lam));
    }
  }
  if (vol0 > 0) d.volume_ratio = vol / vol0;
  for (const Attachment& a : w.attachments)
    d.max_attachment_gap = std::max(d.max_attachment_gap, (s.x[static_cast<std::size_t>(a.particle)] - attachment_point(a, s.x)).norm());
  return d;
}

std::string diagnostics_csv_header() {
  return "frame,time,kinetic_energy,potential_energy,elastic_energy,total_energy,volume_ratio,max_abs_volume_error,"
         "max_edge_strain,inverted_tets,contacts,max_ground_penetration,body_penetrations,max_body_penetration,"
         "edge_penetrations,max_edge_penetration,non_finite,momentum_x,momentum_y,momentum_z,solver_trouble,max_attachment_gap\n";
}

std::string diagnostics_csv_row(const FrameDiagnostics& d) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.12g,%.9g,%.9g,%d,%d,%.9g,%d,%.9g,%d,%.9g,%d,%.9g,%.9g,%.9g,%d,%.9g\n", d.frame, d.time,
                d.kinetic_energy, d.potential_energy, d.elastic_energy,
                d.kinetic_energy + d.potential_energy + d.elastic_energy, d.volume_ratio, d.max_abs_volume_error,
                d.max_edge_strain, d.inverted_tets, d.contacts, d.max_ground_penetration, d.body_penetrations,
                d.max_body_penetration, d.edge_penetrations, d.max_edge_penetration, d.non_finite, d.momentum.x(), d.momentum.y(),
                d.momentum.z(), d.solver_trouble, d.max_attachment_gap);
  return buf;
}

double incline_slide_of_sweeps(double theta, double mu_s, double mu_d, double h, int substeps) {
  const double g = 9.81, d = h * h * g * std::cos(theta), b = h * h * g * std::sin(theta);
  double step = 0, x = 0;  // step = h u, the last substep's move
  for (int k = 0; k < substeps; ++k) {
    const double s = step + b;
    if (s <= mu_s * d) {
      step = 0;
      continue;
    }
    const double r = s - mu_s * d;
    step = r + std::min((mu_s - mu_d) * d, r);
    x += step;
  }
  return x;
}

}  // namespace softmarch
