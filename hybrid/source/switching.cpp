// Switches of representation and fractures: the requests, and stage 1 that applies them.
#include "world_impl.h"

#include <algorithm>
#include <limits>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::fromBt;
using detail::inflate;
using detail::overlap;
using detail::TouchProbe;

namespace {

// Overlap, in particle radii, above which a hull fragment collides as its spheres (fracture()).
constexpr float kCoverTolerance = 0.25f;

}  // namespace

namespace detail {

// Any contact point of the probed body nearer than the slop, and the nearest.
struct TouchProbe : btCollisionWorld::ContactResultCallback {
  const btCollisionObject* self = nullptr;
  float slop = 0.0f;
  bool touching = false;
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int,
                           const btCollisionObjectWrapper* b, int, int) override {
    // The probed body itself may be in the world: skip pairs with itself.
    if (a->getCollisionObject() == b->getCollisionObject()) return 0;
    // Sensors make no contact: they neither hold a body up nor close its gap.
    if (!a->getCollisionObject()->hasContactResponse() ||
        !b->getCollisionObject()->hasContactResponse())
      return 0;
    const float d = cp.getDistance();
    if (d < slop) touching = true;
    if (d < closest) {
      closest = d;
      const Vec3 n = fromBt(cp.m_normalWorldOnB);  // from b toward a
      towardOther = a->getCollisionObject() == self ? Vec3(-n) : n;
    }
    return 0;
  }
  float closest = std::numeric_limits<float>::infinity();
  Vec3 towardOther = Vec3::Zero();  // unit direction from the probed body to its nearest contact
};

// The objects btCollisionWorld::contactTest would test the probed body against, in the order it
// would (the broadphase's AABB query of the body's current bounds, the probe's filter, not
// itself), so the caller can run the narrow phase pair by pair and stop once its answer is
// decided.
struct Candidates : btBroadphaseAabbCallback {
  const btCollisionObject* self = nullptr;
  const TouchProbe* probe = nullptr;
  std::vector<const btCollisionObject*>* out = nullptr;
  bool process(const btBroadphaseProxy* proxy) override {
    const auto* o = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    if (o != self && probe->needsCollision(const_cast<btBroadphaseProxy*>(proxy)))
      out->push_back(o);
    return true;
  }
};

}  // namespace detail

namespace {

// The event of a switch, its conversion figures filled in by the caller.
SwitchEvent switchEvent(BodyId body, Representation from, Representation to, SwitchCause cause) {
  SwitchEvent e;
  e.body = body;
  e.from = from;
  e.to = to;
  e.cause = cause;
  return e;
}

}  // namespace

// ---- 1. commands ----------------------------------------------------------------------------

