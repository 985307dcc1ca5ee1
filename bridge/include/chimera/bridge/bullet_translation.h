#pragma once
/// Translation between Bullet (btRigidBody, btCollisionShape) and the bridge's neutral types.
/// This header only forward-declares Bullet classes; bullet_translation.cpp is the one file of
/// the bridge that includes Bullet.

#include <chimera/bridge/rigid_state.h>
#include <chimera/bridge/shape_desc.h>

#include <memory>

class btCollisionShape;
class btRigidBody;

namespace chimera::bridge {

/// Owns a Bullet collision shape built from a ShapeDesc, with everything it references
/// (compound children, mesh arrays). Move-only. Warning: the shape must outlive every
/// btRigidBody or btCollisionObject that uses it.
class BulletShape {
 public:
  BulletShape();
  ~BulletShape();
  BulletShape(BulletShape&&) noexcept;
  BulletShape& operator=(BulletShape&&) noexcept;
  BulletShape(const BulletShape&) = delete;
  BulletShape& operator=(const BulletShape&) = delete;

  /// The shape, or null for a default-constructed BulletShape.
  btCollisionShape* get() const;

 private:
  friend BulletShape makeBulletShape(const ShapeDesc& s);
  struct Storage;
  std::unique_ptr<Storage> storage_;
};

/// Builds the Bullet shape of `s`: btBoxShape, btSphereShape, btCapsuleShape(X/Z),
/// btCylinderShape(X/Z), btConeShape(X/Z), btConvexHullShape, btCompoundShape, and
/// btGImpactMeshShape for a triangle mesh (the Bullet mesh shape that can move). Margins are
/// set from s.margin (Bullet keeps box and cylinder outer sizes when the margin changes).
/// Throws chimera::Error when validate(s) fails.
BulletShape makeBulletShape(const ShapeDesc& s);

/// Reads a Bullet shape back into a ShapeDesc (the same list, plus btBvhTriangleMeshShape as a
/// triangle mesh). Throws chimera::Error on other shape types or a non-unit local scaling.
ShapeDesc shapeFromBullet(const btCollisionShape& shape);

/// The principal inertia Bullet's calculateLocalInertia gives the shape of `s` for `mass`:
/// exact for box, sphere, cylinder; Bullet's bounding-box approximation for capsule, cone,
/// convex hull and compound (margins included as Bullet includes them); GImpact's
/// approximation for a triangle mesh. kg m^2.
Vec3 bulletLocalInertia(const ShapeDesc& s, float mass);

/// The body's state: mass 1/invMass, inertia getLocalInertia() (what the body really has),
/// centre-of-mass transform, linear and angular velocity. Throws chimera::Error for a static or
/// kinematic body (zero inverse mass) or a non-finite state.
RigidState rigidStateFromBullet(const btRigidBody& body);

/// Writes `s` into `body`: mass and inertia (setMassProps + updateInertiaTensor), centre-of-mass
/// and interpolation transforms, velocities; activates the body. Throws chimera::Error (body
/// unchanged) when validate(s) fails.
void applyRigidState(const RigidState& s, btRigidBody& body);

}  // namespace chimera::bridge
