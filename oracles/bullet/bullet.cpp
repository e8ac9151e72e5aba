// Point-to-shape distance through Bullet's GJK/EPA pair detector (the narrowphase Bullet uses for
// convex contacts). The point is a btSphereShape of radius 0, whose margin is 0.
#include "oracles/bullet/bullet.h"

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btStaticPlaneShape.h>
#include <btBulletCollisionCommon.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <LinearMath/btScalar.h>

#include <Eigen/Geometry>
#include <memory>

namespace softmarch::bullet {

std::string version() {
  return "Bullet " + std::to_string(BT_BULLET_VERSION / 100) + "." + std::to_string(BT_BULLET_VERSION % 100);
}

namespace {
btVector3 bt(const Vec3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()), static_cast<btScalar>(v.z()));
}
}  // namespace

std::optional<double> signed_distance(const SdfNode& n, const Vec3d& p) {
  std::unique_ptr<btConvexShape> shape;
  // Local frame of the Bullet shape relative to the node's local frame.
  Mat3d local_rot = Mat3d::Identity();
  Vec3d local_pos = Vec3d::Zero();
  switch (n.kind) {
    case SdfKind::Sphere:
      // btSphereShape carries its radius in its margin, which GJK handles exactly.
      shape = std::make_unique<btSphereShape>(static_cast<btScalar>(n.radius));
      break;
    case SdfKind::Box:
      shape = std::make_unique<btBoxShape>(bt(n.half_extents));
      shape->setMargin(0);
      break;
    case SdfKind::CappedCylinder:
      shape = std::make_unique<btCylinderShape>(bt(Vec3d(n.radius, n.half_height, n.radius)));
      shape->setMargin(0);
      break;
    case SdfKind::Capsule: {
      const Vec3d ab = n.b - n.a;
      const double len = ab.norm();
      shape = std::make_unique<btCapsuleShape>(static_cast<btScalar>(n.radius), static_cast<btScalar>(len));
      local_pos = 0.5 * (n.a + n.b);
      if (len > 0) local_rot = Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitY(), ab / len).toRotationMatrix();
      break;
    }
    default: return std::nullopt;
  }
  // World placement of the shape: node transform ∘ local frame. Scale is applied to the point.
  const Transform& t = n.transform;
  const Mat3d R = t.rotation();
  const Vec3d p_local = R.transpose() * (p - t.translate) / t.scale;  // in node-local units
  const Vec3d q = local_rot.transpose() * (p_local - local_pos);     // in the Bullet shape's frame

  btSphereShape point(0);
  btVoronoiSimplexSolver simplex;
  btGjkEpaPenetrationDepthSolver epa;
  btGjkPairDetector gjk(shape.get(), &point, &simplex, &epa);
  btDiscreteCollisionDetectorInterface::ClosestPointInput in;
  in.m_transformA.setIdentity();
  in.m_transformB.setIdentity();
  in.m_transformB.setOrigin(bt(q));
  btPointCollector out;
  gjk.getClosestPoints(in, out, nullptr);
  if (!out.m_hasResult) return std::nullopt;
  return t.scale * static_cast<double>(out.m_distance);
}

std::optional<SphereContact> sphere_contact(const SdfNode& n, const Vec3d& c, double r) {
  const Transform& t = n.transform;
  const double s = t.scale;
  std::unique_ptr<btCollisionShape> shape;
  btTransform local;  // the Bullet shape's frame in the node's (scaled) local frame
  local.setIdentity();
  switch (n.kind) {
    case SdfKind::Sphere: shape = std::make_unique<btSphereShape>(static_cast<btScalar>(s * n.radius)); break;
    case SdfKind::Box:
      shape = std::make_unique<btBoxShape>(bt(s * n.half_extents));
      shape->setMargin(0);
      break;
    case SdfKind::CappedCylinder:
      // Bullet's convex-convex path (GJK + EPA) for the cylinder; measured off by up to 2.1 mm in
      // depth (tests/oracles/bullet_contact_test.cpp), also as a 512-gon convex hull.
      shape = std::make_unique<btCylinderShape>(bt(s * Vec3d(n.radius, n.half_height, n.radius)));
      shape->setMargin(0);
      break;
    case SdfKind::Capsule: {
      const Vec3d ab = n.b - n.a;
      const double len = ab.norm();
      shape = std::make_unique<btCapsuleShape>(static_cast<btScalar>(s * n.radius), static_cast<btScalar>(s * len));
      local.setOrigin(bt(s * 0.5 * (n.a + n.b)));
      if (len > 0) {
        const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitY(), ab / len);
        local.setRotation(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()), static_cast<btScalar>(q.z()),
                                       static_cast<btScalar>(q.w())));
      }
      break;
    }
    case SdfKind::Plane:
      shape = std::make_unique<btStaticPlaneShape>(bt(n.normal), static_cast<btScalar>(s * n.offset));
      break;
    default: return std::nullopt;
  }
  const Eigen::Quaterniond q(t.rotation());
  btTransform placement;
  placement.setOrigin(bt(t.translate));
  placement.setRotation(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()), static_cast<btScalar>(q.z()),
                                     static_cast<btScalar>(q.w())));
  btCollisionObject a, b;
  a.setCollisionShape(shape.get());
  a.setWorldTransform(placement * local);
  btSphereShape ball(static_cast<btScalar>(r));
  b.setCollisionShape(&ball);
  btTransform tb;
  tb.setIdentity();
  tb.setOrigin(bt(c));
  b.setWorldTransform(tb);

  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btCollisionWorld world(&dispatcher, &broadphase, &config);
  world.addCollisionObject(&a);
  world.addCollisionObject(&b);
  struct Callback : btCollisionWorld::ContactResultCallback {
    const btCollisionObject* shape_object = nullptr;
    std::optional<SphereContact> best;
    btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* w0, int, int, const btCollisionObjectWrapper*,
                             int, int) override {
      // m_normalWorldOnB points from B to A; make it point out of the primitive.
      Vec3d nrm(cp.m_normalWorldOnB.x(), cp.m_normalWorldOnB.y(), cp.m_normalWorldOnB.z());
      if (w0->getCollisionObject() == shape_object) nrm = -nrm;
      const double d = cp.getDistance();
      if (!best || d < best->distance) best = SphereContact{d, nrm};
      return 0;
    }
  } cb;
  cb.shape_object = &a;
  world.contactPairTest(&a, &b, cb);
  world.removeCollisionObject(&b);
  world.removeCollisionObject(&a);
  return cb.best;
}

}  // namespace softmarch::bullet
