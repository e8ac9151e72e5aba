// Helpers for the tests: a temporary folder per test, and writing small files.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "core/mesh.h"
#include "core/xpbd.h"

namespace softmarch::test {

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& content) const;

 private:
  std::filesystem::path dir_;
};

// The ../shared folder (anchors), or "" when absent (tests using it skip with a message).
std::string shared_dir();

// core/mesh.h's grid_tet_mesh: nx × ny × nz cubes of side `cell` (Kuhn split), spanning
// x ∈ [0, nx cell], y ∈ [−ny cell, 0], z ∈ [0, nz cell].
TetMesh box_tets(int nx, int ny, int nz, double cell);

// A Neo-Hookean bar (ν = 0) of `layers` cells of side `cell` hanging from its pinned top face:
// the 1D stable-Neo-Hookean elongation, each layer stretched to s with P(s) = μ (s − (2s − 1)/s³)
// equal to the weight below its mid-height (bisection), Σ cell (s − 1) (m). bar_sag: how far the
// bottom face (y = −L at rest) has come down at positions x, its corners' mean (m).
double neo_hookean_bar_sag(int layers, double cell, double density, double mu);
double bar_sag(const SoftBodyWorld& w, const std::vector<Vec3d>& x, double L);

// A Neo-Hookean bar of 1 × `layers` × 1 cubes of side `cell` (box_tets), density 1000, with
// Young's modulus and Poisson's ratio as given, hanging from its pinned top face (y = 0); default
// physics otherwise.
SoftBodyWorld hanging_neo_hookean_bar(int layers, double cell, double young_modulus, double poisson_ratio);
// A Neo-Hookean body released from rest without damping (the stiff-material tests): density 1000,
// ν 0.3, Young's modulus `young_modulus`, `substeps` per frame; either hanging_neo_hookean_bar of 10
// cubes of 0.1 m, or the coarse bunny (fixtures/bodies/bunny-coarse) with its lowest vertex 0.1 m
// above the ground y = 0.
SoftBodyWorld released_neo_hookean_world(bool bar, double young_modulus, int substeps);
// Σ m y over the free particles (kg m): g times its fall is the potential energy released.
double free_mass_height(const SoftBodyWorld& w, const std::vector<Vec3d>& x);

// A vertical chain: particle 0 pinned at the origin, particles 1..n below it at spacing l0, each
// of mass m, joined by distance constraints of compliance alpha (no bodies, default physics).
SoftBodyWorld chain_world(int n, double m, double l0, double alpha);

// The block of conform::block_on_incline_world (body 1) resting on a pinned 0.8 × 0.1 × 0.4 m slab (body 0, top at y = 0), both
// μ_s 0.5 and μ_d 0.3, gravity tilted by θ = atan(tan_theta), body contacts on, `substeps`.
SoftBodyWorld block_on_slab_world(double tan_theta, int substeps);

// Two square bars of 0.1 m cells (5 cells long) turned 45° about their axes, crossed: the lower
// along x, pinned, its top edge at y = 0 (x from 0 to 0.5, z = 0); the upper along z, its bottom
// edge at x = 0.25, z from −0.25 to 0.25, `gap` above, moving down at `speed` in zero gravity
// (body contacts on, no friction). The edges cross at (0.25, 0, 0), halfway between vertices of
// both: no vertex of either comes near the other body until the edges are 5 cm into each other.
SoftBodyWorld crossed_bars_world(double gap, double speed);
// The checks both block-on-slab friction tests make (XpbdBodies and XpbdDirect.BlockSlidingOnASlab-
// FollowsCoulomb), given slide(tan θ), the block's slide along x in t = 0.5 s at substep h (m): above
// the static angle (tan θ 0.7 and 1) it must lie between coulomb_slide's two ends (μ_d 0.3); below it
// (tan θ 0.4) it must be no faster than μ_d alone allows, ½ g (sin θ − μ_d cos θ) t² (1% for the
// discrete lead), and slower than half the frictionless ½ g sin θ t². Prints each with `label`.
void expect_block_slide_follows_coulomb(const std::function<double(double)>& slide, double h, const std::string& label);

// One particle of 1 kg at the origin, resting on an SDF plane through it tilted by theta about z,
// with friction coefficients mu_s, mu_d; no ground, gravity straight down.
SoftBodyWorld particle_on_incline_world(double theta, double mu_s, double mu_d);

// The second phase of the oversized-step stress tests: world w from state s, given the normal step
// (dt = 1/60 s, damping 2/s) in free space (no gravity, no ground).
SoftBodyWorld normal_step_in_free_space(SoftBodyWorld w, const SimState& s);