void HybridWorld::Impl::stageCommands() {
  // The particle world's contact list refers to the layout of the last step: read the counts
  // of the bodies about to turn rigid before any group is added or removed.
  auto readCounts = [this](std::uint32_t i) {
    Body& b = bodies[i];
    b.particle.contactsKnown = false;
    if (!b.alive || !b.pending.queued || b.rep != Representation::Particles ||
        b.pending.to != Representation::Rigid || b.policy.framesInRep == 0 || layoutChanged)
      return;
    b.particle.lastContacts = particles.contactCount(b.particle.group);
    b.particle.contactsKnown = true;
  };
  for (std::uint32_t i : deferredSwitches) readCounts(i);
  for (std::uint32_t i : pendingSwitches) readCounts(i);
  layoutChanged = false;
  switchEvents.clear();
  fractureEvents.clear();
  quarantined.clear();
  removeExpiredDebris();
  // The work of this step: what earlier budgets deferred (in its order), then this step's
  // requests in ascending body index; at most `budget` of it (0: all), the rest deferred.
  auto order = [this](std::vector<std::uint32_t>& deferred, std::vector<std::uint32_t>& pending) {
    std::sort(pending.begin(), pending.end());
    workQueue.clear();
    workQueue.insert(workQueue.end(), deferred.begin(), deferred.end());
    workQueue.insert(workQueue.end(), pending.begin(), pending.end());
    deferred.clear();
    pending.clear();
  };
  // Fractures first (they destroy their parent), then switches.
  order(deferredFractures, pendingFractures);
  std::uint32_t done = 0;
  for (std::size_t q = 0; q < workQueue.size(); ++q) {
    const std::uint32_t i = workQueue[q];
    if (!bodies[i].alive || !bodies[i].pending.fracture) continue;
    if (settings.maxFracturesPerStep > 0 && done >= settings.maxFracturesPerStep) {
      deferredFractures.push_back(i);  // stays pending.fracture
      continue;
    }
    bodies[i].pending.fracture = false;
    if (bodies[i].rep != Representation::Particles) continue;
    const std::size_t before = fractureEvents.size();
    fracture(i);
    done += fractureEvents.size() > before;  // links broke but it held together: not counted
  }
  order(deferredSwitches, pendingSwitches);
  done = 0;
  for (std::size_t q = 0; q < workQueue.size(); ++q) {
    const std::uint32_t i = workQueue[q];
    Body& b = bodies[i];
    if (!b.alive || !b.pending.queued) continue;
    if (b.pending.to == b.rep) {
      b.pending.queued = false;
      continue;
    }
    if (settings.maxSwitchesPerStep > 0 && done >= settings.maxSwitchesPerStep) {
      deferredSwitches.push_back(i);  // stays pending.queued
      continue;
    }
    b.pending.queued = false;
    // A refused switch (over the particle budget, non-finite state) does not count.
    if (b.pending.to == Representation::Particles ? toParticles(i, b.pending.cause)
                                                  : toRigid(i, b.pending.cause))
      ++done;
  }
  report.debris.livePieces = std::uint32_t(debrisGroups.size());
  report.debris.liveParticles = debrisParticles;
  report.deferredFractures = std::uint32_t(deferredFractures.size());
  report.deferredSwitches = std::uint32_t(deferredSwitches.size());
  // Joints whose ends changed representation become Bullet constraints or particle-world
  // joints (joints.cpp).
  if (!switchEvents.empty() || !fractureEvents.empty()) refreshJoints();
  // The removed groups' storage goes here, in one pass for all of this step's switches and
  // fractures, so the commands stage carries their whole cost (the particle step would do it).
  particles.compact();
}

void HybridWorld::Impl::removeExpiredDebris() {
  DebrisReport& d = report.debris;
  d = DebrisReport{};
  std::size_t kept = 0;
  for (std::size_t k = 0; k < debrisGroups.size(); ++k) {
    const pbd::GroupHandle g = debrisGroups[k];
    if (debrisExpiry[k] > steps) {
      debrisGroups[kept] = g;
      debrisExpiry[kept] = debrisExpiry[k];
      debrisLook[kept] = debrisLook[k];
      ++kept;
      continue;
    }
    const auto x = particles.positions(g);
    const auto v = particles.velocities(g);
    const auto m = particles.masses(g);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const Eigen::Vector3d p = double(m[i]) * v[i].cast<double>();
      d.removedMass += double(m[i]);
      d.removedLinearMomentum += p;
      d.removedAngularMomentum += x[i].cast<double>().cross(p);
    }
    d.removedEnergy += groupEnergy(g);
    d.removedParticles += std::uint32_t(x.size());
    ++d.removedPieces;
    debrisParticles -= std::uint32_t(x.size());
    particles.removeGroup(g);
  }
  debrisGroups.resize(kept);
  debrisExpiry.resize(kept);
  debrisLook.resize(kept);
}

void HybridWorld::requestSwitch(BodyId id, Representation to) {
  Impl& w = *impl_;
  const std::uint32_t index = w.indexOf(id);
  const Body& b = w.bodies[index];
  if (b.kinematic())
    fail("requestSwitch: body (index ", index, ") is kinematic; a kinematic body stays rigid");
  if (to == Representation::Particles && b.proxy.ropePins > 0)
    fail("requestSwitch: body (index ", index, ") has ", b.proxy.ropePins,
         " rope pins; a pinned body must stay rigid");
  if (to == Representation::Particles && !b.cluster)
    fail("requestSwitch: body (index ", index, ") has no cluster template (a flat fragment)");
  w.queueSwitch(index, to, SwitchCause::Request);
}

