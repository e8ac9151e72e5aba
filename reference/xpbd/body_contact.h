// softmarch/reference/xpbd/body_contact.h — contacts between soft bodies: a boundary vertex of one
// body that has entered another is pushed out through the other's nearest boundary triangle. One
// routine in double for both solvers (the optimized one converts the few bodies in contact to
// double and back), so the rule and its order are the same. body_contact.cpp derives it.
#pragma once

#include <algorithm>
#include <array>
#include <vector>

#include "core/math.h"
#include "core/xpbd.h"

namespace softmarch::ref {

// The closest point of triangle (a, b, c) to p, as barycentric coordinates (Ericson, Real-Time
// Collision Detection, §5.1.5): the contact's q = β_a a + β_b b + β_c c (body_contact.cpp).
Vec3d closest_barycentric(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c);

// The indices of `points` in Morton order on a 1024³ grid over their box (ties by index): the
// order that keeps a search's chunks of tets or triangles spatially coherent.
std::vector<std::size_t> morton_order(const std::vector<Vec3d>& points);

class BodyContacts {
 public:
  explicit BodyContacts(const SoftBodyWorld& world);
  int bodies() const { return static_cast<int>(meshes_.size()); }
  // The box of body b's vertices, positions x (global particle indices).
  Aabb box(int b, const Vec3d* x) const;
  // A contact of a boundary vertex p of body a with body b over one substep's passes (the sweeps'
  // friction, body_contact.cpp): the triangle, barycentric coordinates and normal of its last
  // push, its depth accumulated over the passes (m, the relative normal correction: its normal
  // multiplier times w_p + Σ β_k² w_k), the tangential correction of the relative motion its
  // static friction has made (m), and whether this pass pushed it.
  //
  // A contact's own side is a vertex p, or (p2 ≥ 0) the point (1 − σ) x_p + σ x_p2 of a boundary
  // edge (p, p2) of A that passes through B with no vertex inside it (an edge contact,
  // body_contact.cpp), which moves p and p2 with the weights 1 − σ and σ.
  struct Held {
    int p = 0;
    int p2 = -1;
    double sigma = 0;
    std::array<int, 3> tri{};
    Vec3d beta = Vec3d::Zero(), n = Vec3d::Zero();
    double depth = 0;
    Vec3d friction = Vec3d::Zero();
    bool hit = false;
  };
  using HeldList = std::vector<Held>;  // one ordered pair's, sorted by p; empty at a substep's start
  // Pushes every boundary vertex of body a that lies inside a tet of body b out through b's
  // nearest boundary triangle (a ≠ b), in vertex order, with friction when x_prev (the positions
  // at the start of the substep) is given; then the held contacts this pass did not push get
  // their static friction, and after the substep's last pass (`last`) every held contact its
  // kinetic friction. `held` carries the pair's contacts from pass to pass within a substep (a
  // pass alone when null: one pass, the last). Returns how many contacts moved a particle; marks
  // the vertices pushed and the triangles' vertices in `touched` (global indices).
  int resolve(int a, int b, Vec3d* x, const double* inv_mass, char* touched, const Vec3d* x_prev = nullptr) const;
  // The same with the two bodies' boxes given (box(a, x) and box(b, x), taken by the caller).
  //
  // Which contacts a call makes: the vertex contacts, the edge contacts, or both (vertices, then
  // edges, then the end of the pass for all). A solver's pass runs every pair's vertex contacts
  // first and then every pair's edge contacts (body_contact.cpp says why); each part ends with
  // finish_pass over its own held contacts.
  enum class Part { Vertices, Edges, Both };
  int resolve(int a, int b, const Aabb& box_a, const Aabb& box_b, Vec3d* x, const double* inv_mass, char* touched,
              const Vec3d* x_prev = nullptr, HeldList* held = nullptr, bool last = true, Part part = Part::Both) const;
  // A vertex of one body inside another, as resolve would find it (nothing moved): vertex p, the
  // other body's nearest boundary triangle tri and the barycentric coordinates beta of p's closest
  // point on it, the triangle's outward unit normal n, and C = n·(p − q) < 0.
  struct Found {
    int p = 0;
    int p2 = -1;       // an edge contact: the edge's other vertex, and
    double sigma = 0;  // the contact point's parameter on it (Held)
    std::array<int, 3> tri{};
    Vec3d beta = Vec3d::Zero(), n = Vec3d::Zero();
    double C = 0;
  };
  // Every vertex of body a inside body b at positions x, in the order resolve visits them
  // (physics.solver direct makes them rows of its system, direct.cpp). Vertex contacts only: the
  // edge contacts resolve finds after them are the sweeps'.
  std::vector<Found> find(int a, int b, const Aabb& box_a, const Aabb& box_b, const Vec3d* x) const;
  // What is left inside after a step (softmarch simulate's diagnostics): over every ordered pair of
  // bodies whose boxes overlap, the boundary vertices of one inside the other (find), and the
  // deepest of them, −C (m): its distance to the other body's nearest boundary triangle, with the
  // two bodies (−1 when none is inside).
  // Also the boundary edges of one body that pass through the other with neither end inside
  // (edge_crossing, at positions x with nothing moved), and the deepest of their contact points.
  struct Overlap {
    int vertices = 0;
    double max_depth = 0;
    int body = -1, other = -1;
    int edges = 0;
    double max_edge_depth = 0;
  };
  Overlap overlap(const Vec3d* x) const;
  // The pair's friction coefficients: the means of bodies a's and b's (μ_s, μ_d).
  std::array<double, 2> friction(int a, int b) const;
  // Whether an attachment (world.attachments) ties bodies a and b, either way: such a pair overlaps
  // where it is tied, so it does not collide (every pass and overlap() skip it), as physics
  // engines leave out the collisions of jointed bodies; each still collides with every other body.
  bool tied(int a, int b) const {
    return std::binary_search(tied_.begin(), tied_.end(), std::array<int, 2>{std::min(a, b), std::max(a, b)});
  }
  // One pass's friction of a contact f pushed out by `depth` (m; the normal correction, w_p +
  // Σ β_k² w_k times its multiplier): the relative tangential motion of f.p against the triangle's
  // point since x_prev is removed when shorter than μ_s depth, else shortened by μ_d depth (the
  // direct solve's rule after its solve, direct.cpp). Returns the most it moved any of the
  // triangle's vertices.
  static double apply_friction(const Found& f, double depth, double mu_s, double mu_d, Vec3d* x, const Vec3d* x_prev,
                               const double* inv_mass);
  // The pieces of the rule, for a search that culls differently (optimized/cpu/body_contact.h) and
  // must give the same bits. in_tet: p lies in tet t of positive volume (signed volumes ≥ 0).
  // distance2: |p − q|² to triangle f's closest point q, its barycentric coordinates in *beta.
  // contact: vertex i's contact through triangle f at beta (false when the triangle is degenerate
  // or faces away, C ≥ 0). push: the contact's projection and then its static friction
  // (with_friction), its state kept in `held`, marking `touched`; *most is the most it moved any of
  // the triangle's vertices; false (nothing moved) when every particle involved is pinned.
  static bool in_tet(const Vec3d& p, const std::array<int, 4>& t, const Vec3d* x);
  // segment_crossing: the segment p → q meets triangle f (closed; Möller & Trumbore 1997) at
  // p + t (q − p), t in [0, 1]; false also when the segment's box and the triangle's miss.
  // edge_contact: the contact of the point (1 − σ) x_u + σ x_v through triangle f at beta, as
  // contact() for a vertex.
  static bool segment_crossing(const Vec3d& p, const Vec3d& q, const std::array<int, 3>& f, const Vec3d* x, double* t);
  // A search's cull for segment_crossing: false only when the segment p → q misses `box` grown by
  // `grow` and by far more than rounding (1e-9 of its coordinates), so that no triangle whose box
  // lies in it can be crossed.
  static bool segment_may_cross(const Vec3d& p, const Vec3d& q, const Aabb& box, double grow);
  static bool edge_contact(int u, int v, double sigma, const std::array<int, 3>& f, const Vec3d& beta, const Vec3d* x,
                           Found* out);
  // The candidate contact points of an edge, given the sorted parameters `ts` of its crossings
  // with the other body's boundary: the midpoints of consecutive crossings, widest gap first (ties:
  // the lower), gaps of 0 left out. The rule takes the first that lies inside the other body.
  static std::vector<double> edge_candidates(std::vector<double> ts);
  // Whether `held` (null: none) has a vertex contact of vertex p; and whether edge (u, v) is left
  // to the vertex contacts of the substep: one of its ends is one (body_contact.cpp).
  static bool vertex_held(const HeldList* held, int p);
  static bool near_vertex_contact(const HeldList* held, int u, int v);
  static double distance2(const Vec3d& p, const std::array<int, 3>& f, const Vec3d* x, Vec3d* beta);
  static bool contact(int i, const std::array<int, 3>& f, const Vec3d& beta, const Vec3d* x, Found* out);
  static bool push(const Found& found, bool with_friction, double mu_s, Vec3d* x, const Vec3d* x_prev,
                   const double* inv_mass, char* touched, double* most, HeldList* held);
  // The nearest-triangle search's pruning: a box at lower bound lb (m) cannot hold a triangle as
  // near as the best so far (squared distance best_d2) when lb > √best_d2 + slack, slack =
  // prune_slack(p) = 1e-12 (1 + |p|∞), far above the rounding of the computed distances.
  static double prune_slack(const Vec3d& p);
  static bool beyond(double lb, double best_d2, double slack);
  // The end of a pair's pass (after its pushes): static friction for the held contacts the pass did
  // not push, and at the last pass kinetic friction for all; clears their hit flags. Returns how
  // many moved a particle (the caller keeps what moved: a pinned triangle's contact moves only p).
  // Only the held contacts of `part` (vertex contacts, p2 < 0; edge contacts; or all).
  static int finish_pass(HeldList& held, bool with_friction, double mu_s, double mu_d, bool last, Vec3d* x,
                         const Vec3d* x_prev, const double* inv_mass, Part part = Part::Both);
  // Body b's outward boundary triangles (the order that breaks ties between nearest triangles) and
  // its tets (in an order of the search's; which tets hold a point does not depend on it).
  const std::vector<std::array<int, 3>>& surface(int b) const { return meshes_[static_cast<std::size_t>(b)].surface; }
  const std::vector<std::array<int, 4>>& tets(int b) const { return meshes_[static_cast<std::size_t>(b)].tets; }
  // Body b's boundary vertices, ascending (global indices), and its boundary edges (u < v),
  // ascending.
  const std::vector<int>& boundary_vertices(int b) const { return meshes_[static_cast<std::size_t>(b)].boundary_vertices; }
  const std::vector<std::array<int, 2>>& boundary_edges(int b) const { return meshes_[static_cast<std::size_t>(b)].boundary_edges; }
  // The vertex range of body b.
  int vertex_begin(int b) const { return meshes_[static_cast<std::size_t>(b)].vertex_begin; }
  int vertex_end(int b) const { return meshes_[static_cast<std::size_t>(b)].vertex_end; }
  // The depth (m) past which an edge with an end at a vertex contact of the pair is an edge contact
  // (body_contact.cpp, edge contacts): 2 |g| h², twice what a resting vertex contact re-enters in
  // one substep.
  double deep_edge() const { return deep_edge_; }
  // Whether the edge rule leaves the edge contact f to the vertex contact at one of its ends
  // (at_vertex_contact: near_vertex_contact of its edge): f is no deeper than deep_edge().
  bool left_to_vertex_contact(bool at_vertex_contact, const Found& f) const {
    return at_vertex_contact && !(-f.C > deep_edge_);
  }

