// Continuous collision detection by time of impact (ccd_world.h).
#include "ccd_world.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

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

// World plane (unit normal n, offset c: n.x = c) of a static plane object.
void worldPlane(const btCollisionObject& o, btVector3& n, btScalar& c) {
  const auto& shape = static_cast<const btStaticPlaneShape&>(*o.getCollisionShape());
  const btTransform& t = o.getWorldTransform();
  n = t.getBasis() * shape.getPlaneNormal();
  c = n.dot(t * (shape.getPlaneNormal() * shape.getPlaneConstant()));
}

// Depth below the plane (n, c) of the deepest point of `shape` at `t` (margins included), and
// that point; -infinity for shapes without a support function (meshes).
btScalar planeDepth(const btCollisionShape& shape, const btTransform& t, const btVector3& n,
                    btScalar c, btVector3& point) {
  if (shape.isConvex()) {
    const auto& convex = static_cast<const btConvexShape&>(shape);
    point = t * convex.localGetSupportingVertex(t.getBasis().transpose() * -n);
    return c - n.dot(point);
  }
  btScalar deepest = -BT_LARGE_FLOAT;
  if (shape.isCompound()) {
    const auto& compound = static_cast<const btCompoundShape&>(shape);
    for (int i = 0; i < compound.getNumChildShapes(); ++i) {
      btVector3 p;
      const btScalar d =
          planeDepth(*compound.getChildShape(i), t * compound.getChildTransform(i), n, c, p);
      if (d > deepest) {
        deepest = d;
        point = p;
      }
    }
  }
  return deepest;
}

// Where `shape` at `t`, moving with (v, w) about t's origin, touches the plane (n, c): the
// distinct support points in -n tilted by 0.05 rad towards eight directions that lie within 1
// mm of the deepest (a vertex, an edge, a face, the bottom of a sphere), of those the ones that
// approach the plane, and their centre (the centre of a face that lands flat, the corner that
// comes down while the body pivots on another). The deepest point when none approaches.
btVector3 touchingPoint(const btCollisionShape& shape, const btTransform& t, const btVector3& v,
                        const btVector3& w, const btVector3& n, btScalar c) {
  btVector3 deepest;
  const btScalar depth = planeDepth(shape, t, n, c, deepest);
  btVector3 u, s;
  btPlaneSpace1(n, u, s);
  btVector3 points[9];
  int count = 0;
  points[count++] = deepest;
  for (int k = 0; k < 8; ++k) {
    const btScalar a = btScalar(k) * SIMD_PI * btScalar(0.25);
    const btVector3 dir = (n - btScalar(0.05) * (btCos(a) * u + btSin(a) * s)).normalized();
    btVector3 p;
    planeDepth(shape, t, dir, c, p);  // only the point is used
    if (c - n.dot(p) < depth - btScalar(0.001)) continue;
    bool seen = false;
    for (int i = 0; i < count; ++i) seen = seen || points[i].distance2(p) < btScalar(1e-8);
    if (!seen) points[count++] = p;
  }
  btVector3 sum(0, 0, 0);
  int approaching = 0;
  for (int i = 0; i < count; ++i)
    if (n.dot(v + w.cross(points[i] - t.getOrigin())) < btScalar(0)) {
      sum += points[i];
      ++approaching;
    }
  return approaching > 0 ? sum / btScalar(approaching) : deepest;
}

// A dynamic body whose impacts with the static plane `plane` bounce (Bullet's product of the
// restitutions is positive): they are resolved at their time of impact within the step, so the
// rebound does not depend on where in the step the body arrives (Bullet's discrete contact
// asks for e v - d / dt at a gap d, or meets the body only after it sank into the plane).
bool bouncesOn(const btRigidBody& body, const btCollisionObject& plane) {
  return btManifoldResult::calculateCombinedRestitution(&body, &plane) > btScalar(0);
}

