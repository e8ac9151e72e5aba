// The `bullet` simulate peer: Bullet's btSoftBody from the same tet mesh, against the reference on
// outcomes (Bullet is PBD with its own collision margins, so trajectories are not compared).
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include "conformance/conformance.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "reference/sdf/sdf.h"
#include "reference/xpbd/body_contact.h"
#include "reference/xpbd/xpbd.h"
#include "test_util.h"

using namespace softmarch;

namespace {

const std::string kBunny = std::string(SOFTMARCH_SOURCE_DIR) + "/fixtures/bodies/bunny-coarse";

// The moving-pin tests' measures: the centre of a state's free particles (inverse mass > 0); the
// most a particle of motion m is off its path at time t (per coordinate, m); and the turn about +y
// from r0 to r of their horizontal parts, in [0, 2π).
Vec3d free_centre(const SoftBodyWorld& w, const std::vector<Vec3d>& x) {
  Vec3d c = Vec3d::Zero();
  int free = 0;
  for (std::size_t i = 0; i < w.x.size(); ++i)
    if (w.inv_mass[i] > 0) {
      c += x[i];
      ++free;
    }
  return Vec3d(c / free);
}
double off_path(const SoftBodyWorld& w, const PinMotion& m, const SimState& s, double t) {
  double off = 0;
  for (int i : m.particles) {
    const auto k = static_cast<std::size_t>(i);
    off = std::max(off, (s.x[k] - pin_path(m, w.x[k], t)).cwiseAbs().maxCoeff());
  }
  return off;
}
// The most a moving pin's vertex may be off its path after 1 s, per backend: 0 in double; the
// twin rounds the path's point relative to its body's origin into float, ½ ulp of 1 m = 6e-8 m,
// and back (1.2e-7 m); Bullet (float) moves a massless node by v h with v = (target − x) / h,
// each a float rounding of coordinates below 2 m (1.2e-7 m), 3 of them: 3.6e-7 m.
double pin_tolerance(const std::string& backend) { return backend == "reference" ? 0.0 : backend == "optimized" ? 1.2e-7 : 3.6e-7; }
// The backend's simulation of w after `frames` frames (null, with a test failure, if it refused),
// its motion m's vertices checked on their path (off: how far off, m; pin_tolerance).
std::unique_ptr<Simulation> stepped_on_path(const SimulateBackend& backend, const SoftBodyWorld& w, const PinMotion& m, int frames,
                                            double* off) {
  std::string why;
  std::unique_ptr<Simulation> sim = backend.create(w, &why);
  EXPECT_NE(sim, nullptr) << backend.name() << ": " << why;
  if (!sim) return sim;
  for (int f = 0; f < frames; ++f) sim->step_frame();
  *off = off_path(w, m, sim->state(), static_cast<double>(frames * w.physics.substeps) * (w.physics.dt / w.physics.substeps));
  EXPECT_LE(*off, pin_tolerance(backend.name())) << backend.name();
  return sim;
}
double turn_about_y(const Vec3d& r0, const Vec3d& r) {
  const double turned = std::atan2(r0.z() * r.x() - r0.x() * r.z(), r0.x() * r.x() + r0.z() * r.z());
  return turned < 0 ? turned + 2 * kPi : turned;
}

const SimulateBackend& bullet_backend() {
  conform::register_all_backends();
  const SimulateBackend* b = Registry::instance().find_simulate("bullet");
  EXPECT_NE(b, nullptr);
  return *b;
}

SoftBodyWorld dropped_bunny() {
  SoftBodyWorld w;
  w.physics.ground_height = 0;
  w.physics.damping = 2;
  Body b;
  b.mesh = kBunny;
  b.translate = Vec3d(0, 0.6, 0);  // lowest point 0.1 m up
  b.edge_compliance = 0;
  b.volume_compliance = 0;
  b.static_friction = 0.5;
  b.dynamic_friction = 0.5;
  add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
  return w;
}

double com_height(const SoftBodyWorld& w, const SimState& s) {
  double m = 0, y = 0;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (w.inv_mass[i] == 0) continue;  // pinned
    m += 1 / w.inv_mass[i];
    y += s.x[i].y() / w.inv_mass[i];
  }
  return y / m;
}

