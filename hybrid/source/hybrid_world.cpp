// HybridWorld: construction and settings, the state hash, the escape hatches to both worlds.
#include "world_impl.h"

#include <BulletCollision/Gimpact/btGImpactCollisionAlgorithm.h>
#include <bit>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::finite;
using detail::fromBt;

namespace {

void validateSettings(const HybridSettings& s) {
  if (!finite(s.gravity)) fail("HybridSettings.gravity must be finite");
  if (!std::isfinite(s.fixedDt) || s.fixedDt <= 0.0f)
    fail("HybridSettings.fixedDt = ", s.fixedDt, " must be finite and > 0");
  if (s.substeps < 1) fail("HybridSettings.substeps = ", s.substeps, " must be >= 1");
  if (s.solverIterations < 1)
    fail("HybridSettings.solverIterations = ", s.solverIterations, " must be >= 1");
  if (!std::isfinite(s.contactSlop) || s.contactSlop < 0.0f)
    fail("HybridSettings.contactSlop = ", s.contactSlop, " must be finite and >= 0");
  if (!std::isfinite(s.supportMassRatio) || s.supportMassRatio < 0.0f)
    fail("HybridSettings.supportMassRatio = ", s.supportMassRatio, " must be finite and >= 0");
  // The particle world's gravity and sub-steps are HybridSettings::gravity and ::substeps: a
  // different value (other than the particle world's default) is refused, not dropped.
  const pbd::WorldSettings defaults;
  const Vec3& pg = s.particles.gravity;
  if (pg != defaults.gravity && pg != s.gravity)
    fail("HybridSettings.particles.gravity = (", pg.x(), ", ", pg.y(), ", ", pg.z(),
         ") differs from HybridSettings.gravity = (", s.gravity.x(), ", ", s.gravity.y(), ", ",
         s.gravity.z(), "); leave it at its default or set it equal");
  if (s.particles.substeps != defaults.substeps && s.particles.substeps != s.substeps)
    fail("HybridSettings.particles.substeps = ", s.particles.substeps,
         " differs from HybridSettings.substeps = ", s.substeps,
         "; leave it at its default or set it equal");
}

pbd::WorldSettings particleSettings(const HybridSettings& s) {
  pbd::WorldSettings p = s.particles;
  p.gravity = s.gravity;
  p.substeps = s.substeps;
  p.contactSummaries = s.contactEvents;  // the particle side of the contact events
  return p;
}

}  // namespace

HybridWorld::Impl::Impl(const HybridSettings& s) : settings(s), particles(particleSettings(s)) {
  // The same objects, in the same order, as a plain Bullet program builds: with every body
  // rigid the two worlds evolve bit for bit alike.
  config = std::make_unique<btDefaultCollisionConfiguration>();
  if (s.planeMultipointContacts) config->setPlaneConvexMultipointIterations(3, 3);
  dispatcher = std::make_unique<btCollisionDispatcher>(config.get());
  // Dynamic triangle-mesh bodies are btGImpactMeshShape: without its algorithm registered
  // they collide with nothing. Only GImpact pairs are affected (rigid parity is unchanged).
  btGImpactCollisionAlgorithm::registerAlgorithm(dispatcher.get());
  // Bullet's hashed pair cache, but removing a body visits only its own pairs (pair_cache.h):
  // the same pair order, so still bit for bit the plain program.
  pairCache = std::make_unique<detail::ProxyPairCache>();
  broadphase = std::make_unique<btDbvtBroadphase>(pairCache.get());
  solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  // Bullet's world with time-of-impact CCD (ccd_world.h): bodies without a ccd threshold
  // integrate exactly as in btDiscreteDynamicsWorld.
  auto ccdWorld = std::make_unique<detail::CcdDynamicsWorld>(dispatcher.get(), broadphase.get(),
                                                             solver.get(), config.get());
  ccdWorld->setBounceAtImpact(s.autoCcd);
  world = std::move(ccdWorld);
  pairFilter.ignored = &ignoredPairs;
  world->getPairCache()->setOverlapFilterCallback(&pairFilter);
  world->setGravity(detail::bt(s.gravity));
  world->getSolverInfo().m_numIterations = s.solverIterations;
  if (s.rigidSplitImpulse) {
    world->getSolverInfo().m_splitImpulse = 1;
    world->getSolverInfo().m_splitImpulsePenetrationThreshold = 0.0f;
  }
  switchEvents.reserve(64);
  fractureEvents.reserve(8);
  quarantined.reserve(8);
  quarantinedRopes.reserve(8);
}

