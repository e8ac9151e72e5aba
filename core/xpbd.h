// softmarch/core/xpbd.h — the simulate capability's vocabulary: a soft-body world as flat arrays
// (every body of a scene concatenated), the per-frame diagnostics every backend is judged by, and
// the Simulation interface the backends implement.
//
// Conventions (one place, used by every backend; reference/xpbd/xpbd.cpp derives them):
// - mass lumped: each tet gives density · V0 / 4 to each of its vertices; inv_mass = 1/m, 0 pins.
// - distance constraint C = |x_a − x_b| − l0; its compliance α is in m/N (U = C²/(2α)).
// - volume constraint C = V − V0 with ∇C = (1/6)·cross products (not the seed's 6(V − V0)); its
//   compliance is in m⁵/N: U = (V − V0)²/(2α), so α = 1/k with k in J/m⁶ = N/m⁵. The seed's
//   6(V − V0) with undivided gradients is the same constraint scaled by 6: its α_seed is α·36.
// - Neo-Hookean (Macklin & Müller 2021) per tet, when a body has Young's modulus: deviatoric
//   C_D = ‖F‖_F with α_D = 1/(μ V0), hydrostatic C_H = det F − γ with α_H = 1/(λ' V0),
//   γ = 1 + μ/λ', λ' = λ + μ (Smith et al. 2018's reparameterization, so small strains follow
//   Lamé's μ and λ of E and ν).
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "core/mesh.h"
#include "core/scene.h"
#include "core/sdf_node.h"