// Steps the world `frames` frames on the peer and on the reference; their final states.
void run_peer_and_reference(const SoftBodyWorld& w, int frames, SimState* peer_state, SimState* ref_state) {
  std::string why;
  auto peer = bullet_backend().create(w, &why);
  ASSERT_NE(peer, nullptr) << why;
  ref::ReferenceSimulation ref_sim(w);
  for (int f = 0; f < frames; ++f) {
    peer->step_frame();
    ref_sim.step_frame();
  }
  *peer_state = peer->state();
  *ref_state = ref_sim.state();
}

}  // namespace

// A bunny dropped 0.1 m comes to rest on the ground in both: no inverted tet, the volume within 1%
// (Bullet's pose-volume constraint), resting on the ground. Bullet's soft-rigid contacts are soft
// (contact hardness kCHR, impulses after the position solve): its lowest node rests 2.2 cm inside
// the ground box (measured; 4.0 cm above it with btStaticPlaneShape, which its sparse SDF cannot
// measure), so the bound is 3 cm; the centre of mass within 3 cm of the reference's for the same
// reason (measured 0.321 m against 0.337 m; XPBD's particles rest exactly on the ground).
TEST(BulletPeer, BunnyComesToRestLikeTheReference) {
  const SoftBodyWorld w = dropped_bunny();
  SimState s, r;
  ASSERT_NO_FATAL_FAILURE(run_peer_and_reference(w, 240, &s, &r));
  const FrameDiagnostics d = diagnose(w, s, 240, 4.0);
  EXPECT_EQ(d.non_finite, 0);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_NEAR(d.volume_ratio, 1.0, 0.01) << "pose-volume conservation";
  EXPECT_LT(d.kinetic_energy, 2.0) << "nearly at rest (measured 0.74 J of 200 kg, 9 cm/s)";
  EXPECT_GT(d.contacts, 0);
  double lowest = kInf;
  for (const auto& x : s.x) lowest = std::min(lowest, x.y());
  EXPECT_NEAR(lowest, 0.0, 0.03) << "resting on the ground";
  EXPECT_NEAR(com_height(w, s), com_height(w, r), 0.03);
  std::printf("bullet: COM %.4f m (reference %.4f m), volume ratio %.5f, KE %.3g J, contacts %d\n", com_height(w, s),
              com_height(w, r), d.volume_ratio, d.kinetic_energy, d.contacts);
}

// What the peer cannot map is refused with the reason, never simulated differently in silence.
TEST(BulletPeer, RefusesWhatItCannotMap) {
  SoftBodyWorld w = dropped_bunny();
  SdfNode torus;
  torus.kind = SdfKind::Torus;
  torus.major_radius = 1;
  torus.minor_radius = 0.2;
  torus.pointer = "/sdf/children/1";
  SdfNode sphere;
  sphere.kind = SdfKind::Sphere;
  sphere.radius = 1;
  SdfNode world;
  world.kind = SdfKind::Union;
  world.children = {sphere, torus};
  w.sdf = world;
  std::string why;
  EXPECT_EQ(bullet_backend().create(w, &why), nullptr);
  EXPECT_NE(why.find("no shape for the SDF world's torus at /sdf/children/1"), std::string::npos) << why;
  w.sdf = sphere;
  EXPECT_NE(bullet_backend().create(w, &why), nullptr) << "a sphere is a Bullet shape";
  w.sdf.reset();
  w.nh_mu[0] = 1e5;
  EXPECT_EQ(bullet_backend().create(w, &why), nullptr);
  EXPECT_NE(why.find("Neo-Hookean"), std::string::npos) << why;
  w.nh_mu[0] = 0;
  Attachment a;
  a.particle = 0;
  a.corner = w.tets[1];
  a.weight = {0.25, 0.25, 0.25, 0.25};
  w.attachments.push_back(a);
  EXPECT_EQ(bullet_backend().create(w, &why), nullptr);
  EXPECT_NE(why.find("no attachments between bodies"), std::string::npos) << why;
}