// The restitution that makes Bullet's solver give a contact found at a gap d > 0, approached
// at v (this step's gravity included), the rebound of an impact at its time of impact: the point
// reaches the plane at d / v, leaves it at e v and ends the step e (v dt - d) out. Bullet asks
// for e' v0 - d / dt (v0 = v - g dt, the velocity without this step's gravity) and ends the step
// d + u dt out; e' is chosen so that both end states have the same apex under Bullet's
// semi-implicit Euler flight, Q = u^2 / 2 + g (gap) - g u dt / 2 (g: gravity into the plane),
// which that integrator conserves exactly. A point that will not reach the plane within the step
// (d >= v dt) gets 0: Bullet's speculative contact then only keeps it from passing the plane,
// instead of slowing it before it arrives (e v0 - d / dt > -v).
btScalar speculativeRestitution(btScalar e, btScalar v, btScalar d, btScalar g, btScalar dt) {
  const btScalar v0 = v - g * dt;
  if (d >= v * dt || v0 <= btScalar(0)) return btScalar(0);
  const btScalar q =
      btScalar(0.5) * e * e * v * v + g * e * (v * dt - d) - btScalar(0.5) * g * e * v * dt;
  const btScalar half = btScalar(0.5) * g * dt;
  const btScalar disc = half * half - btScalar(2) * (g * d - q);
  if (disc <= btScalar(0)) return btScalar(0);
  const btScalar u = -half + btSqrt(disc);
  return std::max(btScalar(0), (u + d / dt) / v0);
}

}  // namespace

bool CcdDynamicsWorld::bouncing(const btRigidBody& body, const btCollisionObject& plane) const {
  return bounceAtImpact_ && bouncesOn(body, plane);
}

void CcdDynamicsWorld::recordImpact(const btRigidBody& body, const btTransform& pose,
                                    const btCollisionObject& plane, const btVector3& point,
                                    const btVector3& n, btScalar depth, btScalar normalImpulse,
                                    const btVector3& frictionImpulse) {
  btDispatcher& dispatcher = *getDispatcher();
  for (int m = 0; m < dispatcher.getNumManifolds(); ++m) {
    btPersistentManifold& manifold = *dispatcher.getManifoldByIndexInternal(m);
    const bool bodyFirst = manifold.getBody0() == &body && manifold.getBody1() == &plane;
    if (!bodyFirst && !(manifold.getBody1() == &body && manifold.getBody0() == &plane)) continue;
    const btCollisionObject& a = bodyFirst ? static_cast<const btCollisionObject&>(body) : plane;
    const btCollisionObject& b = bodyFirst ? plane : static_cast<const btCollisionObject&>(body);
    const btVector3 onPlane = point + n * depth;
    const btVector3 onA = bodyFirst ? point : onPlane, onB = bodyFirst ? onPlane : point;
    // normalWorldOnB points from body 1 to body 0.
    const btVector3 normalOnB = bodyFirst ? n : -n;
    // Local points in each object's frame at the impact (the body's pose there, `pose`): the
    // body's own frame moves with it, so the next step's refresh measures the point where it
    // is then.
    const btTransform& poseA = bodyFirst ? pose : plane.getWorldTransform();
    const btTransform& poseB = bodyFirst ? plane.getWorldTransform() : pose;
    btManifoldPoint cp(poseA.invXform(onA), poseB.invXform(onB), normalOnB, -depth);
    cp.m_positionWorldOnA = onA;
    cp.m_positionWorldOnB = onB;
    cp.m_combinedFriction = btManifoldResult::calculateCombinedFriction(&a, &b);
    cp.m_combinedRestitution = btManifoldResult::calculateCombinedRestitution(&a, &b);
    cp.m_appliedImpulse = normalImpulse;
    const btScalar f = frictionImpulse.length();
    if (f > btScalar(0)) {
      // The impulse on body 0 along the first friction direction.
      cp.m_lateralFrictionDir1 = (bodyFirst ? frictionImpulse : -frictionImpulse) / f;
      cp.m_appliedImpulseLateral1 = f;
    }
    manifold.addManifoldPoint(cp);
    return;
  }
}

void CcdDynamicsWorld::addRigidBody(btRigidBody* body) {
  btDiscreteDynamicsWorld::addRigidBody(body);
  if (body->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE) planes_.push_back(body);
}

void CcdDynamicsWorld::addRigidBody(btRigidBody* body, int group, int mask) {
  btDiscreteDynamicsWorld::addRigidBody(body, group, mask);
  if (body->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE) planes_.push_back(body);
}

void CcdDynamicsWorld::removeRigidBody(btRigidBody* body) {
  planes_.remove(body);
  btDiscreteDynamicsWorld::removeRigidBody(body);
}

