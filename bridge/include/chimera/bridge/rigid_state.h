#pragma once
/// The neutral rigid-body state the bridge converts from and to: no Bullet types, single
/// precision like Debian's Bullet, with double-precision helpers for momentum and energy.

#include <chimera/pbd/error.h>
#include <chimera/pbd/types.h>

namespace chimera::bridge {

using pbd::Mat3;
using pbd::Pose;
using pbd::Quat;
using pbd::Vec3;
/// Double-precision vector used for momentum and energy bookkeeping.
using Vec3d = Eigen::Vector3d;

/// Mass and principal inertia of a body, in its body frame (origin at the centre of mass, axes
/// along the principal axes: Bullet's convention, where the inertia is a diagonal).
struct MassProperties {
  float mass = 1.0f;                        ///< kg, finite and > 0.
  Vec3 inertia = Vec3::Constant(1.0f / 6);  ///< kg m^2, principal moments (Ix, Iy, Iz), each > 0,
                                            ///< satisfying the triangle inequality Ix <= Iy + Iz.
};

/// A rigid body's dynamic state. `position` is the centre of mass in world space and
/// `orientation` maps body-frame vectors to world space, so the world inertia is
/// R diag(inertia) R^T.
struct RigidState {
  float mass = 1.0f;                        ///< kg, finite and > 0.
  Vec3 inertia = Vec3::Constant(1.0f / 6);  ///< kg m^2, body-frame principal moments, each > 0.
  Vec3 position = Vec3::Zero();             ///< m, world centre of mass.
  Quat orientation = Quat::Identity();      ///< Unit quaternion, body to world.
  Vec3 linearVelocity = Vec3::Zero();       ///< m/s, of the centre of mass.
  Vec3 angularVelocity = Vec3::Zero();      ///< rad/s, world frame.

  /// Mass and inertia as a MassProperties value.
  MassProperties massProperties() const { return {mass, inertia}; }
  /// The placement of the body frame (centre of mass and orientation).
  Pose pose() const { return {position, orientation}; }
  /// World inertia tensor R diag(inertia) R^T, kg m^2.
  Eigen::Matrix3d worldInertia() const;
  /// M v, kg m/s.
  Vec3d linearMomentum() const;
  /// I omega about the centre of mass, world frame, kg m^2/s.
  Vec3d angularMomentum() const;
  /// 1/2 M |v|^2 + 1/2 omega . I omega, J.
  double kineticEnergy() const;
};

/// Throws chimera::Error unless `m` has a finite positive mass and finite positive principal
/// moments that satisfy the triangle inequality (within 1e-5 relative). `what` prefixes the
/// field names in the message (e.g. "RigidState").
void validate(const MassProperties& m, const char* what = "MassProperties");
/// Throws chimera::Error unless every field of `s` is finite, its mass properties are valid and
/// its orientation has unit norm within 1e-3 (it is not silently renormalised).
void validate(const RigidState& s);

}  // namespace chimera::bridge