// Found by hand (`softmarch simulate --impl bullet` on a scene with a sphere of radius 1e10 m whose
// top is under the bunny): Bullet crashed, SIGSEGV in btSoftBody::checkContact, for radii from about
// 1e10 m on; at 1e8 m it ran with contacts that were rounding. The peer now refuses a shape whose
// bounds reach past 2²⁴ soft-body margins (1 mm) from the origin, where a float rounds a coordinate
// by more than the margin, and names it; one within that is stepped.
TEST(BulletPeer, RefusesAShapeItsFloatCannotPlace) {
  SoftBodyWorld w = dropped_bunny();
  SdfNode sphere;
  sphere.kind = SdfKind::Sphere;
  sphere.pointer = "/sdf/children/0";
  std::string why;
  for (double r : {1e10, 1e4}) {
    sphere.radius = r;
    sphere.transform.translate = Vec3d(0, -r, 0);
    w.sdf = sphere;
    EXPECT_EQ(bullet_backend().create(w, &why), nullptr) << r;
    EXPECT_NE(why.find("the SDF world's sphere at /sdf/children/0 reaches 2e+"), std::string::npos) << why;
    EXPECT_NE(why.find("more than the soft bodies' collision margin of 0.001 m"), std::string::npos) << why;
  }
  sphere.radius = 1e3;  // 2 km from the origin: rounded by 0.12 mm
  sphere.transform.translate = Vec3d(0, -1e3, 0);
  w.sdf = sphere;
  auto peer = bullet_backend().create(w, &why);
  ASSERT_NE(peer, nullptr) << why;
  for (int f = 0; f < 30; ++f) peer->step_frame();
  EXPECT_EQ(diagnose(w, peer->state(), 30, 0.5).non_finite, 0);
}

// Found by a random-scene fuzzer (`softmarch simulate --impl bullet`): an initial velocity of 1e100
// m/s, gravity of 1e300 m/s² and a bunny scaled by 1e-9 (edges of 1e-10 m at 0.5 m from the
// origin, where a float rounds by 3e-8 m) each went NaN in Bullet's first frame, where the
// reference stepped them. Refused now with the number and where (an edge no longer than float's
// rounding of its ends' coordinates, 2⁻²⁴ of the largest, where they start); a bunny scaled by
// 1e-3 (edges of 10 µm or more against 30 nm) is taken, as are the benchmark's 1000 bunnies (checked
// by hand: building them takes 6 s; bench_xpbd's Bullet rows would throw on a refusal). (A
// stressed start, flattened or collapsed, keeps its rest lengths: RandomWorldsAreRefusedWithAReason
// OrStepped failed at once when the first version measured the tets' volumes where they start.)
TEST(BulletPeer, RefusesWhatAFloatCannotHold) {
  std::string why;
  SoftBodyWorld fast = dropped_bunny();
  fast.v[3] = Vec3d(1e100, 0, 0);
  EXPECT_EQ(bullet_backend().create(fast, &why), nullptr);
  EXPECT_NE(why.find("the bullet peer works in float: the velocity of particle 3 of body 0 is 1e+100"), std::string::npos) << why;
  SoftBodyWorld heavy = dropped_bunny();
  heavy.physics.gravity = Vec3d(0, -1e300, 0);
  EXPECT_EQ(bullet_backend().create(heavy, &why), nullptr);
  EXPECT_NE(why.find("gravity is -1e+300, which a float cannot hold"), std::string::npos) << why;
  for (double scale : {1e-9, 1e-3}) {
    SoftBodyWorld w;
    Body b;
    b.mesh = kBunny;
    b.translate = Vec3d(0, 0.5, 0);
    b.scale = scale;
    add_body(w, io::read_tetgen(kBunny), b, "/bodies/0");
    auto peer = bullet_backend().create(w, &why);
    if (scale < 1e-6) {
      EXPECT_EQ(peer, nullptr);
      EXPECT_NE(why.find("m long at rest, no longer than a float's rounding of its ends' coordinates"), std::string::npos) << why;
    } else {
      ASSERT_NE(peer, nullptr) << why;
      peer->step_frame();
      EXPECT_EQ(diagnose(w, peer->state(), 1, w.physics.dt).non_finite, 0);
    }
  }
}