void HybridWorld::Impl::queueSwitch(std::uint32_t index, Representation to, SwitchCause cause) {
  Body& b = bodies[index];
  if (b.kinematic()) return;  // the policies skip kinematic bodies
  if (to == b.rep) {
    // Asking for the current representation cancels a queued switch.
    if (b.pending.queued) {
      b.pending.queued = false;
      std::erase(pendingSwitches, index);
      std::erase(deferredSwitches, index);
    }
    return;
  }
  if (!b.pending.queued) pendingSwitches.push_back(index);
  b.pending.queued = true;
  b.pending.to = to;
  b.pending.cause = cause;
}

void HybridWorld::Impl::probeContacts(btRigidBody& body, std::uint32_t self, TouchProbe& probe,
                                      bool untilTouching) const {
  // btCollisionWorld::contactTest tests every candidate; the same candidates in the same order,
  // each through contactPairTest (the same closest-point algorithm and result), give the same
  // answer, and the loop stops as soon as later pairs cannot change it: at the first contact
  // nearer than the slop (touching), or at the first one at distance <= 0 (closeGap moves only
  // a body whose nearest contact is in (0, slop)). A resting box decides on its first
  // neighbour instead of running the narrow phase against all of them.
  probe.self = &body;
  probe.slop = settings.contactSlop;
  probe.m_collisionFilterGroup = int(bodies[self].def.filter.layer);  // what it collides with
  probe.m_collisionFilterMask = int(bodies[self].def.filter.mask);
  probeCandidates.clear();
  detail::Candidates c;
  c.self = &body;
  c.probe = &probe;
  c.out = &probeCandidates;
  btVector3 lo, hi;
  body.getCollisionShape()->getAabb(body.getWorldTransform(), lo, hi);
  world->getBroadphase()->aabbTest(lo, hi, c);
  for (const btCollisionObject* other : probeCandidates) {
    world->contactPairTest(&body, const_cast<btCollisionObject*>(other), probe);
    if (untilTouching ? probe.touching : !(probe.closest > 0.0f)) return;
  }
}

bool HybridWorld::Impl::rigidTouching(btRigidBody& body, std::uint32_t self) const {
  TouchProbe probe;
  probeContacts(body, self, probe, true);
  if (probe.touching) return true;
  btVector3 lo, hi;
  body.getAabb(lo, hi);
  return boundsTouchParticles({fromBt(lo), fromBt(hi)}, self);
}

void HybridWorld::Impl::closeGap(btRigidBody& body, std::uint32_t self) const {
  // A cluster's surface is its particles' spheres, which the bridge's inertia map puts a few
  // millimetres outside the shape (2% for a 5-layer box): a body that rested as particles
  // would hang that far above its support as a rigid body, and drop. A gap below the contact
  // slop is closed by moving the body onto its nearest static or rigid contact.
  TouchProbe probe;
  probeContacts(body, self, probe, false);
  if (!(probe.closest > 0.0f && probe.closest < settings.contactSlop)) return;
  btTransform t = body.getWorldTransform();
  t.setOrigin(t.getOrigin() + detail::bt(probe.closest * probe.towardOther));
  body.setCenterOfMassTransform(t);
}

bool HybridWorld::Impl::boundsTouchParticles(const Aabb& box, std::uint32_t self) const {
  const Aabb grown = inflate(box, settings.contactSlop);
  for (std::uint32_t k : particleBodies)
    if (k != self && detail::overlap(grown, particles.bounds(bodies[k].particle.group)))
      return true;
  for (const detail::Rope& r : ropes)
    if (r.group.isSet() && detail::overlap(grown, particles.bounds(r.group))) return true;
  return false;
}