void CcdDynamicsWorld::predictUnconstraintMotion(btScalar timeStep) {
  // Depths before the solver moves anything (its position correction can push a corner down).
  const int planes = planes_.size();
  startDepth_.resize(m_nonStaticRigidBodies.size() * planes);
  for (int b = 0; b < m_nonStaticRigidBodies.size(); ++b) {
    const btRigidBody& body = *m_nonStaticRigidBodies[b];
    for (int i = 0; i < planes; ++i) {
      btScalar& d = startDepth_[b * planes + i];
      d = -BT_LARGE_FLOAT;  // no limit: not swept always, or a plane it does not touch
      const btCollisionObject* plane = planes_[i];
      if ((body.getUserIndex3() != kAlwaysSwept && !bouncing(body, *plane)) ||
          !body.hasContactResponse() || !plane->hasContactResponse() ||
          !getDispatcher()->needsCollision(&body, plane))
        continue;
      btVector3 n, p;
      btScalar c;
      worldPlane(*plane, n, c);
      d = planeDepth(*body.getCollisionShape(), body.getWorldTransform(), n, c, p);
    }
  }
  btDiscreteDynamicsWorld::predictUnconstraintMotion(timeStep);
}

btTransform CcdDynamicsWorld::moveAgainstPlanes(btRigidBody& body, int index,
                                                const btTransform& from, btScalar duration,
                                                bool impacts) {
  // A point may reach 2 mm into a plane (the sweep's allowance), or 1 mm deeper than it was
  // before the step: a point that only curves down from rest (a pivot) is not an impact, the
  // one that comes down is met with its approach speed.
  const btScalar tolerance =
      std::min(btScalar(0.002), btScalar(0.4) * body.getCcdMotionThreshold());
  const btCollisionShape& shape = *body.getCollisionShape();
  allowed_.resize(planes_.size());
  for (int i = 0; i < planes_.size(); ++i) {
    const btScalar d = startDepth_[index * planes_.size() + i];
    allowed_[i] = d == -BT_LARGE_FLOAT ? BT_LARGE_FLOAT : std::max(d + btScalar(0.001), tolerance);
  }
  btTransform cur = from, end;
  btScalar left = duration;
  btTransformUtil::integrateTransform(cur, body.getLinearVelocity(), body.getAngularVelocity(),
                                      left, end);
  for (int impact = 0; impacts && impact < 8; ++impact) {
    btVector3 v = body.getLinearVelocity(), w = body.getAngularVelocity();
    btTransformUtil::integrateTransform(cur, v, w, left, end);
    // The earliest time a point goes deeper than allowed: the first of 8 samples past it, then
    // 12 halvings (to 1/32768 of the step).
    btScalar first = left, past = left;
    int hit = -1;
    for (int i = 0; i < planes_.size(); ++i) {
      btVector3 n, p;
      btScalar c;
      worldPlane(*planes_[i], n, c);
      if (allowed_[i] == BT_LARGE_FLOAT || planeDepth(shape, end, n, c, p) <= allowed_[i]) continue;
      btScalar lo = 0, hi = left;
      btTransform at;
      for (int k = 1; k <= 8; ++k) {
        const btScalar tk = left * btScalar(k) / btScalar(8);
        btTransformUtil::integrateTransform(cur, v, w, tk, at);
        if (planeDepth(shape, at, n, c, p) > allowed_[i]) {
          hi = tk;
          break;
        }
        lo = tk;
      }
      for (int k = 0; k < 12; ++k) {
        const btScalar mid = btScalar(0.5) * (lo + hi);
        btTransformUtil::integrateTransform(cur, v, w, mid, at);
        (planeDepth(shape, at, n, c, p) > allowed_[i] ? hi : lo) = mid;
      }
      if (lo < first) {
        first = lo;
        past = hi;
        hit = i;
      }
    }
    if (hit < 0) break;
    const btCollisionObject& plane = *planes_[hit];
    btTransform at;
    btTransformUtil::integrateTransform(cur, v, w, first, at);
    // Where it touches: the feature just past the crossing (at the crossing the deepest point can
    // be the one the body pivots on), taken back to the body's pose at the crossing.
    btVector3 n;
    btScalar c;
    worldPlane(plane, n, c);
    btTransform after;
    btTransformUtil::integrateTransform(at, v, w, past - first, after);
    const btVector3 touch = touchingPoint(shape, after, v, w, n, c);
    const btVector3 r =
        at.getBasis() * (after.getBasis().transpose() * (touch - after.getOrigin()));
    const btScalar vn = n.dot(v + w.cross(r));
    if (vn >= btScalar(0)) break;  // deeper without approaching (rolling): nothing to resolve
    cur = at;
    left -= first;
    // The impulse that leaves the point with -e of its approach speed (no restitution below
    // Bullet's restitution threshold), then Coulomb friction on what is left of its sliding (at
    // most mu times the normal impulse): each part takes energy out, none adds any.
    const btMatrix3x3 invI =
        cur.getBasis().scaled(body.getInvInertiaDiagLocal()) * cur.getBasis().transpose();
    const btScalar invMass = body.getInvMass();
    const btScalar e = -vn > getSolverInfo().m_restitutionVelocityThreshold
                           ? btManifoldResult::calculateCombinedRestitution(&body, &plane)
                           : btScalar(0);
    const btScalar jn = -(btScalar(1) + e) * vn / (invMass + n.dot((invI * r.cross(n)).cross(r)));
    v += n * (jn * invMass);
    w += invI * r.cross(n * jn);
    const btVector3 vp = v + w.cross(r);
    const btVector3 slide = vp - n * n.dot(vp);
    const btScalar speed = slide.length();
    btVector3 friction(0, 0, 0);
    if (speed > btScalar(1e-6)) {
      const btVector3 t = slide / speed;
      const btScalar mu = btManifoldResult::calculateCombinedFriction(&body, &plane);
      const btScalar kt = invMass + t.dot((invI * r.cross(t)).cross(r));
      const btScalar jt = std::min(speed / kt, mu * jn);
      v -= t * (jt * invMass);
      w -= invI * r.cross(t * jt);
      friction = -t * jt;
    }
    const btVector3 point = cur.getOrigin() + r;
    recordImpact(body, cur, plane, point, n, c - n.dot(point), jn, friction);
    body.setLinearVelocity(v);
    body.setAngularVelocity(w);
    ++planeImpacts_;
  }
  // A body swept always (BodyDef::ccd, fragments) that is still deeper than 2 mm (the solver's
  // position correction, a rolling point, the eighth impact) is moved out along the plane's
  // normal to 2 mm, without velocity, as Bullet's split impulse does over several steps.
  for (int i = 0; body.getUserIndex3() == kAlwaysSwept && i < planes_.size(); ++i) {
    if (allowed_[i] == BT_LARGE_FLOAT) continue;
    btVector3 n, p;
    btScalar c;
    worldPlane(*planes_[i], n, c);
    const btScalar depth = planeDepth(shape, end, n, c, p);
    if (depth > tolerance) end.getOrigin() += n * (depth - tolerance);
  }
  return end;
}