// The SDF world as Bullet rigid shapes: a bunny dropped onto a box (turned 30° about y, so the
// placement's rotation is exercised) lying on a big sphere, no ground, both the peer and the
// reference, 4 s. The world's objects are primitives, so Bullet sees the same surfaces. Both must
// rest on it: no inverted tet, volume within 1%, the lowest node within 3 cm of the SDF's zero level
// and the centres of mass within 3 cm of each other (the bounds of the ground test above, for the
// same reasons).
TEST(BulletPeer, BunnyRestsOnAnSdfWorldOfPrimitives) {
  SoftBodyWorld w = dropped_bunny();
  w.physics.ground_height.reset();
  SdfNode box;
  box.kind = SdfKind::Box;
  box.half_extents = Vec3d(1.5, 0.1, 1.5);
  box.transform.translate = Vec3d(0, -0.1, 0);
  box.transform.rotate_deg = Vec3d(0, 30, 0);
  SdfNode ball;
  ball.kind = SdfKind::Sphere;
  ball.radius = 5;
  ball.transform.translate = Vec3d(0, -5.15, 0);
  SdfNode world;
  world.kind = SdfKind::Union;
  world.children = {box, ball};
  w.sdf = world;
  SimState s, r;
  ASSERT_NO_FATAL_FAILURE(run_peer_and_reference(w, 240, &s, &r));
  const FrameDiagnostics d = diagnose(w, s, 240, 4.0);
  EXPECT_EQ(d.non_finite, 0);
  EXPECT_EQ(d.inverted_tets, 0);
  EXPECT_NEAR(d.volume_ratio, 1.0, 0.01);
  EXPECT_GT(d.contacts, 0);
  double lowest = kInf;
  for (const auto& x : s.x) lowest = std::min(lowest, ref::distance(*w.sdf, x));
  EXPECT_NEAR(lowest, 0.0, 0.03) << "resting on the SDF world";
  EXPECT_NEAR(com_height(w, s), com_height(w, r), 0.03);
  std::printf("bullet on SDF primitives: lowest node at f = %.4f m, COM %.4f m (reference %.4f m), volume ratio %.5f, contacts %d\n",
              lowest, com_height(w, s), com_height(w, r), d.volume_ratio, d.contacts);
}