 private:
  struct Mesh {
    int vertex_begin = 0, vertex_end = 0;
    std::vector<int> boundary_vertices;            // ascending
    std::vector<std::array<int, 2>> boundary_edges;  // u < v, ascending
    std::vector<std::array<int, 3>> surface;       // outward
    // The tets in Morton order of their initial centroids, in chunks of kChunk: chunk c's distinct
    // vertices are chunk_vertices[chunk_start[c] .. chunk_start[c + 1]) (the tet filter's first test).
    std::vector<std::array<int, 4>> tets;
    std::vector<int> chunk_start, chunk_vertices;
    double static_friction = 0, dynamic_friction = 0;
  };
  std::vector<Mesh> meshes_;
  std::vector<std::array<int, 2>> tied_;  // the tied pairs (a < b), ascending
  double deep_edge_ = 0;
  // The search both share: visit(found) is called for each inside vertex in order and returns the
  // most it moved any vertex of b (0 when it moves nothing), which keeps the triangle culling exact.
  // The vertex contacts in vertex order, the edge contacts in edge order (body_contact.cpp), or
  // both, the vertices first.
  template <class Visit>
  void each_inside(int a, int b, const Aabb& box_a, const Aabb& box_b, const Vec3d* x, Part part, Visit&& visit,
                   const HeldList* held = nullptr) const;
};

}  // namespace softmarch::ref
