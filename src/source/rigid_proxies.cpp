// Rigid proxies: bodies simulated elsewhere, their motion within a step and their public API.
#include <cmath>

#include "world_state.h"

namespace chimera::pbd {

using detail::requireFinite;
using detail::requireNonNegative;
using detail::requirePositive;

// Proxies move with their velocities (the real body had gravity applied by its own world).
void ParticleWorld::Impl::advanceProxies(float h) {
  for (ProxyRec& pr : proxies) {
    if (!pr.alive) continue;
    pr.posePrev = pr.pose;
    pr.vStart = pr.v;
    pr.omegaStart = pr.omega;
    pr.pose.position += h * pr.v;
    if (pr.invInertiaLocal.isZero()) {
      // Kinematic: it turns at the angular velocity it was given.
      const float angle = pr.omega.norm() * h;
      if (angle > 0.0f)
        pr.pose.orientation =
            (Quat(Eigen::AngleAxisf(angle, pr.omega.normalized())) * pr.pose.orientation)
                .normalized();
      updateProxyInertia(pr);
      continue;
    }
    // A free body turns torque-free: its angular momentum is kept and its energy too (see
    // detail::freeRotation), so particle + proxy momenta add up however long the contact lasts.
    const Mat3 axes = pr.pose.orientation.toRotationMatrix();
    Vec3 principal = Vec3::Zero();
    for (int k = 0; k < 3; ++k)
      if (pr.invInertiaLocal[k] > 0.0f) principal[k] = 1.0f / pr.invInertiaLocal[k];
    const Vec3 angularMomentum = axes * principal.asDiagonal() * axes.transpose() * pr.omega;
    pr.pose.orientation =
        (Quat(detail::freeRotation(axes, principal, angularMomentum, h)) * pr.pose.orientation)
            .normalized();
    updateProxyInertia(pr);
    pr.omega = pr.invInertiaWorld * angularMomentum;
  }
}

ProxyHandle ParticleWorld::addRigidProxy(const RigidProxyDef& def) {
  Impl& m = *impl_;
  if (def.shapes.empty()) fail("RigidProxyDef.shapes must not be empty");
  for (const Collider& c : def.shapes) m.validateCollider(c);
  if (!(std::isfinite(def.mass) && def.mass >= 0.0f))
    fail("RigidProxyDef.mass must be finite and >= 0 (0: kinematic), got ", def.mass);
  if (def.mass > 0.0f)
    for (int k = 0; k < 3; ++k) requirePositive("RigidProxyDef.inertia", def.inertia[k]);
  requireFinite("RigidProxyDef.pose.position", def.pose.position);
  if (!def.pose.orientation.coeffs().allFinite() || def.pose.orientation.norm() < 1e-6f)
    fail("RigidProxyDef.pose.orientation must be a finite non-zero quaternion");
  requireFinite("RigidProxyDef.linearVelocity", def.linearVelocity);
  requireFinite("RigidProxyDef.angularVelocity", def.angularVelocity);
  const ProxyHandle handle = m.proxySlots.acquire();
  if (handle.index == m.proxies.size()) m.proxies.emplace_back();
  ProxyRec& pr = m.proxies[handle.index];
  pr.shapes = def.shapes;
  for (Collider& c : pr.shapes) {
    c.normal.normalize();
    c.pose.orientation.normalize();
    for (Eigen::Vector4f& plane : c.planes) plane /= plane.head<3>().norm();
  }
  pr.pose = {def.pose.position, def.pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = def.linearVelocity;
  pr.omega = def.angularVelocity;
  pr.filter = def.filter;
  pr.owner = def.owner;
  pr.sensor = def.sensor;
  pr.invMass = pr.invMassBase = def.mass > 0.0f ? 1.0f / def.mass : 0.0f;
  pr.invInertiaLocal = pr.invInertiaBase =
      def.mass > 0.0f ? Vec3(def.inertia.cwiseInverse()) : Vec3::Zero();
  pr.material = def.material;
  pr.impulse = ProxyImpulse{};
  pr.alive = true;
  m.updateProxyInertia(pr);
  return handle;
}

void ParticleWorld::removeRigidProxy(ProxyHandle p) {
  Impl& m = *impl_;
  ProxyRec& pr = m.proxyRec(p);
  m.removeJointsOf(JointEndC::Kind::Proxy, p.index);
  m.clearActive();
  std::erase_if(m.proxyAttachments, [&](const ProxyAttachC& a) { return a.proxy == p.index; });
  pr.alive = false;
  pr.shapes.clear();
  m.proxySlots.release(p.index);
}

void ParticleWorld::setRigidProxyState(ProxyHandle p, const Pose& pose, const Vec3& v,
                                       const Vec3& omega) {
  ProxyRec& pr = impl_->proxyRec(p);
  requireFinite("setRigidProxyState: pose.position", pose.position);
  if (!pose.orientation.coeffs().allFinite() || pose.orientation.norm() < 1e-6f)
    fail("setRigidProxyState: pose.orientation must be a finite non-zero quaternion");
  requireFinite("setRigidProxyState: linearVelocity", v);
  requireFinite("setRigidProxyState: angularVelocity", omega);
  pr.pose = {pose.position, pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = v;
  pr.omega = omega;
  impl_->updateProxyInertia(pr);
}

void ParticleWorld::setRigidProxyMassScale(ProxyHandle p, float scale) {
  ProxyRec& pr = impl_->proxyRec(p);
  if (!(std::isfinite(scale) && scale >= 1.0f))
    fail("setRigidProxyMassScale: scale must be finite and >= 1, got ", scale);
  pr.invMass = pr.invMassBase / scale;
  pr.invInertiaLocal = pr.invInertiaBase / scale;
  impl_->updateProxyInertia(pr);
}

ProxyImpulse ParticleWorld::rigidProxyImpulse(ProxyHandle p) const {
  return impl_->proxyRec(p).impulse;
}
Pose ParticleWorld::rigidProxyPose(ProxyHandle p) const {
  return impl_->proxyRec(p).pose;
}
Vec3 ParticleWorld::rigidProxyLinearVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).v;
}
Vec3 ParticleWorld::rigidProxyAngularVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).omega;
}

void ParticleWorld::attachToProxy(GroupHandle g, std::uint32_t particle, ProxyHandle p,
                                  const Vec3& localPoint, float compliance) {
  Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  m.proxyRec(p);  // validates
  const GroupRec& rec = m.groups[dense];
  if (particle >= rec.particles.count)
    fail("attachToProxy: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("attachToProxy: localPoint", localPoint);
  requireNonNegative("attachToProxy: compliance", compliance);
  m.proxyAttachments.push_back(
      {rec.particles.first + particle, p.index, dense, localPoint, compliance, 0.0f});
}

}  // namespace chimera::pbd
