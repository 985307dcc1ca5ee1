#pragma once
/// Joints between bodies of a HybridWorld (or a body and the world) that hold in both
/// representations and across switches (hybrid/README.md, "Joints").

#include <chimera/hybrid/body.h>

#include <cstdint>

namespace chimera {

/// Identity of a joint (HybridWorld::addJoint; stale once removed, also when a body it joins is
/// destroyed or fractured).
using JointId = Handle<struct JointTag>;

/// What a joint holds.
enum class JointKind : std::uint8_t {
  Fixed,  ///< The two bodies move as one (btFixedConstraint).
  Ball,   ///< Ball and socket: the anchors coincide (btPoint2PointConstraint).
  Hinge   ///< The anchors coincide and the bodies turn only about the axis (btHingeConstraint).
};

/// A joint between body A and body B, or body A and the world (bodyB unset).
struct JointDef {
  JointKind kind = JointKind::Ball;
  BodyId bodyA;  ///< Required.
  BodyId bodyB;  ///< Unset: the world.
  /// The joint point in A's body frame (centre of mass, BodyDef orientation), m.
  Vec3 anchorA = Vec3::Zero();
  /// The joint point in B's body frame, or in world coordinates when B is the world, m. The
  /// two anchors should coincide when the joint is made (else the joint pulls them together).
  Vec3 anchorB = Vec3::Zero();
  /// Hinge: the axis in A's body frame (any length > 1e-6; normalised).
  Vec3 axis = Vec3::UnitZ();
  /// Hinge: limits on the hinge angle (rad, 0 when the joint is made; Bullet's sign:
  /// JointState::hingeAngle), lower <= upper, both in [-pi, pi].
  bool limited = false;
  float lower = 0.0f, upper = 0.0f;
};

/// Where a joint stands (HybridWorld::jointState), from the bodies' poses in whichever
/// representation they are.
struct JointState {
  Vec3 anchorA = Vec3::Zero();  ///< A's anchor in world coordinates, m.
  Vec3 anchorB = Vec3::Zero();  ///< B's anchor (or the world anchor), m.
  /// Hinge: the axis as A carries it and as B carries it, world frame (equal when it holds).
  Vec3 axisA = Vec3::Zero(), axisB = Vec3::Zero();
  /// Hinge: atan2(y_B . x_A, y_B . y_A) of the two joint frames, Bullet's
  /// btHingeConstraint::getHingeAngle, rad (0 when the joint was made).
  float hingeAngle = 0.0f;
  /// Fixed: the angle of the relative rotation of the joint frames, rad (0 when it holds).
  float angleError = 0.0f;
  /// True while the joint is a Bullet constraint (both bodies rigid, or body A rigid and the
  /// world); false while it is a particle-world joint (either body in Particles).
  bool bullet = false;
};

}  // namespace chimera