// Coulomb's slide down an incline of angle theta (dynamic friction mu_d, g = 9.81) after time t at
// substep h: the continuous ½ a t², a = g (sin θ − μ_d cos θ), and a single particle's discrete
// solution under kinetic friction in the velocity pass (the direct solve's law, derived in
// XpbdDirect's incline test), ½ a t (t − h) + g sin θ h t, which leads it by at most g sin θ h t and
// is above the sweeps' own (incline_slide_of_sweeps, core/xpbd.h). The two ends of the bracket the friction tests
// hold a slide to; the sweeps' friction starts to slide later (sweeps_slide_floor).
struct CoulombSlide {
  double continuous, discrete;
};
CoulombSlide coulomb_slide(double theta, double mu_d, double t, double h);
// A lower bound on a slide under the sweeps' law above the static angle: the particle that slides at
// μ_d from its first substep, ½ a h² K (K + 1) at K = t/h substeps, started ⌈(μ_s − μ_d)/(tan θ −
// μ_s)⌉ substeps late, which bounds how long its friction takes to fall from static to kinetic
// (each substep adds at least (tan θ − μ_s) d to the slip beyond the cone).
double sweeps_slide_floor(double theta, double mu_s, double mu_d, double t, double h);
// The check the four "friction does not grow with the iterations" tests make: slide(tan θ,
// iterations), the block's slide along x in 0.5 s at 10 substeps (m), must lie inside
// [sweeps_slide_floor, coulomb_slide's discrete end] (μ_s 0.5, μ_d 0.3) at tan θ 0.7 and 1 and at
// 1, 4 and 16 iterations; printed with `label`.
void expect_slide_inside_the_sweeps_bracket(const std::function<double(double, int)>& slide, const std::string& label);

// The mean x of the positions (the block's slide).
double mean_x(const std::vector<Vec3d>& x);
// The mean x of one body's vertices (the block of block_on_slab_world: its body 1).
double mean_x(const std::vector<Vec3d>& x, const SoftBodyRange& body);

// Random worlds for the property tests (RapidCheck; call only inside a property). pick: a uniform
// integer in [lo, hi), coin: a fair coin (rc::gen::inRange scales its range with the test's size,
// so the first tests would draw only the low end: these draw from the whole range, and still
// shrink toward lo and false).
int pick(int lo, int hi);
bool coin();
// What random_world may put in: 1 to max_bodies blocks of 1 to max_cubes Kuhn-split cubes a side
// (5–20 cm cells, vertices jittered by up to 15% of a cell before the rest state is taken, turned,
// thrown at up to 2 m/s), `spacing` apart along x, with random density, compliances (a quarter
// Neo-Hookean), friction, substeps (1–10), iterations (1–3) and damping; per particle one in 20
// pinned (pins) and a velocity perturbation of up to 0.2 m/s; the ground at y = 0, an SDF union of
// a sphere, box, capsule and tilted plane (each present or not), body contacts and sleeping as
// asked.
struct RandomWorld {
  bool gravity = true, ground = false, sdf = false, body_contacts = false, sleep = false, pins = true;
  double spacing = 1.0;  // between the bodies' corners along x (m); blocks are at most 0.6 m wide
  int max_bodies = 4, max_cubes = 3;
};
SoftBodyWorld random_world(const RandomWorld& c);
// The stressed starts of the properties, per body about its centre: 0 as built, 1 mirrored through
// the centre's x plane (every tet inverted), 2 flattened onto the centre's y plane, 3 collapsed to
// the centre (coincident particles).
void stress_start(SoftBodyWorld& w, int start);

// The scene-mutation properties (XpbdWorld.MutatedKeyIsRefusedByNameOrGivesAFiniteWorld, XpbdProperty.
// MutatedSceneIsRefusedOrStepped): a valid scene of one coarse bunny with every body and physics key
// given, its vertex 0 on a moving, turning and oscillating pin (JSON text), with the value at JSON pointer `key` replaced by the JSON text `value`; and the
// keys and the values (other types, extremes: JSON has no NaN or infinity, but 1e308 overflows once
// scaled or squared) they draw from.
std::string mutated_xpbd_scene(const std::string& key, const std::string& value);
const std::vector<std::string>& xpbd_scene_keys();
const std::vector<std::string>& xpbd_scene_values();
// The same bunny (fewer keys) with its vertex 0 on a keyframed pin: two keyframes, each with a
// translation and a turn, joined smoothly, the second held; and the keys of its pin to mutate (the
// values as above).
std::string mutated_keyframe_scene(const std::string& key, const std::string& value);
// Two bunnies, the second (scale 0.3) inside the first and attached to it by two listed vertices
// and a box, body contacts on, with `value` (JSON) at `key`; the keys to mutate.
std::string mutated_attach_scene(const std::string& key, const std::string& value);
const std::vector<std::string>& attach_scene_keys();
const std::vector<std::string>& keyframe_scene_keys();

}  // namespace softmarch::test
