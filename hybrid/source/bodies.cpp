// The body table: slots and generations, creation and destruction, the list of particle bodies.
#include "world_impl.h"

#include <cmath>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::finite;
using detail::fromBt;
using detail::kNone;
using detail::validateMaterial;
using detail::validatePose;

std::uint32_t HybridWorld::Impl::indexOf(BodyId id) const {
  return bodySlots.require(id, "BodyId");
}

std::uint32_t HybridWorld::Impl::allocateSlot() {
  const std::uint32_t i = bodySlots.acquire().index;
  if (i == bodies.size()) bodies.emplace_back();
  return i;
}

void HybridWorld::Impl::countPolicies(const Body& b, int sign) {
  if (b.def.policies.impact.enabled) impactBodies += std::size_t(sign);
  if (b.def.policies.regionOfInterest) roiBodies += std::size_t(sign);
}

void HybridWorld::Impl::releaseSlot(std::uint32_t index) {
  // The slot's ignored pairs go with it (the next body in the slot starts with none).
  const auto before = ignoredPairs.size();
  std::erase_if(ignoredPairs, [&](std::uint64_t k) {
    return std::uint32_t(k >> 32) == index || std::uint32_t(k) == index;
  });
  if (ignoredPairs.size() != before) pushIgnoredPairs();
  forgetContacts(index, kNone);  // a destroyed (or fractured) body's contacts end silently
  Body& b = bodies[index];
  countPolicies(b, -1);
  b = Body{};
  bodySlots.release(index);
}

void HybridWorld::Impl::insertParticleBody(std::uint32_t index) {
  particleBodies.insert(std::lower_bound(particleBodies.begin(), particleBodies.end(), index),
                        index);
  detail::ParticlePart& p = bodies[index].particle;
  p.bounds = particles.bounds(p.group);
  p.maxRadius = 0.0f;
  for (float r : particles.radii(p.group)) p.maxRadius = std::max(p.maxRadius, r);
}

void HybridWorld::Impl::eraseParticleBody(std::uint32_t index) {
  auto it = std::lower_bound(particleBodies.begin(), particleBodies.end(), index);
  if (it != particleBodies.end() && *it == index) particleBodies.erase(it);
}

void detail::validateBodyDefinition(const BodyDef& def, std::size_t slots) {
  bridge::validate(def.shape);
  if (!std::isfinite(def.mass) || !(def.mass > 0.0f))
    fail("BodyDef.mass = ", def.mass, " must be finite and > 0");
  validateMaterial(def.material, "BodyDef.material");
  validatePose(def.pose, "BodyDef.pose");
  if (!finite(def.linearVelocity)) fail("BodyDef.linearVelocity must be finite");
  if (!finite(def.angularVelocity)) fail("BodyDef.angularVelocity must be finite");
  validateBodyDefLimits(def);  // the ranges single-precision physics can honour (limits.h)
  validateCountLimits(slots + 1, 0);
  const Policies& p = def.policies;
  if (p.impact.enabled && (!std::isfinite(p.impact.threshold) || !(p.impact.threshold > 0.0f)))
    fail("BodyDef.policies.impact.threshold = ", p.impact.threshold, " must be finite and > 0");
  if (p.rest.enabled) {
    if (!(p.rest.residual > 0.0f))
      fail("BodyDef.policies.rest.residual = ", p.rest.residual, " must be > 0");
    if (!(p.rest.strainRate > 0.0f))
      fail("BodyDef.policies.rest.strainRate = ", p.rest.strainRate, " must be > 0");
    if (!(p.rest.speed > 0.0f))
      fail("BodyDef.policies.rest.speed = ", p.rest.speed, " must be > 0");
    if (p.rest.frames < 1) fail("BodyDef.policies.rest.frames = ", p.rest.frames, " must be >= 1");
  }
  if (def.motion == Motion::Kinematic && def.representation != Representation::Rigid)
    fail("BodyDef.representation = Particles: a kinematic body (BodyDef.motion) is rigid");
  if (def.motion != Motion::Dynamic && def.motion != Motion::Kinematic)
    fail("BodyDef.motion = ", int(def.motion), " is not a Motion");
  if (p.fracture.enabled && !def.cluster.breakable && !def.clusterTemplate)
    fail("BodyDef.policies.fracture is enabled but BodyDef.cluster.breakable is false");
}

