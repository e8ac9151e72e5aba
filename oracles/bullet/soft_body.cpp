// The `bullet` simulate backend: Bullet's own soft body (btSoftBody in a btSoftRigidDynamicsWorld)
// built from the same tet meshes — one node per vertex with the same lumped masses, one link per
// tet edge, the tets appended — with the same substeps, as the peer the benchmark compares with.
//
// Bullet's soft body is PBD, not XPBD, so the parameters map approximately (stated here, once):
//   - link stiffness kLST = Σw / (Σw + α/h²) with Σw the body's mean of w_a + w_b over its links:
//     the fraction of the constraint error one XPBD iteration removes (1 for compliance 0);
//   - volume: Bullet has no per-tet volume constraint; setPose(volume) with kVC = 20 (Bullet's soft
//     body demos' value) keeps the whole body's volume when volume_compliance is 0, kVC = 0 else;
//   - friction kDF = the body's dynamic friction (Bullet has no static friction for soft nodes);
//   - damping kDP = min(1, damping · h) per substep (as v *= 1 − damping h);
//   - collision margins 1 mm on the soft body, 0 on the ground (a box 2 m thick, top at the height);
//   - body against body (physics.body_contacts): Bullet's vertex–face soft-soft collisions
//     (fCollision::VF_SS) against each body's boundary triangles, appended as its faces. VF_SS is a
//     proximity test within the two margins (2 mm): it stops slow bodies but does not keep them
//     apart (test BodiesCollideWithVertexFaceContacts) and misses a node that crosses a face layer
//     in one substep (conformance case simulate.bunny_on_slab: its normal, from the face's
//     closest point to the node, turns inward once the node is past the face, and the push then
//     carries it through). Tried and not kept: margins of 2 and 4 mm (the bunny still sank into
//     the slab, 77 vertices inside at 4 mm); Bullet's cluster collisions (fCollision::CL_SS,
//     generateClusters(8 / 32 / 128)): the bunny lands and rests, then slides across the slab
//     (its centre 0.2 m in 1.3 s and 0.67 m in 2.3 s at 32 clusters) and falls off it, at 8
//     clusters by frame 110;
//   - moving pins (world.pin_motions): their nodes have mass 0, and before each substep (Bullet's
//     pre-tick callback) their velocity is set to take them to their path's point at the substep's
//     end, (pin_path(t + h) − x) / h, which btSoftBody::predictMotion moves a massless node by;
//   - the SDF world: each of its objects (core union_objects: the nodes below plain unions) becomes
//     a static rigid body with the primitive's Bullet shape (shapes.h; a plane is a thick box), so
//     a world of spheres, boxes, capsules, capped cylinders and planes collides as the XPBD solvers'
//     does (the union's field is the minimum of its objects'). Soft-rigid contacts go through
//     Bullet's own sparse SDF of each convex shape (fCollision::SDF_RS), not through softmarch's.
// Not mapped, so create() refuses with the reason: an SDF object Bullet has no shape for (CSG,
// smooth blends, a torus, ...), one whose bounds reach past 2²⁴ mm (16.8 km) from the origin
// (Bullet's float places its surface no better than its rounding, more than the 1 mm margin
// there; a sphere of radius 1e10 m crashed it), a number a float cannot hold or an edge shorter
// than float's rounding where it starts (float_range), and Neo-Hookean bodies (Bullet's deformable
// world is a different solver). Two bodies started in the same place with body contacts on go NaN in
// Bullet's VF_SS in the first frame (found by hand); `simulate` stops there with exit code 1.
#include <BulletSoftBody/btDefaultSoftBodySolver.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

#include "oracles/bullet/bullet.h"
#include "oracles/bullet/shapes.h"