bool HybridWorld::Impl::toParticles(std::uint32_t index, SwitchCause cause) {
  Body& b = bodies[index];
  if (!b.cluster || b.proxy.ropePins > 0 || b.rigid.quarantined) return false;
  if (b.def.policies.budget &&
      std::uint64_t(particles.particleCount()) + b.cluster->size() > settings.particleBudget)
    return false;
  SwitchEvent e = switchEvent(idOf(index), Representation::Rigid, Representation::Particles, cause);
  try {
    bridge::RigidState s = bridge::rigidStateFromBullet(*b.rigid.body);
    // Bullet's free-flight velocity lags the true one by g dt / 2 (see hybrid_world.h).
    // Jointed bodies too: the uniform shift's part the joints forbid is removed by the
    // particle joint's first projection (and by Bullet's solve the other way), leaving the
    // constrained shift, which is the conversion between the two velocity conventions.
    e.freeFlight = !rigidTouching(*b.rigid.body, index);
    if (e.freeFlight) s.linearVelocity += 0.5f * settings.fixedDt * settings.gravity;
    pbd::GroupDef g = bridge::rigidToCluster(*b.cluster, s, &e.report);
    g.filter = b.def.filter;
    g.owner = index;  // the ignore list's key (ignoreCollision)
    g.sensor = b.def.sensor;
    b.particle.group = particles.addGroup(g);
    b.particle.pose = s.pose();
  } catch (const Error&) {
    return false;  // a non-finite body: it stays rigid (the step never throws)
  }
  if (b.proxy.handle.isSet()) removeProxy(b);
  world->removeRigidBody(b.rigid.body.get());
  b.rep = Representation::Particles;
  b.policy.framesInRep = 0;
  b.policy.restFrames = 0;
  insertParticleBody(index);
  ++structureVersion;
  switchEvents.push_back(e);
  return true;
}