BodyId HybridWorld::createBody(const BodyDef& def) {
  Impl& w = *impl_;
  // Validation first: nothing changes until everything that can throw has run.
  detail::validateBodyDefinition(def, w.bodies.size());
  bridge::BulletShape shape = bridge::makeBulletShape(def.shape);
  btVector3 inertia(0, 0, 0);
  shape.get()->calculateLocalInertia(def.mass, inertia);
  const Vec3 localInertia = fromBt(inertia);

  std::shared_ptr<const bridge::ClusterTemplate> cluster = def.clusterTemplate;
  if (cluster) {
    const bridge::MassProperties& mp = cluster->massProperties;
    if (std::fabs(mp.mass - def.mass) > 1e-5f * def.mass ||
        !((mp.inertia - localInertia).norm() <= 1e-4f * localInertia.norm()))
      fail("BodyDef.clusterTemplate has mass ", mp.mass, " and inertia (", mp.inertia.x(), ", ",
           mp.inertia.y(), ", ", mp.inertia.z(), "); the body has mass ", def.mass,
           " and Bullet inertia (", localInertia.x(), ", ", localInertia.y(), ", ",
           localInertia.z(), ")");
  } else {
    cluster = w.clusterFor(def, localInertia);
  }

  const Pose pose{def.pose.position, def.pose.orientation.normalized()};
  pbd::GroupHandle group;
  if (def.representation == Representation::Particles) {
    bridge::RigidState s;
    s.mass = def.mass;
    s.inertia = localInertia;
    s.position = pose.position;
    s.orientation = pose.orientation;
    s.linearVelocity = def.linearVelocity;
    s.angularVelocity = def.angularVelocity;
    pbd::GroupDef g = bridge::rigidToCluster(*cluster, s);
    g.filter = def.filter;
    g.owner = w.bodySlots.peekNext();
    g.sensor = def.sensor;
    group = w.particles.addGroup(g);
    w.layoutChanged = true;
  }

  // Commit: from here on nothing throws. The btRigidBody is built exactly as a plain Bullet
  // program builds one (construction info, then velocities, then addRigidBody).
  const std::uint32_t index = w.allocateSlot();
  ++w.structureVersion;
  Body& b = w.bodies[index];
  b.alive = true;
  b.rep = def.representation;
  b.particle.group = group;
  b.particle.pose = pose;
  b.rigid.shape = std::move(shape);
  b.cluster = std::move(cluster);
  b.rigid.localInertia = localInertia;
  b.def = def;
  b.def.pose = pose;
  b.rigid.lastFinite = pose;
  // A kinematic body is Bullet's: mass 0, CF_KINEMATIC_OBJECT, never deactivated.
  const bool kinematic = def.motion == Motion::Kinematic;
  btRigidBody::btRigidBodyConstructionInfo info(kinematic ? 0.0f : def.mass, nullptr,
                                                b.rigid.shape.get(),
                                                kinematic ? btVector3(0, 0, 0) : inertia);
  // The orientation as given (Bullet's setRotation divides by its norm), as a plain program
  // would pass it.
  info.m_startWorldTransform =
      btTransform(detail::bt(def.pose.orientation), detail::bt(pose.position));
  info.m_friction = def.material.friction;
  info.m_restitution = def.material.restitution;
  b.rigid.body = std::make_unique<btRigidBody>(info);
  b.rigid.body->setLinearVelocity(detail::bt(def.linearVelocity));
  b.rigid.body->setAngularVelocity(detail::bt(def.angularVelocity));
  b.rigid.body->setUserIndex(int(index));
  if (kinematic) {
    b.rigid.body->setCollisionFlags(b.rigid.body->getCollisionFlags() |
                                    btCollisionObject::CF_KINEMATIC_OBJECT);
    b.rigid.body->setActivationState(DISABLE_DEACTIVATION);
    b.rigid.body->setLinearVelocity(btVector3(0, 0, 0));
    b.rigid.body->setAngularVelocity(btVector3(0, 0, 0));
  }
  if (def.sensor)  // Bullet finds its contacts (manifolds) and its solver skips them
    b.rigid.body->setCollisionFlags(b.rigid.body->getCollisionFlags() |
                                    btCollisionObject::CF_NO_CONTACT_RESPONSE);
  detail::configureCcd(*b.rigid.body, def.ccd, w.settings.autoCcd, w.settings.ccdMotion);
  w.countPolicies(b, +1);
  if (b.rep == Representation::Rigid)
    detail::addToBullet(*w.world, *b.rigid.body, def.filter);
  else
    w.insertParticleBody(index);
  ++w.liveBodies;
  return w.idOf(index);
}

void HybridWorld::destroyBody(BodyId id) {
  Impl& w = *impl_;
  const std::uint32_t index = w.indexOf(id);
  // Its joints go first (their Bullet constraints and pins refer to it).
  w.removeJointsOf(index);
  Body& b = w.bodies[index];
  w.layoutChanged = true;
  ++w.structureVersion;
  if (b.proxy.handle.isSet()) w.removeProxy(b);
  for (detail::Rope& r : w.ropes) {
    if (r.startBody == index) r.startBody = kNone;
    if (r.endBody == index) r.endBody = kNone;
  }
  if (b.rep == Representation::Rigid) {
    if (!b.rigid.quarantined) w.world->removeRigidBody(b.rigid.body.get());
  } else {
    w.particles.removeGroup(b.particle.group);
    w.eraseParticleBody(index);
  }
  // Queued commands of the body are dropped when the queues are read (the slot's generation
  // changes; a reused slot starts with no pending flags).
  std::erase(w.pendingSwitches, index);
  std::erase(w.pendingFractures, index);
  std::erase(w.deferredSwitches, index);
  std::erase(w.deferredFractures, index);
  w.releaseSlot(index);
  --w.liveBodies;
}

bool HybridWorld::contains(BodyId id) const {
  return impl_->bodySlots.contains(id);
}

std::vector<BodyId> HybridWorld::bodies() const {
  std::vector<BodyId> out;
  out.reserve(impl_->liveBodies);
  for (std::uint32_t i = 0; i < impl_->bodies.size(); ++i)
    if (impl_->bodies[i].alive) out.push_back(impl_->idOf(i));
  return out;
}

std::size_t HybridWorld::bodyCount() const {
  return impl_->liveBodies;
}

}  // namespace chimera