namespace softmarch::bullet {

namespace {

constexpr double kSoftMargin = 0.001;  // m: the soft bodies' collision margin (below)

// The SDF world's objects; an empty string, or why Bullet cannot take it: a shape it has none for,
// or one so large or so far out that Bullet's float cannot place its surface to within the soft
// bodies' margin: a float rounds a coordinate X by up to 2⁻²⁴ X, so past X = 2²⁴ · 1 mm (16.8 km)
// of the shape's bounds from the origin its contacts are rounding. (Found by hand: a sphere of
// radius 1e10 m under the bunny crashed Bullet, SIGSEGV inside btSoftBody::checkContact, from
// about 1e10 m on; at 1e8 m it ran, with 2388 J of kinetic energy where the bunny had 7.7 J at 1e6.)
std::string sdf_objects(const SoftBodyWorld& w, std::vector<const SdfNode*>* objects) {
  if (!w.sdf) return {};
  union_objects(*w.sdf, objects, /*split_coloured=*/true);
  for (const SdfNode* o : *objects) {
    const std::string at = o->pointer.empty() ? "(root)" : o->pointer;
    const std::optional<PlacedShape> ps = primitive_shape(*o, PlaneAs::ThickBox);
    if (!ps)
      return std::string("the bullet peer has no shape for the SDF world's ") + to_string(o->kind) + " at " + at +
             " (it takes spheres, boxes, capsules, capped cylinders and planes, and unions of them)";
    btVector3 lo, hi;
    ps->shape->getAabb(ps->placement, lo, hi);
    double far = 0;
    for (int d = 0; d < 3; ++d) far = std::max({far, std::abs(static_cast<double>(lo[d])), std::abs(static_cast<double>(hi[d]))});
    if (!(far * 0x1p-24 <= kSoftMargin)) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "the SDF world's %s at %s reaches %.3g m from the origin, where Bullet's float rounds a coordinate by "
                    "up to %.3g m, more than the soft bodies' collision margin of %g m (the bullet peer takes shapes "
                    "within %.3g m)",
                    to_string(o->kind), at.c_str(), far, far * 0x1p-24, kSoftMargin, kSoftMargin * 0x1p24);
      return buf;
    }
  }
  return {};
}

// Bullet's soft bodies here are its float build's: every number the peer hands it must be a float
// (finite; normal where it divides: 1.2e-38 to 3.4e38), and every edge's rest length longer than
// a float's rounding of its ends' coordinates where they start (2⁻²⁴ of the largest). An empty
// string, or why not. (Found by a random-scene fuzzer: an initial velocity of 1e100 m/s, gravity
// of 1e300 m/s² and a bunny scaled by 1e-9, whose edges of 1e-10 m float's rounding at 0.5 m
// swamps, each went NaN in Bullet's frame 1. The reference stepped all three; the optimized twin
// refuses the first two, as here, and steps the third about the body's own origin.)
std::string float_range(const SoftBodyWorld& w) {
  constexpr double kMax = std::numeric_limits<float>::max(), kMin = std::numeric_limits<float>::min();
  auto finite = [&](double v) { return std::isfinite(v) && std::abs(v) <= kMax; };
  auto normal = [&](double v) { return finite(v) && std::abs(v) >= kMin; };
  auto no = [](const std::string& what, double v) {
    char num[32];
    std::snprintf(num, sizeof num, "%.3g", v);
    return "the bullet peer works in float: " + what + " is " + num +
           ", which a float cannot hold (finite, normal where it divides: 1.2e-38 to 3.4e38); the reference backend takes it in double";
  };
  const std::vector<SoftBodyRange> ranges = body_ranges(w);
  for (std::size_t b = 0; b < ranges.size(); ++b) {
    const SoftBodyRange& r = ranges[b];
    for (int i = r.vertex_begin; i < r.vertex_end; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const std::string who = "particle " + std::to_string(i - r.vertex_begin) + " of body " + std::to_string(b);
      for (int k = 0; k < 3; ++k) {
        if (!finite(w.x[u][k])) return no("the position of " + who, w.x[u][k]);
        if (!finite(w.v[u][k])) return no("the velocity of " + who, w.v[u][k]);
      }
      if (w.inv_mass[u] != 0 && !normal(1 / w.inv_mass[u])) return no("the mass of " + who, 1 / w.inv_mass[u]);
    }
    for (int e = r.edge_begin; e < r.edge_end; ++e) {
      const auto u = static_cast<std::size_t>(e);
      const double far = std::max(w.x[static_cast<std::size_t>(w.edges[u][0])].cwiseAbs().maxCoeff(),
                                  w.x[static_cast<std::size_t>(w.edges[u][1])].cwiseAbs().maxCoeff());
      if (!(far * 0x1p-24 < w.edge_rest[u])) {
        char buf[400];
        std::snprintf(buf, sizeof buf,
                      "the bullet peer works in float: edge %d of body %d is %.3g m long at rest, no longer than a float's "
                      "rounding of its ends' coordinates (%.3g m at %.3g m from the origin), so Bullet cannot resolve it "
                      "(the reference and the optimized twin, which holds each body about its own origin, take it)",
                      e - r.edge_begin, static_cast<int>(b), w.edge_rest[u], far * 0x1p-24, far);
        return buf;
      }
    }
  }
  const double h = w.physics.dt / w.physics.substeps;
  if (!normal(h)) return no("the substep dt / substeps", h);
  for (int k = 0; k < 3; ++k)
    if (!finite(w.physics.gravity[k])) return no("gravity", w.physics.gravity[k]);
  if (w.physics.ground_height && !finite(*w.physics.ground_height)) return no("the ground height", *w.physics.ground_height);
  return {};
}

