// Per-body actions in both representations: impulses, forces (applied in stages 2, 4), velocities.
#include "world_impl.h"

#include <vector>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::finite;
using detail::fromBt;

// The rigid-body response of a cluster to a linear impulse J and an angular impulse T about its
// centre of mass: dV = J/M, d omega = I^-1 T, each particle getting m_i (dV + d omega x r_i).
// Changes P by J and L by T exactly for an undeformed cluster (whose inertia is the template's).
void HybridWorld::Impl::applyParticleImpulse(Body& b, const Vec3& linear, const Vec3& angular) {
  const float m = particles.mass(b.particle.group);
  const Vec3 c = particles.centerOfMass(b.particle.group);
  const Eigen::Matrix3f r = b.particle.pose.orientation.toRotationMatrix();
  const Eigen::Matrix3f inertia =
      r * b.cluster->massProperties.inertia.asDiagonal() * r.transpose();
  const Vec3 dOmega = inertia.ldlt().solve(angular);
  const Vec3 dV = linear / m;
  const std::span<const Vec3> x = particles.positions(b.particle.group);
  const std::span<const float> masses = particles.masses(b.particle.group);
  for (std::uint32_t i = 0; i < x.size(); ++i)
    particles.applyImpulse(b.particle.group, i, masses[i] * (dV + dOmega.cross(x[i] - c)));
}

// The speeds a linear impulse J and an angular impulse T (about the centre of mass) would give
// the body stay within chimera/hybrid/limits.h, as createBody's velocities must:
// an impulse far from a light body's centre spins it without bound (4 N s 3 m from a 0.4 kg
// ball of 12 cm: 5,500 rad/s). Beyond kMaxAngularSpeed a cluster's particles move farther per
// sub-step than its constraints can follow, so it flies apart and its energy overflows, and a
// rigid body switched to particles loses momentum to the float rounding of omega x r_i. Such a
// call is refused; one that slows a body already beyond a limit is not.
void HybridWorld::Impl::checkSpeedLimits(const Body& b, const Vec3& linear, const Vec3& angular,
                                         const char* call) const {
  Vec3 v, dv, omega, dOmega;
  if (b.rep == Representation::Rigid) {
    const btRigidBody& r = *b.rigid.body;
    v = fromBt(r.getLinearVelocity());
    dv = r.getInvMass() * linear;
    omega = fromBt(r.getAngularVelocity());
    dOmega = fromBt(r.getInvInertiaTensorWorld() * detail::bt(angular));
  } else {
    const float m = particles.mass(b.particle.group);
    const Eigen::Matrix3f rot = b.particle.pose.orientation.toRotationMatrix();
    v = particles.linearMomentum(b.particle.group) / m;
    dv = linear / m;
    omega = particleAngularVelocity(b);
    dOmega = (rot * b.cluster->massProperties.inertia.asDiagonal() * rot.transpose())
                 .ldlt()
                 .solve(angular);
  }
  const float speed = (v + dv).norm(), spin = (omega + dOmega).norm();
  if (speed > limits::kMaxSpeed && speed > v.norm())
    fail(call, ": the body would move at ", speed, " m/s, above limits::kMaxSpeed (",
         limits::kMaxSpeed, " m/s)");
  if (spin > limits::kMaxAngularSpeed && spin > omega.norm())
    fail(call, ": the body would spin at ", spin, " rad/s, above limits::kMaxAngularSpeed (",
         limits::kMaxAngularSpeed, " rad/s)");
}

// A kinematic body is moved by its targets only.
static void refuseKinematic(const detail::Body& b, const char* call) {
  if (b.kinematic())
    fail(call, ": the body is kinematic (BodyDef.motion); move it with setKinematicTarget");
}

void HybridWorld::setKinematicTarget(BodyId id, const Pose& pose) {
  Impl& w = *impl_;
  const std::uint32_t index = w.indexOf(id);
  Body& b = w.bodies[index];
  if (!b.kinematic())
    fail("setKinematicTarget: body (index ", index, ") is not kinematic (BodyDef.motion)");
  detail::validatePose(pose, "setKinematicTarget: pose");
  b.kinematicTarget = {pose.position, pose.orientation.normalized()};
  if (!b.targetPending) w.pendingTargets.push_back(index);
  b.targetPending = true;
}

