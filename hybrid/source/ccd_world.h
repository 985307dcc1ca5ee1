#pragma once
// Bullet's discrete world with continuous collision detection by the time of impact of each
// body's own convex shape (hybrid/README.md, "Continuous collision detection").

#include <btBulletDynamicsCommon.h>

#include <cstdint>

namespace chimera::detail {

// btCollisionObject::getUserIndex3 of a body swept whenever it moves more than its threshold
// (BodyDef::ccd, fragments), not only when it is small and fast.
inline constexpr int kAlwaysSwept = 1;

// A btDiscreteDynamicsWorld whose CCD bodies (Bullet's ccd motion threshold set, moving more
// than it in a step) are swept with their own convex shape (a sphere of their ccd swept sphere
// radius when the shape is not convex) over the step's translation and rotation against static
// geometry (contacts between moving bodies stay Bullet's own), and stop at the first time of
// impact with the velocity they have there: the next step's narrow phase finds the contact and
// the solver resolves it with the body's restitution (Bullet's predictive contacts, which would
// take restitution 0, are not made). Bodies without a ccd threshold integrate exactly as in
// btDiscreteDynamicsWorld.
class CcdDynamicsWorld final : public btDiscreteDynamicsWorld {
 public:
  using btDiscreteDynamicsWorld::btDiscreteDynamicsWorld;
  // Motions stopped at a time of impact since construction.
  std::uint64_t clampedMotions() const { return clamped_; }
  // Impacts with static planes resolved within a step since construction.
  std::uint64_t planeImpacts() const { return planeImpacts_; }
  // Whether bodies that bounce on a static plane (combined restitution > 0) have their impacts
  // with it met at the time of impact (HybridSettings::autoCcd); off, only bodies swept always.
  void setBounceAtImpact(bool on) { bounceAtImpact_ = on; }

  // Static planes are kept in a list of their own for the tumbling check.
  void addRigidBody(btRigidBody* body) override;
  void addRigidBody(btRigidBody* body, int group, int mask) override;
  void removeRigidBody(btRigidBody* body) override;

 protected:
  void createPredictiveContacts(btScalar timeStep) override;
  // Leaves the impacts of bodies that bounce on a static plane to integrateTransforms: drops
  // the plane contacts they approach faster than the restitution threshold while still apart.
  void solveConstraints(btContactSolverInfo& solverInfo) override;
  void integrateTransforms(btScalar timeStep) override;

 private:
  // Records each swept or bouncing body's depth in each plane before the solver moves it.
  void predictUnconstraintMotion(btScalar timeStep) override;
  // Moves `body` (m_nonStaticRigidBodies[index]) from `from` over `duration` s with its
  // velocities. With `impacts`, it stops at each time a point of it would go deeper into a
  // static plane than it was before the step (plus 1 mm) or than 2 mm, and applies the impact
  // impulse there (restitution and Coulomb friction, Bullet's combination rules), leaving the
  // velocities after the impacts on the body. A body swept always that is still deeper than 2
  // mm at the end (the solver's position correction, a rolling point) is moved out to 2 mm.
  // Bodies that bounce on a plane (combined restitution > 0) have their impacts with it
  // resolved here too, at their time of impact, and are not moved out.
  btTransform moveAgainstPlanes(btRigidBody& body, int index, const btTransform& from,
                                btScalar duration, bool impacts);

  btAlignedObjectArray<btCollisionObject*> planes_;
  btAlignedObjectArray<btScalar> startDepth_;  // per body and plane, before the solver
  btAlignedObjectArray<btScalar> allowed_;     // per plane, scratch of moveAgainstPlanes
  // Records an impact resolved within the step as a point of the body's manifold with the
  // plane, with its impulses, so contact events and impact policies see it; `pose` is the
  // body's at the impact.
  void recordImpact(const btRigidBody& body, const btTransform& pose,
                    const btCollisionObject& plane, const btVector3& point, const btVector3& n,
                    btScalar depth, btScalar normalImpulse, const btVector3& frictionImpulse);
  bool bouncing(const btRigidBody& body, const btCollisionObject& plane) const;

  bool bounceAtImpact_ = true;
  std::uint64_t clamped_ = 0;
  std::uint64_t planeImpacts_ = 0;
};

// Half the smallest extent of the shape's bounding box in its own frame, m.
float innerRadius(const btCollisionShape& shape);

// Sets Bullet's CCD fields of `body`: `always` (BodyDef::ccd, fragments): swept when it moves
// more than `motion` m in a step; otherwise (`automatic`) when it moves more than its inner
// radius (a small fast body), and never when neither. The swept sphere radius is the inner
// radius.
void configureCcd(btRigidBody& body, bool always, bool automatic, float motion);

}  // namespace chimera::detail
