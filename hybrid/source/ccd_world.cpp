// Continuous collision detection by time of impact (ccd_world.h).
#include "ccd_world.h"

#include <algorithm>

namespace chimera::detail {
namespace {

// Closest hit of a sweep of `me` against static geometry, ignoring itself, objects without contact
// response, pairs the dispatcher would not collide, and contacts the motion leaves or slides along
// (the motion's component into the surface below `allowed`).
struct SweepCallback final : btCollisionWorld::ClosestConvexResultCallback {
  SweepCallback(btCollisionObject* self, const btVector3& from, const btVector3& to,
                btDispatcher* d, btScalar allowedPenetration)
      : ClosestConvexResultCallback(from, to),
        me(self),
        dispatcher(d),
        allowed(allowedPenetration) {}
  btCollisionObject* me;
  btDispatcher* dispatcher;
  btScalar allowed;

  btScalar addSingleResult(btCollisionWorld::LocalConvexResult& r, bool normalInWorld) override {
    if (r.m_hitCollisionObject == me || !r.m_hitCollisionObject->hasContactResponse())
      return btScalar(1);
    const btVector3 n =
        normalInWorld ? r.m_hitNormalLocal
                      : r.m_hitCollisionObject->getWorldTransform().getBasis() * r.m_hitNormalLocal;
    if (n.dot(m_convexToWorld - m_convexFromWorld) >= -allowed) return btScalar(1);
    // Deeper than allowed at the start: the narrow phase has that contact already, and
    // stopping there would hold the body still every step (a box resting on a corner froze).
    if (r.m_hitFraction <= btScalar(1e-3)) return btScalar(1);
    return ClosestConvexResultCallback::addSingleResult(r, normalInWorld);
  }
  bool needsCollision(btBroadphaseProxy* proxy) const override {
    if (!ClosestConvexResultCallback::needsCollision(proxy)) return false;
    const auto* other = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    // Static geometry only: contacts between moving bodies stay Bullet's own.
    if (other == me || !other->isStaticOrKinematicObject()) return false;
    return dispatcher->needsCollision(me, other);
  }
};

}  // namespace

void CcdDynamicsWorld::createPredictiveContacts(btScalar) {
  // Times of impact replace Bullet's predictive contacts (restitution 0): only the release.
  releasePredictiveContacts();
}

void CcdDynamicsWorld::integrateTransforms(btScalar timeStep) {
  btTransform predicted;
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    btRigidBody* body = m_nonStaticRigidBodies[i];
    body->setHitFraction(1.0f);
    if (!body->isActive() || body->isStaticOrKinematicObject()) continue;
    body->predictIntegratedTransform(timeStep, predicted);
    const btScalar threshold2 = body->getCcdSquareMotionThreshold();
    const btVector3 motion = predicted.getOrigin() - body->getWorldTransform().getOrigin();
    if (getDispatchInfo().m_useContinuous && threshold2 != btScalar(0) &&
        threshold2 < motion.length2()) {
      // With the step's rotation (Bullet's conservative advancement bounds it), so a corner
      // swinging down is caught as well as a falling centre.
      const btTransform& to = predicted;
      // The sweep stops where the shape is `allowed` deep: a body resting or sliding on a
      // surface moves on, a corner swinging into it stops 2 mm deep (or 0.4 x the threshold).
      const btScalar allowed = std::min(btScalar(0.002), btScalar(0.4) * btSqrt(threshold2));
      SweepCallback hit(body, body->getWorldTransform().getOrigin(), to.getOrigin(),
                        getDispatcher(), btScalar(0.1) * btSqrt(threshold2));
      hit.m_collisionFilterGroup = body->getBroadphaseProxy()->m_collisionFilterGroup;
      hit.m_collisionFilterMask = body->getBroadphaseProxy()->m_collisionFilterMask;
      btCollisionShape* shape = body->getCollisionShape();
      if (shape->isConvex()) {
        convexSweepTest(static_cast<btConvexShape*>(shape), body->getWorldTransform(), to, hit,
                        allowed);
      } else {
        btSphereShape sphere(body->getCcdSweptSphereRadius());
        convexSweepTest(&sphere, body->getWorldTransform(), to, hit, allowed);
      }
      if (hit.hasHit() && hit.m_closestHitFraction < btScalar(1)) {
        const btScalar f = hit.m_closestHitFraction;
        body->setHitFraction(f);
        body->predictIntegratedTransform(timeStep * f, predicted);
        // The body stops at the impact time f dt: its velocity is the one it has there, not
        // the one gravity gives it at the end of the step (which would add m v g dt (1 - f) to
        // its energy at every clamp).
        body->setLinearVelocity(body->getLinearVelocity() -
                                body->getGravity() * (timeStep * (btScalar(1) - f)));
        ++clamped_;
      }
    }
    body->proceedToTransform(predicted);
  }
}

float innerRadius(const btCollisionShape& shape) {
  btVector3 lo, hi;
  btTransform identity;
  identity.setIdentity();
  shape.getAabb(identity, lo, hi);
  const btVector3 e = hi - lo;
  return 0.5f * float(std::min({e.x(), e.y(), e.z()}));
}

void configureCcd(btRigidBody& body, bool always, bool automatic, float motion) {
  const float r = innerRadius(*body.getCollisionShape());
  body.setCcdSweptSphereRadius(r);
  body.setCcdMotionThreshold(always ? std::min(motion, r) : automatic ? r : 0.0f);
}

}  // namespace chimera::detail