void HybridWorld::applyImpulse(BodyId id, const Vec3& impulse, const Vec3& worldPoint) {
  Body& b = impl_->body(id);
  refuseKinematic(b, "applyImpulse");
  if (!finite(impulse) || !finite(worldPoint))
    fail("applyImpulse: impulse and worldPoint must be finite");
  impl_->checkSpeedLimits(b, impulse, (worldPoint - centerOfMass(id)).cross(impulse),
                          "applyImpulse");
  if (b.rep == Representation::Rigid) {
    b.rigid.body->applyImpulse(detail::bt(impulse),
                               detail::bt(worldPoint) - b.rigid.body->getCenterOfMassPosition());
    b.rigid.body->activate(true);
    return;
  }
  impl_->applyParticleImpulse(
      b, impulse, (worldPoint - impl_->particles.centerOfMass(b.particle.group)).cross(impulse));
}

void HybridWorld::applyForce(BodyId id, const Vec3& force, const Vec3& worldPoint) {
  Body& b = impl_->body(id);
  refuseKinematic(b, "applyForce");
  if (!finite(force) || !finite(worldPoint))
    fail("applyForce: force and worldPoint must be finite");
  // Forces act for one step as the impulses F dt, T dt (stages 2 and 4).
  const Vec3 torque = (worldPoint - centerOfMass(id)).cross(force);
  const float dt = impl_->settings.fixedDt;
  impl_->checkSpeedLimits(b, dt * (b.force + force), dt * (b.torque + torque), "applyForce");
  b.force += force;
  impl_->anyForce = true;
  b.torque += torque;
}

void HybridWorld::setVelocity(BodyId id, const Vec3& linear, const Vec3& angular) {
  Body& b = impl_->body(id);
  refuseKinematic(b, "setVelocity");
  if (!finite(linear) || !finite(angular)) fail("setVelocity: velocities must be finite");
  validateVelocityLimits(linear, angular, "setVelocity");
  if (b.rep == Representation::Rigid) {
    if (b.rigid.quarantined) {
      // Lifts a quarantine: back into the Bullet world at its restored pose.
      b.rigid.quarantined = false;
      detail::addToBullet(*impl_->world, *b.rigid.body, b.def.filter);
    }
    b.rigid.body->setLinearVelocity(detail::bt(linear));
    b.rigid.body->setAngularVelocity(detail::bt(angular));
    b.rigid.body->activate(true);
    return;
  }
  pbd::ParticleWorld& pw = impl_->particles;
  const Vec3 c = pw.centerOfMass(b.particle.group);
  const std::span<const Vec3> x = pw.positions(b.particle.group);
  std::vector<Vec3> v(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) v[i] = linear + angular.cross(x[i] - c);
  pw.setVelocities(b.particle.group, v);
}

// Stage 2: the forces and torques applied since the last step act on the rigid bodies for one
// Bullet step.
void HybridWorld::Impl::applyRigidForces() {
  for (Body& b : bodies) {
    if (!b.alive || b.rep != Representation::Rigid) continue;
    if (b.force.isZero(0.0f) && b.torque.isZero(0.0f)) continue;
    b.rigid.body->applyCentralForce(detail::bt(b.force));
    b.rigid.body->applyTorque(detail::bt(b.torque));
    b.rigid.body->activate(true);
    b.force.setZero();
    b.torque.setZero();
  }
}

// Stage 4: the clusters receive theirs as the impulses F dt and T dt before the particle step.
void HybridWorld::Impl::applyParticleForces() {
  for (std::uint32_t k : particleBodies) {
    Body& b = bodies[k];
    if (b.force.isZero(0.0f) && b.torque.isZero(0.0f)) continue;
    applyParticleImpulse(b, settings.fixedDt * b.force, settings.fixedDt * b.torque);
    b.force.setZero();
    b.torque.setZero();
  }
}

}  // namespace chimera