bool HybridWorld::Impl::toRigid(std::uint32_t index, SwitchCause cause) {
  Body& b = bodies[index];
  SwitchEvent e = switchEvent(idOf(index), Representation::Particles, Representation::Rigid, cause);
  // A cracked body, or a hard distance network bent out of its template's shape, keeps the
  // shape it has; a cracked one whose pieces have come apart since its links broke (a piece
  // merged back at the fracture, then drifted off) fractures now, when its fracture policy is
  // on (hybrid/README.md, "Cracked bodies").
  if (b.joints == 0 && keepsItsShape(b)) {
    bool reshape = cracked(b);
    if (!reshape) {
      try {
        reshape = bridge::clusterToRigid(*b.cluster, particles.positions(b.particle.group),
                                         particles.velocities(b.particle.group))
                      .report.rmsFitDistance > b.def.policies.rest.residual;
      } catch (const Error&) {
        reshape = false;  // non-finite: the conversion below refuses it
      }
    }
    if (reshape && reshapeCracked(index) == Reshape::Apart && b.def.policies.fracture.enabled) {
      const std::size_t before = fractureEvents.size();
      fracture(index);
      return fractureEvents.size() > before;
    }
  }
  try {
    bridge::FitOptions fit;
    fit.warmStart = b.particle.pose.orientation;
    bridge::RigidConversion c =
        bridge::clusterToRigid(*b.cluster, particles.positions(b.particle.group),
                               particles.velocities(b.particle.group), fit);
    e.report = c.report;
    // The Bullet body keeps its own mass and inertia (the template reproduces them).
    c.state.mass = b.def.mass;
    c.state.inertia = b.rigid.localInertia;
    bridge::applyRigidState(c.state, *b.rigid.body);
    b.rigid.body->clearForces();
    // Probe before entering the world: contactTest needs only the shape and the transform.
    eraseParticleBody(index);
    // Free flight: no contact of the group in the last sub-step (the particle world's own
    // count, taken at the end of the last step before any structural change). A group that
    // has not been stepped yet is judged by a contact probe of the rigid body.
    e.freeFlight = b.particle.contactsKnown ? b.particle.lastContacts == 0
                                            : !rigidTouching(*b.rigid.body, index);
    closeGap(*b.rigid.body, index);
    if (e.freeFlight)
      b.rigid.body->setLinearVelocity(
          detail::bt(c.state.linearVelocity - 0.5f * settings.fixedDt * settings.gravity));
  } catch (const Error&) {
    insertParticleBody(index);
    return false;
  }
  particles.removeGroup(b.particle.group);
  b.particle.group = {};
  ++structureVersion;
  // The loads the last write-back deferred to this rigid step (coupling.cpp) may include this
  // body's weight, which Bullet now carries itself: dropped, not counted twice.
  for (std::uint32_t k : loaded) {
    bodies[k].proxy.deferredImpulse = Vec3::Zero();
    bodies[k].proxy.deferredTorque = Vec3::Zero();
  }
  loaded.clear();
  {
    const btTransform& t = b.rigid.body->getWorldTransform();
    b.rigid.lastFinite = {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
  }
  b.rigid.body->forceActivationState(ACTIVE_TAG);
  b.rigid.body->setDeactivationTime(0.0f);
  detail::addToBullet(*world, *b.rigid.body, b.def.filter);
  b.rep = Representation::Rigid;
  b.policy.framesInRep = 0;
  b.policy.restFrames = 0;
  switchEvents.push_back(e);
  return true;
}

void HybridWorld::Impl::keepHullClear(bridge::Fragment& f, std::span<const Vec3> x, float radius,
                                      pbd::GroupHandle self) const {
  if (f.shape.type != bridge::ShapeType::ConvexHull || !f.cluster) return;
  Aabb box;
  for (std::uint32_t i : f.particles) {
    box.min = box.min.cwiseMin(x[i]);
    box.max = box.max.cwiseMax(x[i]);
  }
  const float depth =
      deepestCoveredParticle(f.shape, f.state.pose(), inflate(box, 2.0f * radius), self);
  if (!(depth > kCoverTolerance * radius)) return;
  std::vector<bridge::ShapeChild> balls;
  for (const Vec3& q : f.cluster->restOffsets)
    balls.push_back({Pose{q, Quat::Identity()}, bridge::ShapeDesc::sphere(radius)});
  f.shape = bridge::ShapeDesc::compound(std::move(balls));
}

bool HybridWorld::Impl::cracked(const Body& b) const {
  if (!b.cluster || !b.cluster->settings.breakable) return false;
  for (std::uint32_t l = 0; l < b.cluster->links.size(); ++l)
    if (particles.isBroken(b.particle.group, l)) return true;
  return false;
}

bool HybridWorld::Impl::keepsItsShape(const Body& b) const {
  if (!b.cluster) return false;
  const bridge::ClusterSettings& c = b.cluster->settings;
  return (c.model == bridge::ClusterModel::DistanceNetwork && c.linkCompliance == 0.0f &&
          !b.cluster->links.empty()) ||
         cracked(b);
}

HybridWorld::Impl::Reshape HybridWorld::Impl::reshapeCracked(std::uint32_t index) {
  Body& b = bodies[index];
  const pbd::GroupHandle g = b.particle.group;
  scratch.clear();
  for (std::uint32_t l = 0; l < b.cluster->links.size(); ++l)
    if (particles.isBroken(g, l)) scratch.push_back(l);
  std::vector<bridge::Fragment> pieces;
  bridge::BulletShape shape;
  try {
    pieces = bridge::splitFragments(*b.cluster, particles.positions(g), particles.velocities(g),
                                    scratch);
    if (pieces.size() > 1) return Reshape::Apart;
    if (pieces.size() != 1 || pieces[0].debris || !pieces[0].cluster) return Reshape::Unchanged;
    keepHullClear(pieces[0], particles.positions(g), b.cluster->settings.particleRadius, g);
    shape = bridge::makeBulletShape(pieces[0].shape);
  } catch (const Error&) {
    return Reshape::Unchanged;
  }
  // The body becomes the solid its particles form now (as a fragment would): that shape, its
  // cracks closed where they are, the particle-exact inertia in its principal frame, so the
  // rigid fit that follows moves no particle (the undamaged shape would pull them back, and the
  // body into its neighbours or the ground).
  const bridge::Fragment& f = pieces[0];
  b.rigid.body->setCollisionShape(shape.get());
  b.rigid.shape = std::move(shape);
  b.rigid.localInertia = f.state.inertia;
  b.rigid.body->setMassProps(b.def.mass, detail::bt(f.state.inertia));
  b.rigid.body->updateInertiaTensor();
  detail::configureCcd(*b.rigid.body, b.def.ccd, settings.autoCcd, settings.ccdMotion);
  b.def.shape = f.shape;
  b.def.clusterTemplate = f.cluster;
  b.cluster = f.cluster;
  b.particle.pose = f.state.pose();
  return Reshape::Reshaped;
}

void HybridWorld::Impl::fracture(std::uint32_t index) {
  Body& parent = bodies[index];
  // Held here: the parent's slot is released below, and fragments' templates are not cached.
  const std::shared_ptr<const bridge::ClusterTemplate> held = parent.cluster;
  const bridge::ClusterTemplate& t = *held;
  scratch.clear();
  for (std::uint32_t l = 0; l < t.links.size(); ++l)
    if (particles.isBroken(parent.particle.group, l)) scratch.push_back(l);
  if (scratch.empty()) return;
  std::vector<bridge::Fragment> fragments;
  try {
    fragments = bridge::splitFragments(t, particles.positions(parent.particle.group),
                                       particles.velocities(parent.particle.group), scratch);
  } catch (const Error&) {
    return;
  }
  if (fragments.size() < 2) return;  // links broke but the body still holds together

  FractureEvent e;
  e.parent = idOf(index);
  {
    const Vec3 c = particles.centerOfMass(parent.particle.group);
    const Vec3 p = particles.linearMomentum(parent.particle.group);
    e.linearMomentumBefore = p.cast<double>();
    e.angularMomentumBefore =
        (particles.angularMomentum(parent.particle.group) + c.cross(p)).cast<double>();
  }
  const BodyDef parentDef = parent.def;
  const pbd::GroupHandle parentGroup = parent.particle.group;
  // A hull fragment must not cover particles of another body (one that sank into the dent the
  // impact made, a neighbour in a concave corner): the particle step would push them out of the
  // hull at once and that overlap would become energy (the showcase: a column 18 cm deep in the
  // base's hull left at 2.5 m/s, +15 J in a step). Such a fragment collides as the union of its
  // particle spheres, exactly the space its particles held (hybrid/README.md, "Switching").
  for (bridge::Fragment& f : fragments) {
    if (f.debris) continue;
    keepHullClear(f, particles.positions(parentGroup), t.settings.particleRadius, parentGroup);
    // Fragments do not fracture again (their fracture policy is off), so turned to particles
    // again they are rigid clusters: links that could still break let a fragment fold along
    // them (the showcase's fragments ended as puddles), and even unbreakable ones leave the
    // particles at a fragment's ragged edge hanging on few links, a mechanism that flapped at
    // 1 m/s for 4 s in one showcase run and never let the body rest.
    if (f.cluster && f.cluster->settings.model != bridge::ClusterModel::ShapeMatching) {
      auto solid = std::make_shared<bridge::ClusterTemplate>(*f.cluster);
      solid->settings.model = bridge::ClusterModel::ShapeMatching;
      solid->settings.shapeMatchStiffness = 1.0f;
      solid->settings.breakable = false;
      solid->links.clear();
      solid->pieces.clear();
      f.cluster = std::move(solid);
    }
  }
  // Debris pieces become particle groups of their own: their particles' state, read before
  // the parent's group goes.
  std::vector<pbd::GroupDef> debris;
  for (const bridge::Fragment& f : fragments) {
    if (!f.debris) continue;
    const auto x = particles.positions(parentGroup);
    const auto v = particles.velocities(parentGroup);
    pbd::GroupDef g;
    g.material = t.settings.material;
    g.filter = parentDef.filter;
    g.sensor = parentDef.sensor;  // no owner: debris is no body
    for (std::uint32_t i : f.particles)
      g.particles.push_back({x[i], v[i], t.masses[i], t.settings.particleRadius, false});
    debris.push_back(std::move(g));
  }
  removeJointsOf(index);  // a fractured body's joints go with it (hybrid/README.md, "Joints")
  if (parent.proxy.handle.isSet()) removeProxy(parent);
  particles.removeGroup(parentGroup);
  ++structureVersion;
  eraseParticleBody(index);
  releaseSlot(index);
  --liveBodies;

  const std::uint64_t expiry =
      steps + std::max<std::uint64_t>(1, std::uint64_t(std::ceil(double(t.settings.debrisLifetime) /
                                                                 double(settings.fixedDt))));
  for (const pbd::GroupDef& g : debris) {
    const pbd::GroupHandle h = particles.addGroup(g);
    debrisGroups.push_back(h);
    debrisExpiry.push_back(expiry);
    debrisLook.push_back({g.material, g.filter, g.sensor});
    debrisParticles += std::uint32_t(g.particles.size());
    ++e.debrisPieces;
    e.debrisParticles += std::uint32_t(g.particles.size());
    for (const pbd::ParticleDef& q : g.particles) {
      const Eigen::Vector3d p = double(q.mass) * q.velocity.cast<double>();
      e.debrisMass += q.mass;
      e.linearMomentumAfter += p;
      e.angularMomentumAfter += q.position.cast<double>().cross(p);
    }
  }
  for (bridge::Fragment& f : fragments) {
    if (f.debris) continue;
    const bridge::RigidState& s = f.state;
    e.linearMomentumAfter += s.linearMomentum();
    e.angularMomentumAfter +=
        s.angularMomentum() + s.position.cast<double>().cross(s.linearMomentum());
    // A new rigid body with the fragment's hull and its particle-exact inertia (not Bullet's
    // bounding-box estimate for a hull), so each fragment's momenta are exact.
    const std::uint32_t k = allocateSlot();
    Body& b = bodies[k];
    b.alive = true;
    b.rep = Representation::Rigid;
    b.def = parentDef;
    b.def.shape = f.shape;
    b.def.mass = s.mass;
    b.def.pose = s.pose();
    b.def.representation = Representation::Rigid;
    b.def.clusterTemplate = f.cluster;
    b.def.policies.fracture.enabled = false;
    b.def.ccd = true;  // fragments are small and fast: always swept
    b.cluster = f.cluster;
    if (!b.cluster) {
      b.def.policies.impact.enabled = false;
      b.def.policies.regionOfInterest = false;
    }
    b.rigid.localInertia = s.inertia;
    b.particle.pose = s.pose();
    b.rigid.lastFinite = s.pose();
    try {
      b.rigid.shape = bridge::makeBulletShape(f.shape);
    } catch (const Error&) {
      b.rigid.shape = bridge::makeBulletShape(bridge::ShapeDesc::sphere(t.settings.particleRadius));
    }
    btRigidBody::btRigidBodyConstructionInfo info(s.mass, nullptr, b.rigid.shape.get(),
                                                  detail::bt(s.inertia));
    info.m_startWorldTransform = btTransform(detail::bt(s.orientation), detail::bt(s.position));
    info.m_friction = parentDef.material.friction;
    info.m_restitution = parentDef.material.restitution;
    b.rigid.body = std::make_unique<btRigidBody>(info);
    b.rigid.body->setUserIndex(int(k));
    if (b.def.sensor)  // a sensor's fragments are sensors
      b.rigid.body->setCollisionFlags(b.rigid.body->getCollisionFlags() |
                                      btCollisionObject::CF_NO_CONTACT_RESPONSE);
    detail::configureCcd(*b.rigid.body, true, settings.autoCcd, settings.ccdMotion);
    countPolicies(b, +1);
    b.rigid.body->setAngularVelocity(detail::bt(s.angularVelocity));
    const bool freeFlight = !rigidTouching(*b.rigid.body, k);
    b.rigid.body->setLinearVelocity(
        detail::bt(freeFlight ? Vec3(s.linearVelocity - 0.5f * settings.fixedDt * settings.gravity)
                              : s.linearVelocity));
    detail::addToBullet(*world, *b.rigid.body, b.def.filter);
    ++liveBodies;
    e.fragments.push_back(idOf(k));
  }
  fractureEvents.push_back(std::move(e));
}

}  // namespace chimera