void CcdDynamicsWorld::createPredictiveContacts(btScalar) {
  // Times of impact replace Bullet's predictive contacts (restitution 0): only the release.
  releasePredictiveContacts();
}

void CcdDynamicsWorld::solveConstraints(btContactSolverInfo& solverInfo) {
  btDispatcher& dispatcher = *getDispatcher();
  const btScalar dt = solverInfo.m_timeStep;
  // Only a manifold between a plane (one of planes_, the static planes added as rigid bodies,
  // which the sweep and the depth records use too) and a body bouncing on it is changed: none
  // when impacts do not bounce, or when no plane has a positive restitution (the combined one is
  // the product, so no body bounces on such a plane; the default materials have 0). Otherwise
  // the planes are recognised by their address in planes_ (one or two), not by reading each
  // manifold's two bodies and their shapes: in a pile most manifolds are between two boxes, and
  // those reads were a cache miss per body (3.7 % of the samples of an all-rigid 10,000-box run;
  // tests/bench/README.md, "Scale"). The manifolds are read 8 ahead (as world_impl.h's
  // kPrefetchAhead), at the end of the object, where its two body pointers are.
  const int planes = planes_.size();
  bool bouncyPlane = false;
  for (int p = 0; p < planes; ++p) bouncyPlane = bouncyPlane || planes_[p]->getRestitution() > 0;
  auto isPlane = [this, planes](const btCollisionObject* o) {
    for (int p = 0; p < planes; ++p)
      if (planes_[p] == o) return true;
    return false;
  };
  const int manifolds = getDispatchInfo().m_useContinuous && bouncyPlane && bounceAtImpact_
                            ? dispatcher.getNumManifolds()
                            : 0;
  constexpr int kAhead = 8;
  for (int m = 0; m < manifolds; ++m) {
    if (m + kAhead < manifolds) {
      const char* p =
          reinterpret_cast<const char*>(dispatcher.getManifoldByIndexInternal(m + kAhead));
      __builtin_prefetch(p + sizeof(btPersistentManifold) - 64);
      __builtin_prefetch(p + sizeof(btPersistentManifold) - 1);
    }
    btPersistentManifold& manifold = *dispatcher.getManifoldByIndexInternal(m);
    const btCollisionObject* a = manifold.getBody0();
    const btCollisionObject* b = manifold.getBody1();
    const bool planeA = isPlane(a);
    const bool planeB = isPlane(b);
    if (planeA == planeB) continue;
    const btRigidBody* body = btRigidBody::upcast(planeA ? b : a);
    if (!body || body->isStaticOrKinematicObject() || !bouncing(*body, planeA ? *a : *b)) continue;
    // The velocity the solver starts from: this step's forces (gravity) included.
    const btVector3 gravity = body->getTotalForce() * body->getInvMass();
    const btVector3 v = body->getLinearVelocity() + gravity * dt;
    const btVector3& w = body->getAngularVelocity();
    const btScalar e = btManifoldResult::calculateCombinedRestitution(a, b);
    const btScalar threshold = solverInfo.m_restitutionVelocityThreshold;
    for (int j = manifold.getNumContacts() - 1; j >= 0; --j) {
      btManifoldPoint& cp = manifold.getContactPoint(j);
      // The plane's normal out of the plane (normalWorldOnB points from body 1 to body 0).
      const btVector3 n = planeA ? -cp.m_normalWorldOnB : cp.m_normalWorldOnB;
      const btVector3 point = planeA ? cp.getPositionWorldOnB() : cp.getPositionWorldOnA();
      const btScalar vn = n.dot(v + w.cross(point - body->getCenterOfMassPosition()));
      const btScalar d = cp.getDistance();
      cp.m_combinedRestitution = e;
      if (d > btScalar(0) && -vn > threshold) {
        cp.m_combinedRestitution = speculativeRestitution(e, -vn, d, -gravity.dot(n), dt);
      } else if (vn > threshold) {
        // Leaving the plane (the rebound of an impact recorded last step): no warm start.
        cp.m_appliedImpulse = 0;
        cp.m_appliedImpulseLateral1 = 0;
        cp.m_appliedImpulseLateral2 = 0;
      }
    }
  }
  btDiscreteDynamicsWorld::solveConstraints(solverInfo);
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
      // A plane it bounces on is met below, at the time of impact.
      const bool bounce =
          hit.hasHit() &&
          hit.m_hitCollisionObject->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE &&
          bouncing(*body, *hit.m_hitCollisionObject);
      if (hit.hasHit() && hit.m_closestHitFraction < btScalar(1) && !bounce) {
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
    // A body swept always, against static planes: the sweep ignores the contacts it starts in,
    // so a body already touching that swings a corner or a face down within the step (landing
    // on a corner, toppling, tumbling while it slides) is stopped at that impact here and the
    // impact resolved; gated like the sweep, on the motion of its fastest point (a tumbling
    // body's corners move more than its centre). A motion the sweep stopped ends at its time of
    // impact already: only what the solver pushed in is moved out.
    bool bouncing = false;
    for (int p = 0; p < planes_.size() && !bouncing; ++p)
      bouncing = this->bouncing(*body, *planes_[p]);
    if (getDispatchInfo().m_useContinuous && (body->getUserIndex3() == kAlwaysSwept || bouncing) &&
        planes_.size() > 0) {
      btVector3 centre;
      btScalar reach;
      body->getCollisionShape()->getBoundingSphere(centre, reach);
      const btScalar pointMotion =
          (body->getLinearVelocity().length() +
           body->getAngularVelocity().length() * (reach + centre.length())) *
          timeStep;
      const bool impacts = body->getHitFraction() == btScalar(1) &&
                           (bouncing || threshold2 < pointMotion * pointMotion);
      predicted = moveAgainstPlanes(*body, i, body->getWorldTransform(),
                                    timeStep * body->getHitFraction(), impacts);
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
  body.setUserIndex3(always ? kAlwaysSwept : 0);
}

}  // namespace chimera::detail