// Body against body on the peer (physics.body_contacts: Bullet's VF_SS, its nodes against the other
// body's faces, which the peer appends from the boundary triangles; without faces VF_SS had nothing
// to collide with and bodies passed through each other). Two bunnies 2 cm apart along x, no
// gravity, approaching at 0.3 m/s each (1 mm a substep between them), 2 s. With the key on the
// peer must stop them (their centres never pass; measured: closest 0.62 m apart), with it off
// they pass through each other. What VF_SS does not do is keep them apart: it tests each node
// against the other's faces within the two margins (2 mm), and a node that gets past a face
// layer is inside and no longer pushed, so the bunnies end entangled, a vertex 0.19 m inside the
// other (measured, BodyContacts::overlap), where the reference's pass on the same scene leaves
// none deeper than 1 mm (one substep's approach; measured 4e-17 m, closest 0.85 m) and they bounce
// apart. (The
// bunny of conformance case simulate.bunny_on_slab lands at 1.4 m/s and falls through the slab.)
TEST(BulletPeer, BodiesCollideWithVertexFaceContacts) {
  const TetMesh mesh = io::read_tetgen(kBunny);
  const double width = mesh.bounds().extent().x();
  auto world = [&](bool contacts) {
    SoftBodyWorld w;
    w.physics.gravity = Vec3d::Zero();
    w.physics.body_contacts = contacts;
    for (int k = 0; k < 2; ++k) {
      Body b;
      b.mesh = kBunny;
      b.translate = Vec3d(k * (width + 0.02), 0, 0);
      add_body(w, mesh, b, "/bodies/" + std::to_string(k));
      const SoftBodyRange& r = w.bodies.back();
      for (int i = r.vertex_begin; i < r.vertex_end; ++i) w.v[static_cast<std::size_t>(i)] = Vec3d(k ? -0.3 : 0.3, 0, 0);
    }
    return w;
  };
  auto centre_gap = [](const SoftBodyWorld& w, const SimState& s) {  // mean x of body 1 less body 0's
    double c[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
      const SoftBodyRange& r = w.bodies[static_cast<std::size_t>(k)];
      for (int i = r.vertex_begin; i < r.vertex_end; ++i) c[k] += s.x[static_cast<std::size_t>(i)].x() / (r.vertex_end - r.vertex_begin);
    }
    return c[1] - c[0];
  };
  struct Outcome {
    double min_gap = kInf, depth = 0;
  };
  auto run = [&](Simulation& sim, const SoftBodyWorld& w) {
    const ref::BodyContacts bc(w);
    Outcome o;
    for (int f = 1; f <= 120; ++f) {
      sim.step_frame();
      const SimState s = sim.state();
      EXPECT_EQ(diagnose(w, s, f, f * w.physics.dt).non_finite, 0) << "frame " << f;
      o.min_gap = std::min(o.min_gap, centre_gap(w, s));
      o.depth = std::max(o.depth, bc.overlap(s.x.data()).max_depth);
    }
    return o;
  };
  Outcome peer[2];
  for (int on = 0; on < 2; ++on) {
    const SoftBodyWorld w = world(on == 1);
    std::string why;
    auto sim = bullet_backend().create(w, &why);
    ASSERT_NE(sim, nullptr) << why;
    peer[on] = run(*sim, w);
  }
  const SoftBodyWorld w = world(true);
  ref::ReferenceSimulation ref_sim(w);
  const Outcome reference = run(ref_sim, w);
  EXPECT_LT(peer[0].min_gap, 0.0) << "without body contacts they pass through each other";
  EXPECT_GT(peer[1].min_gap, 0.0) << "with them the centres must not pass";
  EXPECT_LT(reference.depth, 1e-3) << "the reference's pass: one substep's approach at most";
  std::printf("two bunnies at 0.3 m/s each, 2 s: bullet VF_SS closest centres %.4f m, deepest vertex %.3g m; without "
              "contacts %.4f m; reference closest %.4f m, deepest %.3g m\n",
              peer[1].min_gap, peer[1].depth, peer[0].min_gap, reference.min_gap, reference.depth);
}

// The peer on the random worlds of the XPBD property tests (test::random_world: blocks with pins,
// rigid to soft edges, volumes off or on, Neo-Hookean bodies, friction, the ground, SDF unions of a
// sphere, box, capsule and tilted plane, body contacts), and on their stressed starts (mirrored,
// flattened, collapsed to a point): Bullet is the benchmark's baseline and a conformance backend, so
// on every world it must either refuse with a reason (a Neo-Hookean body) or step 10 frames without
// crashing, and say whether its state is finite (the conformance runner reports a non-finite state
// as a failure; measured: finite in every case).
RC_GTEST_PROP(BulletPeer, RandomWorldsAreRefusedWithAReasonOrStepped, ()) {
  test::RandomWorld c;
  c.ground = test::coin();
  c.sdf = test::coin();
  c.body_contacts = test::coin();
  c.spacing = test::pick(3, 11) * 0.1;
  SoftBodyWorld w = test::random_world(c);
  const int start = test::pick(0, 4);  // test::stress_start's
  test::stress_start(w, start);
  std::string why;
  auto peer = bullet_backend().create(w, &why);
  bool nh = false;
  for (double m : w.nh_mu) nh = nh || m > 0;
  if (!peer) {
    RC_LOG() << "refused: " << why << "\n";
    RC_ASSERT(!why.empty());
    RC_ASSERT(nh);  // the only thing these worlds hold that it cannot map
    return;
  }
  RC_ASSERT(!nh);
  for (int f = 0; f < 10; ++f) peer->step_frame();
  const SimState s = peer->state();
  bool finite = true;
  for (std::size_t i = 0; i < s.x.size(); ++i) finite = finite && s.x[i].allFinite() && s.v[i].allFinite();
  RC_CLASSIFY(finite, "finite");
  RC_CLASSIFY(start > 0, "stressed start");
}