class BulletSimulation final : public Simulation {
 public:
  explicit BulletSimulation(const SoftBodyWorld& w) : w_(w) {
    config_ = std::make_unique<btSoftBodyRigidBodyCollisionConfiguration>();
    dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
    broadphase_ = std::make_unique<btDbvtBroadphase>();
    solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
    soft_solver_ = std::make_unique<btDefaultSoftBodySolver>();
    world_ = std::make_unique<btSoftRigidDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(), config_.get(),
                                                         soft_solver_.get());
    world_->setGravity(bt(w.physics.gravity));
    btSoftBodyWorldInfo& info = world_->getWorldInfo();
    info.m_gravity = bt(w.physics.gravity);
    info.air_density = 0;
    info.m_broadphase = broadphase_.get();
    info.m_dispatcher = dispatcher_.get();
    info.m_sparsesdf.Initialize();
    const double h = w.physics.dt / w.physics.substeps;
    if (w.physics.ground_height) {
      // A thick box rather than btStaticPlaneShape: soft-rigid contacts go through Bullet's sparse
      // SDF of convex shapes (GJK), which has no distance for the (concave) plane shape.
      ground_shape_ = std::make_unique<btBoxShape>(btVector3(1000, 1, 1000));
      ground_shape_->setMargin(0);
      btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, ground_shape_.get());
      ci.m_startWorldTransform.setOrigin(btVector3(0, static_cast<btScalar>(*w.physics.ground_height) - 1, 0));
      ground_ = std::make_unique<btRigidBody>(ci);
      ground_->setFriction(1);
      world_->addRigidBody(ground_.get());
    }
    std::vector<const SdfNode*> objects;
    sdf_objects(w, &objects);
    for (const SdfNode* o : objects) {
      PlacedShape ps = *primitive_shape(*o, PlaneAs::ThickBox);
      btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, ps.shape.get());
      ci.m_startWorldTransform = ps.placement;
      auto body = std::make_unique<btRigidBody>(ci);
      body->setFriction(1);
      world_->addRigidBody(body.get());
      sdf_shapes_.push_back(std::move(ps.shape));
      sdf_bodies_.push_back(std::move(body));
    }
    for (const SoftBodyRange& r : body_ranges(w)) {
      const int n = r.vertex_end - r.vertex_begin;
      std::vector<btVector3> x;
      std::vector<btScalar> m;
      for (int i = r.vertex_begin; i < r.vertex_end; ++i) {
        x.push_back(bt(w.x[static_cast<std::size_t>(i)]));
        const double wi = w.inv_mass[static_cast<std::size_t>(i)];
        m.push_back(wi > 0 ? static_cast<btScalar>(1 / wi) : 0);
      }
      auto* sb = new btSoftBody(&info, n, x.data(), m.data());
      double sum_w = 0, alpha = 0;
      int links = 0;
      for (int e = r.edge_begin; e < r.edge_end; ++e) {
        const auto u = static_cast<std::size_t>(e);
        if (w.edge_compliance[u] < 0) continue;
        sb->appendLink(w.edges[u][0] - r.vertex_begin, w.edges[u][1] - r.vertex_begin);
        sum_w += w.inv_mass[static_cast<std::size_t>(w.edges[u][0])] + w.inv_mass[static_cast<std::size_t>(w.edges[u][1])];
        alpha = w.edge_compliance[u];
        ++links;
      }
      bool volume_stiff = false;
      for (int t = r.tet_begin; t < r.tet_end; ++t) {
        const auto& q = w.tets[static_cast<std::size_t>(t)];
        sb->appendTetra(q[0] - r.vertex_begin, q[1] - r.vertex_begin, q[2] - r.vertex_begin, q[3] - r.vertex_begin);
        volume_stiff |= w.volume_compliance[static_cast<std::size_t>(t)] == 0;
      }
      // The boundary triangles, which VF_SS tests the other bodies' nodes against (without faces a
      // soft body has nothing for them to collide with).
      if (w.physics.body_contacts)
        for (const auto& f : r.surface) sb->appendFace(f[0] - r.vertex_begin, f[1] - r.vertex_begin, f[2] - r.vertex_begin);
      for (int i = r.vertex_begin; i < r.vertex_end; ++i) sb->m_nodes[i - r.vertex_begin].m_v = bt(w.v[static_cast<std::size_t>(i)]);
      const double mean_w = links > 0 ? sum_w / links : 0;
      sb->m_materials[0]->m_kLST = static_cast<btScalar>(mean_w > 0 ? mean_w / (mean_w + alpha / (h * h)) : 1.0);
      sb->m_cfg.piterations = w.physics.iterations;
      sb->m_cfg.kDF = static_cast<btScalar>(std::min(1.0, r.dynamic_friction));
      sb->m_cfg.kDP = static_cast<btScalar>(std::min(1.0, w.physics.damping * h));
      sb->m_cfg.kVC = volume_stiff ? 20 : 0;
      // Rigid contacts through the sparse SDF; soft against soft by vertex against face (VF_SS),
      // as the XPBD solvers' boundary vertex against boundary triangle.
      sb->m_cfg.collisions = btSoftBody::fCollision::SDF_RS;
      if (w.physics.body_contacts) sb->m_cfg.collisions |= btSoftBody::fCollision::VF_SS;
      sb->setPose(volume_stiff, false);
      sb->getCollisionShape()->setMargin(static_cast<btScalar>(kSoftMargin));
      world_->addSoftBody(sb);
      bodies_.push_back(sb);
      begins_.push_back(r.vertex_begin);
    }
    for (std::size_t m = 0; m < w.pin_motions.size(); ++m)
      for (int i : w.pin_motions[m].particles)
        for (std::size_t b = 0; b < bodies_.size(); ++b)
          if (i >= begins_[b] && i - begins_[b] < bodies_[b]->m_nodes.size()) driven_.push_back({static_cast<int>(b), i - begins_[b], i, static_cast<int>(m)});
    if (!driven_.empty()) world_->setInternalTickCallback(&BulletSimulation::pre_tick, this, /*isPreTick=*/true);
  }

  ~BulletSimulation() override {
    for (btSoftBody* sb : bodies_) {
      world_->removeSoftBody(sb);
      delete sb;
    }
    if (ground_) world_->removeRigidBody(ground_.get());
    for (auto& b : sdf_bodies_) world_->removeRigidBody(b.get());
  }

  void step_frame() override {
    const btScalar dt = static_cast<btScalar>(w_.physics.dt);
    world_->stepSimulation(dt, w_.physics.substeps, dt / static_cast<btScalar>(w_.physics.substeps));
  }

  SimState state() const override {
    SimState s;
    s.x.resize(w_.x.size());
    s.v.resize(w_.x.size());
    for (std::size_t b = 0; b < bodies_.size(); ++b) {
      const btSoftBody* sb = bodies_[b];
      for (int i = 0; i < sb->m_nodes.size(); ++i) {
        const auto& nd = sb->m_nodes[i];
        const auto k = static_cast<std::size_t>(begins_[b] + i);
        s.x[k] = Vec3d(nd.m_x.x(), nd.m_x.y(), nd.m_x.z());
        s.v[k] = Vec3d(nd.m_v.x(), nd.m_v.y(), nd.m_v.z());
      }
      s.contacts += sb->m_rcontacts.size();
    }
    return s;
  }

 private:
  // Before each substep: the moving pins' nodes' velocities, to their path's point at its end.
  static void pre_tick(btDynamicsWorld* world, btScalar step) {
    auto* self = static_cast<BulletSimulation*>(world->getWorldUserInfo());
    ++self->ticks_;
    const double t = static_cast<double>(self->ticks_) * (self->w_.physics.dt / self->w_.physics.substeps);
    for (const Driven& d : self->driven_) {
      btSoftBody::Node& nd = self->bodies_[static_cast<std::size_t>(d.body)]->m_nodes[d.node];
      const Vec3d x = pin_path(self->w_.pin_motions[static_cast<std::size_t>(d.motion)], self->w_.x[static_cast<std::size_t>(d.particle)], t);
      nd.m_v = bt((x - Vec3d(nd.m_x.x(), nd.m_x.y(), nd.m_x.z())) / static_cast<double>(step));
    }
  }
  struct Driven {
    int body, node, particle, motion;
  };
  std::vector<Driven> driven_;
  long long ticks_ = 0;  // substeps stepped

  SoftBodyWorld w_;
  std::unique_ptr<btSoftBodyRigidBodyCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDefaultSoftBodySolver> soft_solver_;
  std::unique_ptr<btSoftRigidDynamicsWorld> world_;
  std::unique_ptr<btBoxShape> ground_shape_;
  std::unique_ptr<btRigidBody> ground_;
  std::vector<std::unique_ptr<btCollisionShape>> sdf_shapes_;
  std::vector<std::unique_ptr<btRigidBody>> sdf_bodies_;
  std::vector<btSoftBody*> bodies_;
  std::vector<int> begins_;
};