HybridWorld::Impl::~Impl() {
  // Constraints leave the Bullet world before the bodies they join.
  for (detail::Joint& j : joints)
    if (j.bullet) world->removeConstraint(j.bullet.get());
  joints.clear();
  // Bodies leave the Bullet world before anything is destroyed (Bullet's world destructor
  // touches the broadphase proxies of the objects still in it).
  for (std::size_t i = bodies.size(); i-- > 0;)
    if (bodies[i].alive && bodies[i].rep == Representation::Rigid && !bodies[i].rigid.quarantined)
      world->removeRigidBody(bodies[i].rigid.body.get());
  for (std::size_t i = statics.size(); i-- > 0;)
    if (statics[i].body) world->removeRigidBody(statics[i].body.get());
  bodies.clear();
  statics.clear();
}

HybridWorld::HybridWorld(const HybridSettings& settings) {
  validateSettings(settings);
  validateSettingsLimits(settings);
  impl_ = std::make_unique<Impl>(settings);
}
HybridWorld::~HybridWorld() = default;
HybridWorld::HybridWorld(HybridWorld&&) noexcept = default;
HybridWorld& HybridWorld::operator=(HybridWorld&&) noexcept = default;

const HybridSettings& HybridWorld::settings() const {
  return impl_->settings;
}

void HybridWorld::setJobSystem(pbd::JobSystem* jobs) {
  impl_->particles.setJobSystem(jobs);
}

std::uint64_t HybridWorld::stateHash() const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](float f) {
    h ^= std::bit_cast<std::uint32_t>(f);
    h *= 1099511628211ull;
  };
  auto mixV = [&](const Vec3& v) {
    mix(v.x());
    mix(v.y());
    mix(v.z());
  };
  const Impl& w = *impl_;
  for (std::uint32_t i = 0; i < w.bodies.size(); ++i) {
    const Body& b = w.bodies[i];
    if (!b.alive) continue;
    h ^= i + (std::uint64_t(b.rep) << 32);
    h *= 1099511628211ull;
    if (b.rep == Representation::Rigid) {
      const btTransform& t = b.rigid.body->getWorldTransform();
      mixV(fromBt(t.getOrigin()));
      const btQuaternion q = t.getRotation();
      mix(q.x());
      mix(q.y());
      mix(q.z());
      mix(q.w());
      mixV(fromBt(b.rigid.body->getLinearVelocity()));
      mixV(fromBt(b.rigid.body->getAngularVelocity()));
    } else {
      for (const Vec3& x : w.particles.positions(b.particle.group)) mixV(x);
      for (const Vec3& v : w.particles.velocities(b.particle.group)) mixV(v);
    }
  }
  for (const detail::Rope& r : w.ropes) {
    if (!r.group.isSet()) continue;
    for (const Vec3& x : w.particles.positions(r.group)) mixV(x);
    for (const Vec3& v : w.particles.velocities(r.group)) mixV(v);
  }
  for (const pbd::GroupHandle g : w.debrisGroups) {
    for (const Vec3& x : w.particles.positions(g)) mixV(x);
    for (const Vec3& v : w.particles.velocities(g)) mixV(v);
  }
  return h;
}

std::span<const pbd::GroupHandle> HybridWorld::debrisGroups() const {
  return impl_->debrisGroups;
}

const pbd::ParticleWorld& HybridWorld::particleWorld() const {
  return impl_->particles;
}

btRigidBody* HybridWorld::bulletBody(BodyId id) {
  return impl_->body(id).rigid.body.get();
}

btDiscreteDynamicsWorld* HybridWorld::bulletWorld() {
  return impl_->world.get();
}

const HybridStepReport& HybridWorld::lastReport() const {
  return impl_->report;
}

std::uint64_t HybridWorld::structureVersion() const {
  return impl_->structureVersion;
}

std::uint64_t HybridWorld::stepCount() const {
  return impl_->steps;
}

}  // namespace chimera