// The scene's "pin" (build_world: inverse mass 0) on every simulate backend: a coarse bunny hung
// by the 11 vertices of its ears (the world box y ≥ 1.4 m, the bunny translated 1 m up; no
// ground), edge compliance 1e-6, damping 2/s, 3 s. Each pinned vertex ends where it started: in
// the reference bit for bit (nothing moves a particle of inverse mass 0); in the float backends
// to the rounding of its position into float and back, ½ ulp at |x| < 2 m = 1.2e-7 m (the
// optimized backend holds it relative to its body's origin, nearer than that; Bullet in world
// coordinates). The rest hangs from them: its centre of mass stays within the bunny's size of where
// it started (free fall would take it 44 m down in 3 s) and below the pins.
TEST(SimulateBackends, PinnedVerticesHoldOnEveryBackend) {
  conform::register_all_backends();
  const SoftBodyWorld w = build_world(parse_scene(R"({"bodies": [{"mesh": ")" + kBunny + R"(.node", "translate": [0, 1, 0],
      "edge_compliance": 1e-6, "volume_compliance": 0, "pin": {"box": {"min": [-1, 1.4, -1], "max": [1, 2, 1]}}}],
      "physics": {"damping": 2}})", "s.json"));
  std::vector<std::size_t> pinned;
  double pin_y = kInf;
  for (std::size_t i = 0; i < w.x.size(); ++i)
    if (w.inv_mass[i] == 0) {
      pinned.push_back(i);
      pin_y = std::min(pin_y, w.x[i].y());
    }
  ASSERT_EQ(pinned.size(), 11u);
  SimState start;
  start.x = w.x;
  const double com0 = com_height(w, start);
  for (const auto& backend : Registry::instance().simulate()) {
    std::string why;
    auto sim = backend->create(w, &why);
    ASSERT_NE(sim, nullptr) << backend->name() << ": " << why;
    for (int f = 0; f < 180; ++f) sim->step_frame();
    const SimState& s = sim->state();
    const double tol = backend->name() == "reference" ? 0.0 : 1.2e-7;
    double moved = 0;
    for (std::size_t i : pinned) moved = std::max(moved, (s.x[i] - w.x[i]).cwiseAbs().maxCoeff());
    EXPECT_LE(moved, tol) << backend->name();
    const FrameDiagnostics d = diagnose(w, s, 180, 3.0);
    EXPECT_EQ(d.non_finite, 0) << backend->name();
    const double com = com_height(w, s);
    EXPECT_LT(com0 - com, 0.5) << backend->name() << ": hangs, not falls";
    EXPECT_LT(com, pin_y) << backend->name() << ": below its pins";
    std::printf("%s: pinned vertices moved %.3g m; centre of mass %.4f m (from %.4f), KE %.3g J, edge strain %.3g, inverted %d\n",
                backend->name().c_str(), moved, com, com0, d.kinetic_energy, d.max_edge_strain, d.inverted_tets);
  }
}