class BulletBackend final : public SimulateBackend {
 public:
  std::string name() const override { return "bullet"; }
  BackendRole role() const override { return BackendRole::Oracle; }
  std::string description() const override {
    return version() + " btSoftBody (PBD links + pose volume; ground and SDF primitives as rigid shapes), the peer for the benchmark (oracles/bullet)";
  }
  std::unique_ptr<Simulation> create(const SoftBodyWorld& world, std::string* why) const override {
    auto refuse = [&](const char* reason) -> std::unique_ptr<Simulation> {
      if (why) *why = reason;
      return nullptr;
    };
    if (world.physics.solver != Physics::Solver::GaussSeidel)
      return refuse("physics.solver \"direct\" has no Bullet counterpart (btSoftBody's solvers are iterative)");
    if (!world.attachments.empty())
      return refuse(
          "the bullet peer has no attachments between bodies (btSoftBody anchors tie a node to a rigid body, and its links "
          "join nodes of one soft body only)");
    std::vector<const SdfNode*> objects;
    if (const std::string no = sdf_objects(world, &objects); !no.empty()) {
      if (why) *why = no;
      return nullptr;
    }
    for (double mu : world.nh_mu)
      if (mu > 0) return refuse("the bullet peer has no Neo-Hookean bodies (Bullet's deformable world is another solver)");
    if (const std::string no = float_range(world); !no.empty()) {
      if (why) *why = no;
      return nullptr;
    }
    return std::make_unique<BulletSimulation>(world);
  }
};

}  // namespace

void register_simulate_backend(Registry& r) { r.add(std::make_unique<BulletBackend>()); }

}  // namespace softmarch::bullet
