// Distances and contacts through Bullet's narrowphase, double-precision build (contact.h).
#include "oracles/bullet/contact.h"

#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <btBulletCollisionCommon.h>

#include "oracles/bullet/shapes.h"

#ifndef BT_USE_DOUBLE_PRECISION
#error "contact.cpp is the double-precision oracle: build it with bullet-float64's flags"
#endif

namespace softmarch::bullet {

std::string version() { return version_string(); }

std::optional<double> signed_distance(const SdfNode& n, const Vec3d& p) {
  if (n.kind == SdfKind::Plane) return std::nullopt;  // not convex to Bullet
  std::optional<PlacedShape> s = primitive_shape(n, PlaneAs::StaticPlane);
  if (!s) return std::nullopt;
  // The point as a sphere of radius 0 (margin 0), in the shape's frame.
  btSphereShape point(0);
  btVoronoiSimplexSolver simplex;
  btGjkEpaPenetrationDepthSolver epa;
  btGjkPairDetector gjk(static_cast<btConvexShape*>(s->shape.get()), &point, &simplex, &epa);
  btDiscreteCollisionDetectorInterface::ClosestPointInput in;
  in.m_transformA = s->placement;
  in.m_transformB.setIdentity();
  in.m_transformB.setOrigin(bt(p));
  btPointCollector out;
  gjk.getClosestPoints(in, out, nullptr);
  if (!out.m_hasResult) return std::nullopt;
  return static_cast<double>(out.m_distance);
}

std::optional<SphereContact> sphere_contact(const SdfNode& n, const Vec3d& c, double r) {
  std::optional<PlacedShape> s = primitive_shape(n, PlaneAs::StaticPlane);
  if (!s) return std::nullopt;
  btCollisionObject a, b;
  a.setCollisionShape(s->shape.get());
  a.setWorldTransform(s->placement);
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
  if (cb.best && s->shape->isConvex()) {
    // The support point of the primitive along the normal, by Bullet's own support mapping (in
    // the shape's frame: the direction rotated in, the point placed out).
    const btVector3 axis = bt(cb.best->normal.normalized());
    const btVector3 local_dir = s->placement.getBasis().transpose() * axis;
    const btVector3 support = s->placement(static_cast<const btConvexShape*>(s->shape.get())->localGetSupportingVertex(local_dir));
    cb.best->separation_along_normal = static_cast<double>(axis.dot(bt(c)) - static_cast<btScalar>(r) - axis.dot(support));
  } else if (cb.best) {
    // The plane (concave to Bullet): its support is the plane itself, so the bracket is exact.
    cb.best->separation_along_normal = cb.best->distance;
  }
  return cb.best;
}

}  // namespace softmarch::bullet