// Moving pins on every backend: the coarse bunny hung by its ears (the box above y = 1.4 m), which
// turn about the vertical through their centroid at 2 rad/s while moving at 0.2 m/s along x, for
// 1 s (60 frames of 10 substeps, t = 600 h). The pinned vertices must be on their path: the
// reference sets them there in double (0); the optimized backend rounds them relative to its
// body's origin into float, ½ ulp of 1 m = 6e-8 m, and back (1.2e-7 m as above); Bullet (float)
// moves a massless node by v h with v = (target − x) / h, each a float rounding of coordinates
// below 2 m (1.2e-7 m), 3 of them: 3.6e-7 m. The body turns with its ears: the horizontal offset of
// its free vertices' centre from the ears' centroid turns the same way, by more than half the
// ears' 2 rad and less than 1.5 times it. Not by exactly 2 rad: the body starts upright with its
// centre off the ears' vertical, so it also swings toward hanging below them, which turns that
// offset too (the three backends: 1.51 to 1.54 rad). A backend that dropped the turn would give
// about 0, one that turned the wrong way a negative angle (below, 2π less).
TEST(SimulateBackends, MovingPinsFollowTheirPathOnEveryBackend) {
  conform::register_all_backends();
  const SoftBodyWorld w = build_world(parse_scene(R"({"bodies": [{"mesh": ")" + kBunny + R"(.node", "translate": [0, 1, 0],
      "edge_compliance": 1e-6, "volume_compliance": 0, "pin": {"box": {"min": [-1, 1.4, -1], "max": [1, 2, 1]},
      "velocity": [0.2, 0, 0], "angular_velocity": [0, 2, 0]}}],
      "physics": {"damping": 2}})", "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 1u);
  const PinMotion& m = w.pin_motions[0];
  ASSERT_EQ(m.particles.size(), 11u);
  const double t = 600 * (w.physics.dt / w.physics.substeps);
  const Vec3d pins_end = m.centre + m.velocity * t;  // the ears' centroid moves with the path's centre
  const Vec3d r0 = free_centre(w, w.x) - m.centre;
  for (const auto& backend : Registry::instance().simulate()) {
    double off = 0;
    std::unique_ptr<Simulation> sim = stepped_on_path(*backend, w, m, 60, &off);
    ASSERT_NE(sim, nullptr);
    const SimState& s = sim->state();
    const Vec3d r = free_centre(w, s.x) - pins_end;
    const double turned = turn_about_y(r0, r);
    const FrameDiagnostics d = diagnose(w, s, 60, t);
    EXPECT_EQ(d.non_finite, 0) << backend->name();
    EXPECT_GT(turned, 1.0) << backend->name();
    EXPECT_LT(turned, 3.0) << backend->name();
    std::printf("%s: pinned vertices %.3g m off their path; the body turned %.3f rad (the ears 2); edge strain %.3g, inverted %d\n",
                backend->name().c_str(), off, turned, d.max_edge_strain, d.inverted_tets);
  }
}

