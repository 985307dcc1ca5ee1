#pragma once
// Bullet's discrete world with continuous collision detection by the time of impact of each
// body's own convex shape (hybrid/README.md, "Continuous collision detection").

#include <btBulletDynamicsCommon.h>

#include <cstdint>

namespace chimera::detail {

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

 protected:
  void createPredictiveContacts(btScalar timeStep) override;
  void integrateTransforms(btScalar timeStep) override;

 private:
  std::uint64_t clamped_ = 0;
};

// Half the smallest extent of the shape's bounding box in its own frame, m.
float innerRadius(const btCollisionShape& shape);

// Sets Bullet's CCD fields of `body`: `always` (BodyDef::ccd, fragments): swept when it moves
// more than `motion` m in a step; otherwise (`automatic`) when it moves more than its inner
// radius (a small fast body), and never when neither. The swept sphere radius is the inner
// radius.
void configureCcd(btRigidBody& body, bool always, bool automatic, float motion);

}  // namespace chimera::detail