namespace softmarch {

struct SoftBodyRange {
  int vertex_begin = 0, vertex_end = 0;  // [begin, end) into the particle arrays
  int tet_begin = 0, tet_end = 0;
  int edge_begin = 0, edge_end = 0;
  double static_friction = 0, dynamic_friction = 0;
  std::vector<std::array<int, 3>> surface;  // boundary triangles, global vertex indices, outward
  // Pairs of tets on the same side of a face they share (they overlap; add_body takes them, as
  // the Ten Minute Physics dragon has 9 such pairs around slivers, and `simulate` warns): how
  // many, and the first one's tets (the body's own numbering) and face (its vertex numbers).
  int overlapping_pairs = 0;
  std::array<int, 2> first_overlap{-1, -1};
  std::array<int, 3> first_overlap_face{-1, -1, -1};
};

// A path for pinned particles, a rigid motion and an oscillation:
//   x(t) = c + v t + T(t) + R(ω t + θ(t))(x(0) − c) + A (sin(2π f t + φ) − sin φ),
// R(θ) the turn by |θ| about θ/|θ| (right-handed), c the centre at t = 0 (world, m), v in m/s, ω in
// rad/s, and an oscillation of amplitude A (m), frequency f (Hz) and phase φ (rad; the path starts
// at x(0) whatever φ is). T(t) and θ(t) are the keyframes' translation and rotation vector, each
// linear in t (or, `smooth`, a cubic) between consecutive keyframes (an implicit first one, 0 and
// 0, at t = 0) and held at the last one's after its time; none: 0. The rotation vector is what is interpolated, so a turn
// about a fixed axis goes at a constant rate, and by more than half a revolution if the keyframes
// say so. (The scene gives either v and ω or keyframes; here both would add as written.)
struct PinMotion {
  std::vector<int> particles;
  Vec3d centre = Vec3d::Zero(), velocity = Vec3d::Zero(), angular_velocity = Vec3d::Zero();
  Vec3d amplitude = Vec3d::Zero();
  double frequency = 0, phase = 0;
  std::vector<PinKeyframe> keyframes;  // times > 0, increasing
  // Between keyframes: false, T and θ linear in t; true, a cubic Hermite through them (the scene's
  // "interpolation": "smooth"), whose rate at an inner keyframe is the one from the keyframe before
  // to the one after (Catmull–Rom's, for uneven times) and 0 at the start and at the last keyframe:
  // the velocity has no jump at any keyframe (and none at t = 0: the group starts at rest).
  bool smooth = false;
};
// The smooth path's rates (dT/dt, dθ/dt) at keyframe j of the list that starts with the start pose
// (j = 0: t = 0; j = i + 1: keyframes[i]): 0 at j = 0 and at the last, else Catmull–Rom's.
struct KeyframeTangents {
  Vec3d T = Vec3d::Zero(), th = Vec3d::Zero();
};
KeyframeTangents keyframe_tangents(const PinMotion& m, std::size_t j);
// Where a particle that starts at x0 is at time t (s) on the motion's path, and its velocity there.
Vec3d pin_path(const PinMotion& m, const Vec3d& x0, double t);
Vec3d pin_path_velocity(const PinMotion& m, const Vec3d& x0, double t);

// A particle tied to a point of another body (the scene's "attach"): the point Σ_k b_k x_{q_k}
// inside the tet q of that body where the placement put the particle (b its barycentric weights
// there, Σ b = 1, each ≥ 0 to rounding). The constraint is the vector C = x_p − Σ_k b_k x_{q_k},
// ∇_p C = I, ∇_{q_k} C = −b_k I, with compliance α (m/N) and a vector λ accumulated over a substep:
// Δλ = (−C − α̃ λ) / (w_p + Σ_k b_k² w_{q_k} + α̃), x_p += w_p Δλ, x_{q_k} −= b_k w_{q_k} Δλ. Its
// impulses sum to zero (m_p w_p − Σ m_k b_k w_k = 1 − Σ b = 0), so it conserves momentum. Every
// backend solves the world's attachments in this order after each sweep's collisions (reference/xpbd).
struct Attachment {
  int particle = 0;
  std::array<int, 4> corner{};  // the tet's particles
  std::array<double, 4> weight{};
  double compliance = 0;
};

// Everything a backend needs to step a world. Built from a scene by build_world(), or by hand in
// tests (a chain of particles and edges needs no tets).
struct SoftBodyWorld {
  // Particles: #N each.
  std::vector<Vec3d> x;         // initial positions, m
  std::vector<Vec3d> v;         // initial velocities, m/s
  std::vector<double> inv_mass; // 1/kg; 0 for a pinned particle
  // Distance constraints: #E each.
  std::vector<std::array<int, 2>> edges;
  std::vector<double> edge_rest, edge_compliance;  // m, m/N
  // Tets: #T each. Volume constraints where volume_compliance ≥ 0 (negative: none); the
  // Neo-Hookean pair where nh_mu > 0.
  std::vector<std::array<int, 4>> tets;
  std::vector<double> tet_rest_volume;  // m³, > 0
  std::vector<double> volume_compliance;  // see the header comment; < 0 turns the constraint off
  std::vector<Mat3d> tet_inv_rest;        // D_m⁻¹, D_m = [x1−x0, x2−x0, x3−x0] at rest
  std::vector<double> nh_mu, nh_lambda;   // Pa (μ and λ' = λ + μ); 0: no Neo-Hookean pair
  std::vector<SoftBodyRange> bodies;
  // Pinned particles that move (scene "pin" groups with a velocity, an angular velocity or an
  // oscillation): each listed particle (inverse mass 0) is at pin_path(motion, x[i], t) at time t,
  // x[i] above being its position at t = 0. Every backend sets them at the end of each substep's
  // predict.
  std::vector<PinMotion> pin_motions;
  std::vector<Attachment> attachments;  // in body order, then group order, then vertex order
  Physics physics;
  std::optional<SdfNode> sdf;  // the SDF world particles collide with (absent: none)
};

// Loads every body's tet mesh (TetGen .node/.ele, vertices in input order), places it, lumps the
// masses, makes one distance constraint per unique tet edge and the tet constraints. Throws
// InputError naming the body (JSON pointer) and the file for a missing or bad mesh, a tet of
// non-positive rest volume, or a vertex in no tet.
SoftBodyWorld build_world(const Scene& scene);
// The same for one tet mesh already in memory (tests): placement taken from `body`.
void add_body(SoftBodyWorld& world, const TetMesh& mesh, const Body& body, const std::string& where);

// Pins the vertices `body` names (Body::pins) of the world's last body, the one add_body added for
// it: inverse mass 0, and velocity 0, or for a group that moves its path's velocity at t = 0 (the
// group then becomes a PinMotion of world.pin_motions). build_world calls it; errors (an index past
// the mesh's vertices, a box that holds none of them, a vertex in two groups) name `source` and the
// group's JSON pointer.
void pin(SoftBodyWorld& world, const Body& body, const std::string& source);

// Ties the vertices `body` (the scene's body `index`, already added with every other body) names
// in its attach groups to the bodies they name (Body::attach, Attachment): each at the tet of that
// body that holds its position, where its least barycentric weight is largest. build_world calls
// it after adding every body. A listed vertex must lie in a tet of the other body; of a box's, those
// that do are attached and the others left free. Errors (a `to` out of range or the body itself,
// an index past the mesh, a box that holds none of its vertices or none inside the other body, a
// vertex in two groups, a listed vertex in no tet of the other body, physics.solver direct) name
// `source` and the group's JSON pointer.
void attach(SoftBodyWorld& world, const Body& body, int index, const std::string& source);
// Where attachment a's point of the other body is now, and its gap |C| (m).
Vec3d attachment_point(const Attachment& a, const std::vector<Vec3d>& x);

// The world's bodies, or for a world built by hand without any, one body of everything.
std::vector<SoftBodyRange> body_ranges(const SoftBodyWorld& world);
// Inversion recovery, shared by every XPBD backend (reference/xpbd/xpbd.cpp says why): in a substep
// after a tet's volume constraint saw V ≤ 0, each of that tet's edges is solved with its α̃ raised
// by kInversionSoftening · (w_a + w_b), so that one projection closes at most 1/(1 + 5) of its error.
inline constexpr double kInversionSoftening = 5;

// The Neo-Hookean stiffness number of a world at its substep h = dt / substeps: the largest over the
// Neo-Hookean tets of s = h² μ V0 Σ_k w_k |∇_k C_D|² at rest (∇C_D = D_m⁻ᵀ's columns / √3, minus their
// sum for x0): the ratio of the deviatoric constraint's Σ w |∇C|² to its α̃ = 1/(μ V0 h²), that is
// (ω h)² of the tet's deviatoric mode. The pair's constraints are under tension at rest (C_D = √3,
// C_H = −μ/λ'), and XPBD drops their geometric stiffness, so past some s one sweep per substep gains
// energy instead of losing it (docs/xpbd.md, known limitations). 0 without Neo-Hookean tets.
struct NeoHookeanStiffness {
  double number = 0;  // s, the maximum
  int tet = -1;       // where it is reached
  int body = -1;      // that tet's body (index into world.bodies, −1 for a world without bodies)
};
NeoHookeanStiffness neo_hookean_stiffness(const SoftBodyWorld& world);
// The largest s measured without energy gain on a hanging bar of 0.1 m cells (E = 1e6 Pa, 10
// substeps); the coarse bunny gained none up to 0.98, the bar from 0.65 on (tests/reference/
// xpbd_test.cpp, NeoHookeanStiffnessNumberMarksTheEnergyGain). `softmarch simulate` warns above it
// under the sweeps; the direct solve's geometric stiffness holds it (reference/xpbd/direct.cpp).
inline constexpr double kNeoHookeanStableStiffness = 0.33;

// The friction law of the sweeps (reference/xpbd/xpbd.cpp: static friction within the cone, kinetic
// friction lowered from it by at most the slip) for one particle starting at rest on a plane tilted
// by theta (g = 9.81 m/s², one sweep a substep of length h), by its recurrence: per substep the
// prediction moves it s = h u + h² g sin θ along the slope (u its speed) and d = h² g cos θ into the
// plane; static friction cancels s when s ≤ μ_s d; otherwise it moves r = s − μ_s d and kinetic
// friction gives back min((μ_s − μ_d) d, r). The distance slid (m) after `substeps` substeps: the
// truth of the incline test (tests/reference/xpbd_test.cpp) and of the case
// simulate.incline_friction.
double incline_slide_of_sweeps(double theta, double mu_s, double mu_d, double h, int substeps);

// For each tet, the indices into world.edges of its six edges (x0x1, x0x2, x0x3, x1x2, x1x3, x2x3);
// −1 for an edge that has no distance constraint (a world built by hand).
std::vector<std::array<int, 6>> tet_edge_indices(const SoftBodyWorld& world);
// D = [x1 − x0, x2 − x0, x3 − x0], the shape matrix of a tet (D_m at rest, D_s deformed).
Mat3d tet_shape_matrix(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2, const Vec3d& x3);

// How much of a tet's volume a rounding of its coordinates can move: u X Σ_k ‖∇_k V‖₁ / |V|, the
// first-order bound for every coordinate moved by half an ulp of the largest, X (u = 2⁻⁵³); inf
// for a flat tet. add_body refuses a tet past kRoundingShare (0.1%, the volume the physics tests
// hold with zero compliance): its rest volume and edge strains would be mostly rounding. The
// fixtures and the Ten Minute Physics anchors stay below 1e-11.
double rounding_share_of_volume(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2, const Vec3d& x3);
inline constexpr double kRoundingShare = 1e-3;

// The state a backend reports after a frame.
struct SimState {
  std::vector<Vec3d> x, v;
  int contacts = 0;  // particles in contact (ground or SDF) in any substep of the frame
};

struct FrameDiagnostics {
  int frame = 0;
  double time = 0;
  double kinetic_energy = 0;    // J: ½ Σ m |v|²
  double potential_energy = 0;  // J: −Σ m g·x (gravity only, zero at the origin)
  double elastic_energy = 0;    // J: Σ C²/(2α) over the compliant (α > 0) constraints
  double volume_ratio = 1;      // Σ V / Σ V0 over every tet of every body
  double max_abs_volume_error = 0;  // max over tets of |V − V0| / V0
  double max_edge_strain = 0;       // max over edges of |l − l0| / l0
  int inverted_tets = 0;            // V ≤ 0
  int contacts = 0;
  double max_ground_penetration = 0;  // m: max over particles of (ground height − y), 0 without ground
  // Body against body, at the end of the frame (physics.body_contacts on; 0 when off, where bodies
  // pass through each other by design): the boundary vertices of a body inside another and the
  // deepest one's distance to the other's surface (m). diagnose() does not compute them (they need
  // reference/xpbd/body_contact.h, BodyContacts::overlap); the caller sets them.
  int body_penetrations = 0;
  double max_body_penetration = 0;
  // … and the boundary edges of a body through another with neither end inside, and the deepest
  // point of one (m; the edge contacts' measure, BodyContacts::Overlap).
  int edge_penetrations = 0;
  double max_edge_penetration = 0;
  int non_finite = 0;  // particles whose position or velocity is NaN or infinite
  Vec3d momentum = Vec3d::Zero();  // kg m/s: Σ m v over unpinned particles
  // 1 when the frame's solve reported numerical trouble it went on past (Simulation::trouble():
  // under the direct solve, a Gauss–Newton step that raised its rows' residual, or the active set
  // at its pass cap); diagnose() cannot see it, the caller sets it.
  int solver_trouble = 0;
  double max_attachment_gap = 0;  // m: max over the attachments of |x_p − Σ b_k x_{q_k}|
};

FrameDiagnostics diagnose(const SoftBodyWorld& world, const SimState& state, int frame, double time);
// The CSV header and one row (the columns of FrameDiagnostics in order).
std::string diagnostics_csv_header();
std::string diagnostics_csv_row(const FrameDiagnostics& d);

class Simulation {
 public:
  virtual ~Simulation() = default;
  virtual void step_frame() = 0;   // advances physics.dt
  virtual SimState state() const = 0;
  // Numerical trouble the last frame's solve detected and carried on past (a step cap reached), in
  // words; empty when none. softmarch simulate reports it.
  virtual std::string trouble() const { return {}; }
};

}  // namespace softmarch