// Keyframed pins on every backend: the bunny hung by its ears, which keyframes lift by 0.2 m, move
// 0.3 m along x and turn a quarter turn about the vertical in 0.5 s, then hold; 1 s (600 substeps).
// The pinned vertices on their path to the tolerances of MovingPinsFollowTheirPathOnEveryBackend
// (the same rounding); the body carried along: its free vertices' centre moved along x by more
// than half the ears' 0.3 m (measured 0.467 to 0.482 m: the body hangs off the ears' vertical, so
// the quarter turn about it swings the body round too), and the horizontal offset from the ears'
// centroid turned the ears' way, by more than a third of their π/2 and less than π (measured
// 1.477 to 1.505 rad). A backend that dropped the keyframes would not move; one that turned the
// wrong way, near 2π.
TEST(SimulateBackends, KeyframedPinsCarryTheBunnyOnEveryBackend) {
  conform::register_all_backends();
  const SoftBodyWorld w = build_world(parse_scene(R"({"bodies": [{"mesh": ")" + kBunny + R"(.node", "translate": [0, 1, 0],
      "edge_compliance": 1e-6, "volume_compliance": 0, "pin": {"box": {"min": [-1, 1.4, -1], "max": [1, 2, 1]},
      "keyframes": [{"time": 0.5, "translate": [0.3, 0.2, 0], "rotate_deg": [0, 90, 0]}]}}],
      "physics": {"damping": 2}})", "s.json"));
  ASSERT_EQ(w.pin_motions.size(), 1u);
  const PinMotion& m = w.pin_motions[0];
  ASSERT_EQ(m.particles.size(), 11u);
  const double t = 600 * (w.physics.dt / w.physics.substeps);
  const Vec3d pins_end = m.centre + Vec3d(0.3, 0.2, 0);
  const Vec3d c0 = free_centre(w, w.x), r0 = c0 - m.centre;
  for (const auto& backend : Registry::instance().simulate()) {
    double off = 0;
    std::unique_ptr<Simulation> sim = stepped_on_path(*backend, w, m, 60, &off);
    ASSERT_NE(sim, nullptr);
    const SimState& s = sim->state();
    const Vec3d c = free_centre(w, s.x), r = c - pins_end;
    const double turned = turn_about_y(r0, r);
    const FrameDiagnostics d = diagnose(w, s, 60, t);
    EXPECT_EQ(d.non_finite, 0) << backend->name();
    EXPECT_GT(c.x() - c0.x(), 0.15) << backend->name();
    EXPECT_GT(turned, kPi / 6) << backend->name();
    EXPECT_LT(turned, kPi) << backend->name();
    std::printf("%s: pinned vertices %.3g m off their path; the body moved %.3f m along x (the ears 0.3) and turned %.3f rad (the "
                "ears %.3f); edge strain %.3g, inverted %d\n",
                backend->name().c_str(), off, c.x() - c0.x(), turned, kPi / 2, d.max_edge_strain, d.inverted_tets);
  }
}

// The lift of XpbdBodies.MovingSlabCarriesTheBunny (tests/optimized) on the Bullet peer: Bullet's
// vertex–face soft–soft contacts (VF_SS) take a face of massless nodes (its contact weight is then
// the node's alone), but the bunny rides the slab only for a while and then passes through it, as
// VF_SS lets a node through a face layer it crosses in one substep (oracles/bullet/soft_body.cpp).
// Kept as a measured limitation: the bunny ends below the slab's top (1.2 m); were Bullet to carry
// it, this test fails and the docs' statement is stale. Measured: lowest point −2.84 m, centre of
// mass velocity −4.15 m/s after 2 s (free fall from the start would be −19.6 m/s).
TEST(SimulateBackends, BulletLetsTheBunnyThroughAMovingSlab) {
  conform::register_all_backends();
  const SoftBodyWorld w = conform::lifted_slab_world(kBunny);
  const SimulateBackend* bullet = Registry::instance().find_simulate("bullet");
  ASSERT_NE(bullet, nullptr);
  std::string why;
  auto sim = bullet->create(w, &why);
  ASSERT_NE(sim, nullptr) << why;
  for (int f = 0; f < 120; ++f) sim->step_frame();
  const SimState s = sim->state();
  double m = 0, vy = 0, lowest = kInf;
  for (int i = w.bodies[1].vertex_begin; i < w.bodies[1].vertex_end; ++i) {
    const auto k = static_cast<std::size_t>(i);
    m += 1 / w.inv_mass[k];
    vy += s.v[k].y() / w.inv_mass[k];
    lowest = std::min(lowest, s.x[k].y());
  }
  std::printf("bullet: the bunny's lowest point %.4f m (the slab's top 1.2 m), its velocity %.4f m/s (the lift's 0.5); the slab's "
              "vertex 0 at %.6f m (its path 0.2 + 1.0)\n",
              lowest, vy / m, s.x[0].y());
  EXPECT_EQ(diagnose(w, s, 120, 2.0).non_finite, 0);
  EXPECT_NEAR(s.x[0].y(), 1.2, 3.6e-7) << "the slab on its path";
  EXPECT_LT(lowest, 1.19) << "Bullet now carries the bunny: update docs/xpbd.md";
}
