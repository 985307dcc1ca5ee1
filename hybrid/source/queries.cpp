// Per-body queries in both representations: pose, velocities, mass, momenta, energy, bounds.
#include "world_impl.h"

namespace chimera {

using detail::Body;
using detail::fromBt;

Vec3 HybridWorld::Impl::particleAngularVelocity(const Body& b) const {
  const Eigen::Matrix3f r = b.particle.pose.orientation.toRotationMatrix();
  const Eigen::Matrix3f inertia =
      r * b.cluster->massProperties.inertia.asDiagonal() * r.transpose();
  return inertia.ldlt().solve(particles.angularMomentum(b.particle.group));
}

Representation HybridWorld::representation(BodyId id) const {
  return impl_->body(id).rep;
}

bool HybridWorld::switchPending(BodyId id) const {
  return impl_->body(id).pending.queued;
}

Pose HybridWorld::transform(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return b.particle.pose;
  const btTransform& t = b.rigid.body->getWorldTransform();
  return {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
}

Vec3 HybridWorld::centerOfMass(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.centerOfMass(b.particle.group);
  return fromBt(b.rigid.body->getCenterOfMassPosition());
}

Vec3 HybridWorld::linearVelocity(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles)
    return impl_->particles.linearMomentum(b.particle.group) /
           impl_->particles.mass(b.particle.group);
  return fromBt(b.rigid.body->getLinearVelocity());
}

Vec3 HybridWorld::angularVelocity(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particleAngularVelocity(b);
  return fromBt(b.rigid.body->getAngularVelocity());
}

float HybridWorld::mass(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.mass(b.particle.group);
  if (b.kinematic()) return b.def.mass;  // Bullet's is infinite: the nominal mass
  return 1.0f / b.rigid.body->getInvMass();
}

Vec3 HybridWorld::linearMomentum(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.linearMomentum(b.particle.group);
  if (b.kinematic()) return b.def.mass * fromBt(b.rigid.body->getLinearVelocity());
  return fromBt(b.rigid.body->getLinearVelocity()) / b.rigid.body->getInvMass();
}

Vec3 HybridWorld::angularMomentum(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.angularMomentum(b.particle.group);
  if (b.kinematic()) {  // the nominal inertia in the body's frame
    const Eigen::Matrix3f rot =
        fromBt(b.rigid.body->getWorldTransform().getRotation()).toRotationMatrix();
    return rot * b.rigid.localInertia.asDiagonal() * rot.transpose() *
           fromBt(b.rigid.body->getAngularVelocity());
  }
  const btMatrix3x3& invI = b.rigid.body->getInvInertiaTensorWorld();
  return fromBt(invI.inverse() * b.rigid.body->getAngularVelocity());
}

float HybridWorld::kineticEnergy(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.kineticEnergy(b.particle.group);
  const Vec3 v = fromBt(b.rigid.body->getLinearVelocity());
  const Vec3 omega = fromBt(b.rigid.body->getAngularVelocity());
  return 0.5f * v.squaredNorm() * mass(id) + 0.5f * omega.dot(angularMomentum(id));
}

Aabb HybridWorld::bounds(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.bounds(b.particle.group);
  btVector3 lo, hi;
  b.rigid.body->getAabb(lo, hi);
  return {fromBt(lo), fromBt(hi)};
}

std::shared_ptr<const bridge::ClusterTemplate> HybridWorld::clusterTemplate(BodyId id) const {
  return impl_->body(id).cluster;
}

pbd::GroupHandle HybridWorld::particleGroup(BodyId id) const {
  return impl_->body(id).particle.group;
}

std::span<const Vec3> HybridWorld::particlePositions(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Rigid) return {};
  return impl_->particles.positions(b.particle.group);
}

}  // namespace chimera
